//! The pipeline's maps are the per-method maps of `fmap` and `coupling`, its shared stages are
//! computed once, and its failures are per method.

use std::sync::OnceLock;

use pipeline::{
    Method, MethodRun, Options, PipelineError, PreparedPair, run_method, run_methods, spatial_from,
};

fn small_opts() -> Options {
    let mut o = Options::default();
    o.fmap.n_eigen = 40;
    o.fmap.k = 20;
    o.fmap.k_zoomout_start = 10;
    o.fmap.zoomout.k_final = 30;
    // the search's map below every ZoomOut size used here (it is clamped to `k_final`)
    if let Some(so) = o.fmap.search.as_mut() {
        so.k_coarse = 20;
    }
    // the spatial start unguided (the default guides it where the descriptors agree): the
    // tests of the continuation's other switches and of the guide set it themselves
    o.spatial_zoomout_descriptors = 0.0;
    o.spatial_zoomout_guide_max_disagreement = None;
    // the search as fmap runs it (the adaptive reverse search has its own test)
    o.reverse_search = None;
    o
}

/// [`small_opts`] with the spatial start's descriptor guide on every pair (weight 1, no
/// threshold).
fn guided_opts() -> Options {
    let mut o = small_opts();
    o.spatial_zoomout_descriptors = 1.0;
    o
}

/// The demo pair at 642 vertices, prepared once for all tests.
fn pair() -> &'static PreparedPair {
    static PAIR: OnceLock<PreparedPair> = OnceLock::new();
    PAIR.get_or_init(|| {
        let (src, tgt, _) = meshio::primitives::demo_pair(3);
        PreparedPair::new(&src, &tgt, &small_opts().fmap).unwrap()
    })
}

fn max_abs_diff(a: &faer::Mat<f64>, b: &faer::Mat<f64>) -> f64 {
    assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
    let mut d = 0.0f64;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            d = d.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    d
}

fn ok(runs: &[(Method, pipeline::Result<MethodRun>)], m: Method) -> &MethodRun {
    runs.iter()
        .find(|(k, _)| *k == m)
        .unwrap()
        .1
        .as_ref()
        .unwrap()
}

#[test]
fn shared_solves_give_the_per_method_maps_of_match_prepared() {
    let p = pair();
    let opts = small_opts();
    let spectral = [
        Method::Fm,
        Method::FmIcp,
        Method::Idpc,
        Method::Cpd,
        Method::ZoomOut,
    ];
    let runs = run_methods(&p.source, &p.target, &spectral, &opts);
    assert_eq!(runs.len(), spectral.len());
    for (m, r) in &runs {
        let r = r.as_ref().unwrap();
        let (fm, map, matches, _, stats) =
            fmap::match_prepared(&p.source, &p.target, m.spectral(), &opts.fmap).unwrap();
        assert_eq!(r.method, *m);
        assert_eq!(r.vertex_map, map, "{}: vertex maps differ", m.name());
        assert_eq!(max_abs_diff(&r.fmap.c, &fm.c), 0.0, "{}", m.name());
        assert_eq!(r.matches, matches);
        assert_eq!(r.solve.iterations, stats.iterations);
        let as_points: Vec<meshio::SurfacePoint> = map
            .iter()
            .map(|&v| meshio::SurfacePoint::Vertex(v))
            .collect();
        assert_eq!(r.points, as_points);
        assert!(r.spatial.is_none() && r.spatial_seconds.is_none());
        assert_eq!(r.timings.eigen, 0.0);
        assert!(r.timings.fm_solve > 0.0);
        assert_eq!(m.spectral().refines(), r.timings.p2p == 0.0);
    }
    // fm_icp and cpd reuse idpc's solve: the same recorded seconds
    let idpc = ok(&runs, Method::Idpc).timings.fm_solve;
    assert_eq!(ok(&runs, Method::FmIcp).timings.fm_solve, idpc);
    assert_eq!(ok(&runs, Method::Cpd).timings.fm_solve, idpc);
    assert_ne!(ok(&runs, Method::Fm).timings.fm_solve, idpc);
}

#[test]
fn spatial_from_the_pipeline_equals_coupling_directly() {
    let p = pair();
    let opts = guided_opts();
    let runs = run_methods(
        &p.source,
        &p.target,
        &[Method::ZoomOut, Method::Spatial],
        &opts,
    );
    let sp = ok(&runs, Method::Spatial);
    let zo = ok(&runs, Method::ZoomOut);
    // the direct computation: ZoomOut to the continuation's size (`spatial_zoomout_k`,
    // clamped to the 40 eigenpairs of the pair; bijective and guided by the descriptors above
    // ZoomOut's k_final, 30), then the coupling
    let mut to40 = opts.fmap.clone();
    to40.zoomout.k_final = 40;
    to40.zoomout.bijective_from = Some(30);
    to40.zoomout.descriptor_guide = Some(fmap::DescriptorGuide {
        from: 30,
        weight: 1.0,
    });
    let (fm, map, ..) =
        fmap::match_prepared(&p.source, &p.target, fmap::Method::ZoomOut, &to40).unwrap();
    let init = coupling::Initialization {
        source_basis: p.source.basis.vectors.as_ref(),
        target_basis: p.target.basis.vectors.as_ref(),
        fmap: fm.c.as_ref(),
        point_map: &map,
        inverse_map: None,
        source_descriptors: p.source.descriptors.as_ref(),
        target_descriptors: p.target.descriptors.as_ref(),
    };
    let direct =
        coupling::spatial_map(&p.source.mesh, &p.target.mesh, &init, &opts.spatial, None).unwrap();
    let sm = sp.spatial.as_ref().unwrap();
    assert_eq!(sm.vertex_map, direct.vertex_map);
    assert_eq!(sm.sub_vertex_map, direct.sub_vertex_map);
    assert_eq!(sm.coupling, direct.coupling);
    assert_eq!(sm.report.energy, direct.report.energy);
    assert_eq!(sm.report.iterations, direct.report.iterations);
    assert_eq!(sp.vertex_map, direct.vertex_map);
    assert_eq!(sp.points, direct.sub_vertex_map);
    // the spatial run carries the continued ZoomOut map it started from, and the ZoomOut
    // stage times including the continuation; the `zoomout` method keeps its k = 30
    assert_eq!((zo.fmap.k_source(), sp.fmap.k_source()), (30, 40));
    assert_eq!(max_abs_diff(&sp.fmap.c, &fm.c), 0.0);
    assert!(sp.timings.refine > zo.timings.refine);
    assert!(sp.spatial_seconds.unwrap() > 0.0);
    assert!(sp.seconds() > zo.seconds());
    // and spatial_from on the continued ZoomOut run is the same map again
    let mut bij = opts.fmap.clone();
    bij.zoomout.bijective_from = Some(30);
    bij.zoomout.descriptor_guide = to40.zoomout.descriptor_guide;
    let start = pipeline::continue_zoomout(&p.source, &p.target, zo, 150, &bij).unwrap();
    assert_eq!(start.vertex_map, map);
    let start2 = pipeline::spatial_start(&p.source, &p.target, &opts).unwrap();
    assert_eq!(start2.vertex_map, map);
    assert_eq!(max_abs_diff(&start2.fmap.c, &start.fmap.c), 0.0);
    let again = spatial_from(
        &p.source,
        &p.target,
        &start,
        &opts.fmap,
        &opts.spatial,
        None,
    )
    .unwrap();
    assert_eq!(again.points, sp.points);
}

#[test]
fn the_spatial_start_is_zoomout_continued_on_both_zoomout_paths() {
    // spatial_start runs ZoomOut to spatial_zoomout_k at once when the zoomout method is not
    // run as well: the same map as ZoomOut to k_final continued, at full resolution and
    // sub-sampled, for a size the step reaches (40) and one it does not (38: both end at 35)
    let p = pair();
    for (sampled, k) in [(false, 40), (true, 40), (false, 38)] {
        let mut opts = guided_opts();
        opts.spatial_zoomout_k = k;
        // a search size above k_final: it must stay clamped to k_final (30), not to k
        if let Some(so) = opts.fmap.search.as_mut() {
            so.k_coarse = 40;
        }
        if sampled {
            opts.fmap.zoomout.sampled_above = 100;
            opts.fmap.zoomout.n_samples = 300;
        }
        assert_eq!(
            fmap::uses_sampled_zoomout(p.source.basis.n(), p.target.basis.n(), &opts.fmap.zoomout),
            sampled
        );
        let zo = run_method(&p.source, &p.target, Method::ZoomOut, &opts, None).unwrap();
        // the continuation is bijective (the default) and guided (weight 1 here) from
        // ZoomOut's k_final on, on the sub-sampled path too
        let mut bij = opts.fmap.clone();
        bij.zoomout.bijective_from = Some(30);
        bij.zoomout.descriptor_guide = Some(fmap::DescriptorGuide {
            from: 30,
            weight: 1.0,
        });
        let cont = pipeline::continue_zoomout(&p.source, &p.target, &zo, k, &bij).unwrap();
        let start = pipeline::spatial_start(&p.source, &p.target, &opts).unwrap();
        let end = 10 + (k - 10) / 5 * 5;
        assert_eq!((zo.fmap.k_source(), start.fmap.k_source()), (30, end));
        assert_eq!(
            start.vertex_map, cont.vertex_map,
            "sampled: {sampled}, k {k}"
        );
        assert_eq!(
            max_abs_diff(&start.fmap.c, &cont.fmap.c),
            0.0,
            "sampled: {sampled}, k {k}"
        );
        assert_ne!(start.vertex_map, zo.vertex_map);
    }
}

#[test]
fn the_spatial_start_continues_with_its_own_step() {
    // spatial_zoomout_step: ZoomOut to k_final (30) with its own step (5), then continued with
    // the spatial step (10: 30 → 40 in one step, where step 5 goes through 35), whether the
    // zoomout method runs on the pair as well or not
    let p = pair();
    let mut opts = guided_opts();
    opts.spatial_zoomout_k = 40;
    opts.spatial_zoomout_step = Some(10);
    let zo = run_method(&p.source, &p.target, Method::ZoomOut, &opts, None).unwrap();
    let mut coarse = opts.fmap.clone();
    coarse.zoomout.step = 10;
    coarse.zoomout.bijective_from = Some(30);
    coarse.zoomout.descriptor_guide = Some(fmap::DescriptorGuide {
        from: 30,
        weight: 1.0,
    });
    let cont = pipeline::continue_zoomout(&p.source, &p.target, &zo, 40, &coarse).unwrap();
    let start = pipeline::spatial_start(&p.source, &p.target, &opts).unwrap();
    assert_eq!(start.fmap.k_source(), 40);
    assert_eq!(start.vertex_map, cont.vertex_map);
    assert_eq!(max_abs_diff(&start.fmap.c, &cont.fmap.c), 0.0);
    // the step matters: ZoomOut's own step to the same size gives another map
    let mut fine = opts.clone();
    fine.spatial_zoomout_step = None;
    let start5 = pipeline::spatial_start(&p.source, &p.target, &fine).unwrap();
    assert_eq!(start5.fmap.k_source(), 40);
    assert!(max_abs_diff(&start5.fmap.c, &start.fmap.c) > 1e-6);
    // ZoomOut's own step given explicitly is the default, byte for byte
    let mut five = opts.clone();
    five.spatial_zoomout_step = Some(5);
    let start5b = pipeline::spatial_start(&p.source, &p.target, &five).unwrap();
    assert_eq!(start5b.vertex_map, start5.vertex_map);
    assert_eq!(max_abs_diff(&start5b.fmap.c, &start5.fmap.c), 0.0);
    // with the zoomout method in the same run, in either order, the spatial map starts from
    // the same map and ZoomOut's own map is unchanged
    let alone = run_method(&p.source, &p.target, Method::Spatial, &opts, None).unwrap();
    for order in [
        [Method::Spatial, Method::ZoomOut],
        [Method::ZoomOut, Method::Spatial],
    ] {
        let both = run_methods(&p.source, &p.target, &order, &opts);
        let sp = ok(&both, Method::Spatial);
        assert_eq!(sp.points, alone.points, "{order:?}");
        assert_eq!(sp.vertex_map, alone.vertex_map, "{order:?}");
        // the spatial run carries its start's functional map: the continued one
        assert_eq!(max_abs_diff(&sp.fmap.c, &cont.fmap.c), 0.0, "{order:?}");
        assert_eq!(
            ok(&both, Method::ZoomOut).vertex_map,
            zo.vertex_map,
            "{order:?}"
        );
    }
    // a step of 0 is a typed error of the spatial map's start
    let mut zero = opts.clone();
    zero.spatial_zoomout_step = Some(0);
    assert!(matches!(
        run_method(&p.source, &p.target, Method::Spatial, &zero, None),
        Err(PipelineError::Initialization(_))
    ));
}

#[test]
fn the_bijective_continuation_is_selectable_and_leaves_zoomout_alone() {
    // spatial_zoomout_bijective (default true): the continuation above k_final (30 → 40) also
    // fits the inverse point map; off, it is pyFM's ZoomOut continued; the zoomout method is
    // pyFM's either way
    let p = pair();
    let mut opts = small_opts();
    opts.spatial_zoomout_k = 40;
    assert!(opts.spatial_zoomout_bijective);
    // the bijective switch alone (the descriptor guide: the next test)
    opts.spatial_zoomout_descriptors = 0.0;
    let zo = run_method(&p.source, &p.target, Method::ZoomOut, &opts, None).unwrap();
    let plain = pipeline::continue_zoomout(&p.source, &p.target, &zo, 40, &opts.fmap).unwrap();
    let mut off = opts.clone();
    off.spatial_zoomout_bijective = false;
    let start_off = pipeline::spatial_start(&p.source, &p.target, &off).unwrap();
    assert_eq!(start_off.vertex_map, plain.vertex_map);
    assert_eq!(max_abs_diff(&start_off.fmap.c, &plain.fmap.c), 0.0);
    let start_on = pipeline::spatial_start(&p.source, &p.target, &opts).unwrap();
    assert!(max_abs_diff(&start_on.fmap.c, &plain.fmap.c) > 1e-6);
    // the public form of the start's continuation gives the start
    for o in [&opts, &off] {
        let via =
            pipeline::continue_zoomout(&p.source, &p.target, &zo, 40, &o.continuation_options(&zo))
                .unwrap();
        let start = pipeline::spatial_start(&p.source, &p.target, o).unwrap();
        assert_eq!(max_abs_diff(&via.fmap.c, &start.fmap.c), 0.0);
        assert_eq!(via.vertex_map, start.vertex_map);
    }
    for o in [&opts, &off] {
        let both = run_methods(&p.source, &p.target, &[Method::ZoomOut, Method::Spatial], o);
        assert_eq!(ok(&both, Method::ZoomOut).vertex_map, zo.vertex_map);
        let params = pipeline::ReportParameters::new(o, p, 1);
        assert_eq!(
            params.spatial_zoomout_bijective,
            o.spatial_zoomout_bijective
        );
    }
    // a bijective threshold of the user's own below k_final is kept for the continuation
    let mut early = off.clone();
    early.fmap.zoomout.bijective_from = Some(20);
    let mut early_fmap = off.fmap.clone();
    early_fmap.zoomout.bijective_from = Some(20);
    let zo20 = run_method(&p.source, &p.target, Method::ZoomOut, &early, None).unwrap();
    let cont20 = pipeline::continue_zoomout(&p.source, &p.target, &zo20, 40, &early_fmap).unwrap();
    let start20 = pipeline::spatial_start(&p.source, &p.target, &early).unwrap();
    assert_eq!(max_abs_diff(&start20.fmap.c, &cont20.fmap.c), 0.0);
    assert!(max_abs_diff(&zo20.fmap.c, &zo.fmap.c) > 1e-6);
    // a step that does not land on k_final (ZoomOut in steps of 3 ends below 30, and is
    // continued from there): the start run at once and the zoomout run continued are the same
    // bijective iteration
    let mut odd = opts.clone();
    odd.fmap.zoomout.step = 3;
    let at_once = pipeline::spatial_start(&p.source, &p.target, &odd).unwrap();
    let zo3 = run_method(&p.source, &p.target, Method::ZoomOut, &odd, None).unwrap();
    let end = zo3.fmap.k_source();
    assert!(end < 30, "{end}");
    let mut bij3 = odd.fmap.clone();
    bij3.zoomout.bijective_from = Some(end);
    let cont3 = pipeline::continue_zoomout(&p.source, &p.target, &zo3, 40, &bij3).unwrap();
    assert_eq!(at_once.fmap.k_source(), end + (40 - end) / 3 * 3);
    assert_eq!(max_abs_diff(&at_once.fmap.c, &cont3.fmap.c), 0.0);
    let both = run_methods(
        &p.source,
        &p.target,
        &[Method::ZoomOut, Method::Spatial],
        &odd,
    );
    assert_eq!(
        max_abs_diff(&ok(&both, Method::Spatial).fmap.c, &cont3.fmap.c),
        0.0
    );
}

#[test]
fn the_guided_continuation_is_selectable_and_leaves_zoomout_alone() {
    // spatial_zoomout_descriptors 1: the continuation above k_final (30 → 40) runs its point
    // maps in the joint space of the embedding and the WKS descriptors; 0 (the default): the
    // embedding only; the zoomout method is unguided either way
    let p = pair();
    let mut opts = small_opts();
    opts.spatial_zoomout_k = 40;
    assert_eq!(opts.spatial_zoomout_descriptors, 0.0);
    let off = opts.clone();
    opts.spatial_zoomout_descriptors = 1.0;
    let zo = run_method(&p.source, &p.target, Method::ZoomOut, &opts, None).unwrap();
    let zo_off = run_method(&p.source, &p.target, Method::ZoomOut, &off, None).unwrap();
    assert_eq!(zo.vertex_map, zo_off.vertex_map);
    assert_eq!(max_abs_diff(&zo.fmap.c, &zo_off.fmap.c), 0.0);
    let on = pipeline::spatial_start(&p.source, &p.target, &opts).unwrap();
    let unguided = pipeline::spatial_start(&p.source, &p.target, &off).unwrap();
    assert_ne!(on.vertex_map, unguided.vertex_map);
    // the guide starts where the continuation does, with the options' weight
    let cont = opts.continuation_options(&zo);
    assert_eq!(
        cont.zoomout.descriptor_guide,
        Some(fmap::DescriptorGuide {
            from: 30,
            weight: 1.0
        })
    );
    assert_eq!(off.continuation_options(&zo).zoomout.descriptor_guide, None);
    // run at once (spatial alone) or continued from the zoomout run: the same iteration
    for o in [&opts, &off] {
        let via =
            pipeline::continue_zoomout(&p.source, &p.target, &zo, 40, &o.continuation_options(&zo))
                .unwrap();
        let start = pipeline::spatial_start(&p.source, &p.target, o).unwrap();
        assert_eq!(max_abs_diff(&via.fmap.c, &start.fmap.c), 0.0);
        assert_eq!(via.vertex_map, start.vertex_map);
        let both = run_methods(&p.source, &p.target, &[Method::ZoomOut, Method::Spatial], o);
        assert_eq!(ok(&both, Method::ZoomOut).vertex_map, zo.vertex_map);
        assert_eq!(
            pipeline::ReportParameters::new(o, p, 1).spatial_zoomout_descriptors,
            o.spatial_zoomout_descriptors
        );
    }
    // a step that does not land on k_final: guided from the size ZoomOut reaches
    let mut odd = opts.clone();
    odd.fmap.zoomout.step = 3;
    let at_once = pipeline::spatial_start(&p.source, &p.target, &odd).unwrap();
    let zo3 = run_method(&p.source, &p.target, Method::ZoomOut, &odd, None).unwrap();
    let cont3 = pipeline::continue_zoomout(
        &p.source,
        &p.target,
        &zo3,
        40,
        &odd.continuation_options(&zo3),
    )
    .unwrap();
    assert_eq!(max_abs_diff(&at_once.fmap.c, &cont3.fmap.c), 0.0);
    assert_eq!(at_once.vertex_map, cont3.vertex_map);
    // a guide of the user's own on ZoomOut itself: the spatial map alone and beside the
    // zoomout method start from the same map
    let mut own = opts.clone();
    own.fmap.zoomout.descriptor_guide = Some(fmap::DescriptorGuide {
        from: 20,
        weight: 0.5,
    });
    let alone = run_methods(&p.source, &p.target, &[Method::Spatial], &own);
    let beside = run_methods(
        &p.source,
        &p.target,
        &[Method::ZoomOut, Method::Spatial],
        &own,
    );
    assert_eq!(
        max_abs_diff(
            &ok(&alone, Method::Spatial).fmap.c,
            &ok(&beside, Method::Spatial).fmap.c
        ),
        0.0
    );
    // a negative or non-finite weight: the spatial map's start fails, typed
    for w in [-1.0, f64::NAN, f64::INFINITY] {
        let mut bad = opts.clone();
        bad.spatial_zoomout_descriptors = w;
        assert!(matches!(
            pipeline::spatial_start(&p.source, &p.target, &bad),
            Err(pipeline::PipelineError::Initialization(_))
        ));
    }
}

#[test]
fn the_adaptive_guide_guides_exactly_the_pairs_whose_descriptors_agree() {
    // spatial_zoomout_guide_max_disagreement T: the continuation is guided when the ZoomOut
    // map's descriptor disagreement is at most T, unguided above it, and says which
    let p = pair();
    let mut guided = small_opts();
    guided.spatial_zoomout_k = 40;
    guided.spatial_zoomout_descriptors = 1.0;
    let mut unguided = guided.clone();
    unguided.spatial_zoomout_descriptors = 0.0;
    let zo = run_method(&p.source, &p.target, Method::ZoomOut, &guided, None).unwrap();
    let d = pipeline::descriptor_disagreement(&p.source, &p.target, &zo.vertex_map).unwrap();
    // the demo pair is one body in two poses: its descriptors agree along ZoomOut's map far
    // better than at random (at 642 vertices and k = 30 not as well as the default
    // threshold asks of 5k-vertex pairs at k = 100: 0.109)
    assert!(d > 0.0 && d < 0.2, "{d}");
    let def = Options::default();
    assert_eq!(def.spatial_zoomout_descriptors, 1.0);
    assert_eq!(def.spatial_zoomout_guide_max_disagreement, Some(0.08));
    let always = pipeline::spatial_start(&p.source, &p.target, &guided).unwrap();
    let never = pipeline::spatial_start(&p.source, &p.target, &unguided).unwrap();
    assert_ne!(always.vertex_map, never.vertex_map);
    assert_eq!(always.descriptor_guide, None);
    for (t, want, weight) in [(d, &always, 1.0), (d * (1.0 - 1e-9), &never, 0.0)] {
        let mut o = guided.clone();
        o.spatial_zoomout_guide_max_disagreement = Some(t);
        let choice = Some(pipeline::GuideChoice {
            disagreement: d,
            max_disagreement: t,
            weight,
        });
        let start = pipeline::spatial_start(&p.source, &p.target, &o).unwrap();
        assert_eq!(start.vertex_map, want.vertex_map);
        assert_eq!(max_abs_diff(&start.fmap.c, &want.fmap.c), 0.0);
        assert_eq!(start.descriptor_guide, choice);
        // beside the zoomout method (the start continues its run): the same start, and the
        // spatial map's run carries its start's functional map and choice
        let both = run_methods(
            &p.source,
            &p.target,
            &[Method::ZoomOut, Method::Spatial],
            &o,
        );
        let sp = ok(&both, Method::Spatial);
        assert_eq!(max_abs_diff(&sp.fmap.c, &want.fmap.c), 0.0);
        assert_eq!(sp.descriptor_guide, choice);
        assert_eq!(ok(&both, Method::ZoomOut).descriptor_guide, None);
        let spatial = run_method(&p.source, &p.target, Method::Spatial, &o, None).unwrap();
        assert_eq!(spatial.descriptor_guide.map(|g| g.weight), Some(weight));
        assert_eq!(
            pipeline::ReportParameters::new(&o, p, 1).spatial_zoomout_guide_max_disagreement,
            Some(t)
        );
    }
    // weight 0: nothing to decide, nothing recorded
    let mut off = unguided.clone();
    off.spatial_zoomout_guide_max_disagreement = Some(1.0);
    let s = pipeline::spatial_start(&p.source, &p.target, &off).unwrap();
    assert_eq!(s.descriptor_guide, None);
    assert_eq!(s.vertex_map, never.vertex_map);
    // a bad weight is still refused, whatever the threshold
    let mut bad = guided.clone();
    bad.spatial_zoomout_descriptors = -1.0;
    bad.spatial_zoomout_guide_max_disagreement = Some(0.0);
    assert!(matches!(
        pipeline::spatial_start(&p.source, &p.target, &bad),
        Err(pipeline::PipelineError::Initialization(_))
    ));
}

#[test]
fn the_reverse_rule_runs_the_reverse_search_exactly_where_it_says() {
    // Options::reverse_search: the search again with its reverse stage when the margin is
    // below max_margin and ZoomOut's map's disagreement above min_disagreement; then the run
    // is the one of the search with that reverse stage on every uncertain pair
    let p = pair();
    let off = small_opts();
    let zo = run_method(&p.source, &p.target, Method::ZoomOut, &off, None).unwrap();
    assert_eq!(zo.reverse_search, None);
    let report = zo.init_search.as_ref().expect("the search ran");
    let margin = report.margin.expect("candidates with different maps");
    let d = pipeline::descriptor_disagreement(&p.source, &p.target, &zo.vertex_map).unwrap();
    let rule = |max_margin: f64, min_disagreement: f64| {
        let mut o = off.clone();
        o.reverse_search = Some(pipeline::ReverseRule {
            max_margin,
            min_disagreement,
        });
        o
    };
    // the search's own reverse stage on the same pairs
    let mut own = off.clone();
    own.fmap.search.as_mut().unwrap().reverse_margin = 2.0 * margin;
    let reversed = run_method(&p.source, &p.target, Method::ZoomOut, &own, None).unwrap();
    assert!(reversed.init_search.as_ref().unwrap().reverse.is_some());
    let fires = rule(2.0 * margin, 0.5 * d);
    for (o, ran) in [
        (&fires, true),
        (&rule(0.5 * margin, 0.5 * d), false),
        (&rule(2.0 * margin, 2.0 * d), false),
    ] {
        let r = run_method(&p.source, &p.target, Method::ZoomOut, o, None).unwrap();
        let c = r.reverse_search.clone().expect("the rule was checked");
        assert_eq!(c.ran, ran);
        assert_eq!(c.margin, Some(margin));
        // the disagreement is measured only when the margin allows
        assert_eq!(
            c.disagreement.is_some(),
            o.reverse_search.unwrap().max_margin > margin
        );
        let want = if ran { &reversed } else { &zo };
        assert_eq!(r.vertex_map, want.vertex_map);
        assert_eq!(max_abs_diff(&r.fmap.c, &want.fmap.c), 0.0);
        assert_eq!(c.changed, reversed.vertex_map != zo.vertex_map && ran);
        assert_eq!(
            r.init_search.as_ref().unwrap().reverse.is_some(),
            ran,
            "the report is the search's that chose"
        );
        // the spatial map starts from that run
        let start = pipeline::spatial_start(&p.source, &p.target, o).unwrap();
        let want_start =
            pipeline::spatial_start(&p.source, &p.target, if ran { &own } else { &off }).unwrap();
        assert_eq!(start.vertex_map, want_start.vertex_map);
        assert_eq!(start.reverse_search, Some(c));
    }
    // the search's own reverse stage on: the rule is not checked
    let mut both = own.clone();
    both.reverse_search = fires.reverse_search;
    let r = run_method(&p.source, &p.target, Method::ZoomOut, &both, None).unwrap();
    assert_eq!(r.reverse_search, None);
    assert_eq!(r.vertex_map, reversed.vertex_map);
    // a reverse search that fails (here on a weight only it reads) leaves the forward choice
    let mut fails = fires.clone();
    fails.fmap.search.as_mut().unwrap().w_cycle = -1.0;
    let r = run_method(&p.source, &p.target, Method::ZoomOut, &fails, None).unwrap();
    let c = r.reverse_search.expect("the rule was checked");
    assert!(!c.ran && !c.changed && c.error.is_some(), "{c:?}");
    assert_eq!(r.vertex_map, zo.vertex_map);
    // a rule that is not a pair of finite numbers ≥ 0 is refused
    let bad = rule(f64::NAN, 0.0);
    assert!(run_method(&p.source, &p.target, Method::ZoomOut, &bad, None).is_err());
    assert_eq!(
        Options::default().reverse_search,
        Some(pipeline::ReverseRule {
            max_margin: 0.1,
            min_disagreement: 0.08
        })
    );
}

#[test]
fn the_methods_share_zoomout_in_either_order() {
    let p = pair();
    let mut opts = small_opts();
    opts.spatial_zoomout_k = 40;
    let a = run_methods(
        &p.source,
        &p.target,
        &[Method::ZoomOut, Method::Spatial],
        &opts,
    );
    let b = run_methods(
        &p.source,
        &p.target,
        &[Method::Spatial, Method::ZoomOut],
        &opts,
    );
    for m in [Method::ZoomOut, Method::Spatial] {
        let (ra, rb) = (ok(&a, m), ok(&b, m));
        assert_eq!(ra.vertex_map, rb.vertex_map, "{m:?}");
        assert_eq!(ra.points, rb.points, "{m:?}");
        assert_eq!(max_abs_diff(&ra.fmap.c, &rb.fmap.c), 0.0, "{m:?}");
    }
    assert_eq!(ok(&a, Method::Spatial).fmap.k_source(), 40);
    // the spatial map's ZoomOut stage includes the ZoomOut it continued
    assert!(ok(&b, Method::Spatial).timings.refine >= ok(&b, Method::ZoomOut).timings.refine);
}

#[test]
fn continued_zoomout_is_zoomout_to_the_larger_size() {
    let p = pair();
    let opts = small_opts();
    let zo = run_method(&p.source, &p.target, Method::ZoomOut, &opts, None).unwrap();
    // 30 → 40 in steps of 5 is the tail of the ZoomOut 10 → 40
    let mut to40 = opts.clone();
    to40.fmap.zoomout.k_final = 40;
    let direct = run_method(&p.source, &p.target, Method::ZoomOut, &to40, None).unwrap();
    let cont = pipeline::continue_zoomout(&p.source, &p.target, &zo, 40, &opts.fmap).unwrap();
    assert_eq!(cont.vertex_map, direct.vertex_map);
    assert_eq!(max_abs_diff(&cont.fmap.c, &direct.fmap.c), 0.0);
    assert_eq!(cont.init_search.is_some(), zo.init_search.is_some());
    // at or below the run's size it is the run itself
    let same = pipeline::continue_zoomout(&p.source, &p.target, &zo, 30, &opts.fmap).unwrap();
    assert_eq!(same.vertex_map, zo.vertex_map);
    assert_eq!(same.timings.refine, zo.timings.refine);
    // the eigenpairs a pair needs: raised for the spatial map from ZoomOut on meshes that
    // have them, not for other methods, another start or tiny meshes
    let d = Options::default();
    assert_eq!(d.n_eigen_for(&[Method::ZoomOut], 5000), d.fmap.n_eigen);
    assert_eq!(
        d.n_eigen_for(&[Method::ZoomOut, Method::Spatial], 5000),
        150
    );
    assert_eq!(d.n_eigen_for(&[Method::Spatial], 150), d.fmap.n_eigen);
    let idpc = Options {
        spatial_init: pipeline::SpatialInit(fmap::Method::Idpc),
        ..Default::default()
    };
    assert_eq!(idpc.n_eigen_for(&[Method::Spatial], 5000), d.fmap.n_eigen);
    // an n_eigen the user gave is kept
    let mut kept = Options::default();
    kept.keep_n_eigen();
    assert_eq!(kept.spatial_zoomout_k, kept.fmap.n_eigen);
    assert_eq!(
        kept.n_eigen_for(&[Method::Spatial], 5000),
        kept.fmap.n_eigen
    );
}

#[test]
fn run_method_with_progress_equals_run_methods() {
    let p = pair();
    let opts = small_opts();
    let mut iters = 0usize;
    let mut count = |_: &optim::IterLog| iters += 1;
    let one = run_method(
        &p.source,
        &p.target,
        Method::Spatial,
        &opts,
        Some(&mut count),
    )
    .unwrap();
    let sm = one.spatial.as_ref().unwrap();
    assert!(iters >= sm.report.iterations && iters > 0, "{iters} calls");
    let many = run_methods(&p.source, &p.target, &[Method::Spatial], &opts);
    assert_eq!(ok(&many, Method::Spatial).points, one.points);
    let cpd = run_method(&p.source, &p.target, Method::Cpd, &opts, None).unwrap();
    assert_eq!(
        cpd.vertex_map,
        ok(
            &run_methods(&p.source, &p.target, &[Method::Cpd], &opts),
            Method::Cpd
        )
        .vertex_map
    );
}

#[test]
fn repeated_methods_give_identical_runs() {
    let p = pair();
    let runs = run_methods(
        &p.source,
        &p.target,
        &[Method::Idpc, Method::Idpc],
        &small_opts(),
    );
    let (a, b) = (runs[0].1.as_ref().unwrap(), runs[1].1.as_ref().unwrap());
    assert_eq!(a.vertex_map, b.vertex_map);
    assert_eq!(a.timings.fm_solve, b.timings.fm_solve);
}

#[test]
fn a_failed_shared_solve_fails_exactly_the_methods_that_need_it() {
    let p = pair();
    let mut opts = small_opts();
    opts.fmap.k = 41; // beyond the 40 eigenpairs: the k-sized solves fail, ZoomOut's does not
    let runs = run_methods(&p.source, &p.target, &Method::ALL, &opts);
    for (m, r) in &runs {
        match m {
            Method::ZoomOut | Method::Spatial => assert!(r.is_ok(), "{}", m.name()),
            _ => {
                let e = r.as_ref().err().unwrap();
                assert!(matches!(e, PipelineError::Fmap(_)), "{}: {e}", m.name());
                assert_eq!(
                    e.to_string(),
                    "invalid argument: k = 41 exceeds the computed eigenpairs"
                );
            }
        }
    }
    // a failed ZoomOut fails the spatial map as its initialization
    let mut opts = small_opts();
    opts.fmap.k_zoomout_start = 41;
    let runs = run_methods(
        &p.source,
        &p.target,
        &[Method::Spatial, Method::Idpc],
        &opts,
    );
    let e = runs[0].1.as_ref().err().unwrap();
    assert!(matches!(e, PipelineError::Initialization(_)));
    let zo = fmap::match_prepared(&p.source, &p.target, fmap::Method::ZoomOut, &opts.fmap)
        .err()
        .unwrap();
    assert_eq!(
        e.to_string(),
        format!("initialization of the spatial map: {zo}")
    );
    assert!(runs[1].1.is_ok());
}

#[test]
fn a_zero_area_source_is_reported_as_the_source() {
    let flat = meshio::TriMesh::new(
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let sphere = meshio::primitives::icosphere(1);
    let e = PreparedPair::new(&flat, &sphere, &small_opts().fmap)
        .err()
        .unwrap();
    assert!(matches!(e, PipelineError::Source(_)));
    assert!(e.to_string().starts_with("source: "), "{e}");
    let e = PreparedPair::new(&sphere, &flat, &small_opts().fmap)
        .err()
        .unwrap();
    assert!(e.to_string().starts_with("target: "), "{e}");
}

#[test]
fn names_round_trip_and_match_fmap() {
    for m in Method::ALL {
        assert_eq!(Method::from_name(m.name()), Some(m));
    }
    let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
    assert_eq!(names, ["fm", "fm_icp", "idpc", "cpd", "zoomout", "spatial"]);
    assert_eq!(Method::from_name("fm-icp"), Some(Method::FmIcp));
    assert_eq!(Method::from_name("spatial_vtx"), None);
    for m in &Method::ALL[..5] {
        assert_eq!(m.spectral().name(), m.name());
        assert_eq!(Method::from_spectral(m.spectral()), *m);
    }
    assert_eq!(Method::Spatial.spectral(), fmap::Method::ZoomOut);
}

#[test]
fn the_spatial_map_starts_from_the_chosen_method_or_a_given_map() {
    let p = pair();
    let mut opts = small_opts();
    opts.spatial_init = pipeline::SpatialInit(fmap::Method::Idpc);
    let runs = run_methods(
        &p.source,
        &p.target,
        &[Method::Idpc, Method::Spatial],
        &opts,
    );
    let idpc = ok(&runs, Method::Idpc);
    let sp = ok(&runs, Method::Spatial);
    // it carries IDPC's functional map and equals the spatial map of that run
    assert_eq!(max_abs_diff(&sp.fmap.c, &idpc.fmap.c), 0.0);
    let again = pipeline::spatial_from(&p.source, &p.target, idpc, &opts.fmap, &opts.spatial, None)
        .unwrap();
    assert_eq!(again.points, sp.points);
    // a given map: its functional map is the k_final projection of the map
    let given =
        pipeline::run_from_point_map(&p.source, &p.target, idpc.vertex_map.clone(), &opts).unwrap();
    assert_eq!(given.vertex_map, idpc.vertex_map);
    assert_eq!((given.fmap.c.nrows(), given.fmap.c.ncols()), (30, 30));
    let direct =
        fmap::fmap_from_point_map(&idpc.vertex_map, &p.source.basis, &p.target.basis, 30, 30)
            .unwrap();
    assert_eq!(max_abs_diff(&given.fmap.c, &direct.c), 0.0);
    assert!(
        pipeline::spatial_from(
            &p.source,
            &p.target,
            &given,
            &opts.fmap,
            &opts.spatial,
            None
        )
        .is_ok()
    );
    // a map of the wrong length is an error, not a panic
    let short = pipeline::run_from_point_map(&p.source, &p.target, vec![0; 3], &opts);
    assert!(matches!(short, Err(PipelineError::Fmap(_))));
}
