//! The partial pipeline's spatial map starts from partial ZoomOut continued to
//! `PartialOptions::spatial_zoomout_k`: the same iteration as a partial ZoomOut to that size.

use fmap::partial::{PartialPair, PartialZoomOutOptions, partial_zoomout};
use meshio::TriMesh;
use meshio::primitives::Creature;
use pipeline::partial::{PartialMethod, PartialOptions, run_partial};

/// The demo creature at rest (the whole) and the part of it on one side of a plane through the
/// sphere parameter: the same vertices, so the truth is the identity on the kept ones.
fn pair(opts: &PartialOptions) -> PartialPair {
    let (whole, params) = Creature { bend: [0.0; 6] }.mesh(3, 1);
    let keep: Vec<bool> = params.positions().iter().map(|u| u[0] > -0.2).collect();
    let mut new_id = vec![u32::MAX; whole.n_vertices()];
    let mut pos = Vec::new();
    let mut faces = Vec::new();
    for f in whole
        .faces()
        .iter()
        .filter(|f| f.iter().all(|&v| keep[v as usize]))
    {
        faces.push(f.map(|v| {
            if new_id[v as usize] == u32::MAX {
                new_id[v as usize] = pos.len() as u32;
                pos.push(whole.positions()[v as usize]);
            }
            new_id[v as usize]
        }));
    }
    let part = TriMesh::new(pos, faces).unwrap();
    PartialPair::new(&part, &whole, &opts.fmap).unwrap()
}

/// Small settings for the 642-vertex pair: 60 eigenpairs, PFM at k = 20 from the full-shape
/// search's start (the partial-aware one is not what these tests check), ZoomOut to 30.
fn small_opts() -> PartialOptions {
    let mut opts = PartialOptions::default();
    opts.fmap.n_eigen = 60;
    opts.pfm.k = 20;
    opts.pfm.partial_search = None;
    opts.zoomout.k_final = 30;
    opts
}

#[test]
fn the_spatial_start_is_partial_zoomout_continued() {
    let mut opts = small_opts();
    // 30 → 50 in steps of 5 (53 would be clamped to the largest multiple of the step)
    opts.spatial_zoomout_k = 53;
    opts.spatial.fista.max_iter = 10;
    let p = pair(&opts);
    let runs = run_partial(
        &p,
        &[
            PartialMethod::Pfm,
            PartialMethod::ZoomOutPartial,
            PartialMethod::Spatial,
        ],
        &opts,
    );
    let run = |m: PartialMethod| {
        runs.iter()
            .find(|(k, _)| *k == m)
            .unwrap()
            .1
            .as_ref()
            .unwrap()
    };
    let (pfm, zo, sp) = (
        run(PartialMethod::Pfm),
        run(PartialMethod::ZoomOutPartial),
        run(PartialMethod::Spatial),
    );
    assert_eq!(zo.fmap.k_target(), 30);
    assert_eq!(sp.fmap.k_target(), 50);
    assert!(sp.seconds.contains_key("zoomout_continued"));
    // the continuation is the partial ZoomOut from PFM straight to 50
    let direct = partial_zoomout(
        &p,
        &pfm.vertex_map,
        opts.pfm.k,
        &PartialZoomOutOptions {
            k_final: 50,
            ..opts.zoomout.clone()
        },
    )
    .unwrap();
    assert_eq!(direct.fmap.k_target(), 50);
    let (a, b) = (&direct.fmap.c, &sp.fmap.c);
    assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
    let mut d = 0.0f64;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            d = d.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    assert_eq!(d, 0.0);
    assert_eq!(sp.rank, direct.rank);
    // no continuation when it is switched off
    opts.spatial_zoomout_k = 0;
    let runs = run_partial(&p, &[PartialMethod::Spatial], &opts);
    let sp0 = runs[0].1.as_ref().unwrap();
    assert_eq!(sp0.fmap.k_target(), 30);
    assert!(!sp0.seconds.contains_key("zoomout_continued"));
}

/// The covered regions: partial ZoomOut's is the closed image of its vertex map (holding every
/// image), the partial spatial map's the closed image trimmed to the part's area (a subset of
/// it no larger than the part); each rule switched by its own option. The soft indicator stays
/// the row masses.
#[test]
fn the_spatial_region_is_the_closed_image_of_its_map_trimmed_to_the_area() {
    let mut opts = small_opts();
    opts.spatial_zoomout_k = 0;
    opts.spatial.fista.max_iter = 10;
    let p = pair(&opts);
    let part_area = p.part.mesh.total_area();
    let va = p.whole.mesh.vertex_areas();
    let area = |r: &[bool]| -> f64 { (0..r.len()).filter(|&v| r[v]).map(|v| va[v]).sum() };
    let rings = opts.zoomout.region_rings;
    let closed_of = |m: &[u32]| fmap::partial::region_from_map(&p.whole.mesh, m, rings);
    let check_trimmed = |run: &pipeline::partial::PartialRun, what: &str| {
        let closed = closed_of(&run.vertex_map);
        let want = fmap::partial::trim_region_to_area(&p.whole.mesh, &closed, part_area);
        assert_eq!(run.region, want, "{what}");
        assert!(area(&run.region) <= part_area * (1.0 + 1e-12), "{what}");
        assert!(
            (0..closed.len()).all(|v| !run.region[v] || closed[v]),
            "{what}"
        );
        assert!(area(&run.region) < area(&closed), "{what}: nothing trimmed");
    };
    // defaults: partial ZoomOut the closed image, the spatial map trimmed
    let runs = run_partial(
        &p,
        &[PartialMethod::ZoomOutPartial, PartialMethod::Spatial],
        &opts,
    );
    let zo = runs[0].1.as_ref().unwrap();
    assert_eq!(zo.region, closed_of(&zo.vertex_map));
    assert!(zo.vertex_map.iter().all(|&v| zo.region[v as usize]));
    let sp = runs[1].1.as_ref().unwrap();
    check_trimmed(sp, "spatial, default");
    // each switched: partial ZoomOut trimmed, the spatial map the closed image
    let mut other = opts.clone();
    other.zoomout.trim_to_area = true;
    other.spatial_trim_to_area = false;
    let runs = run_partial(
        &p,
        &[PartialMethod::ZoomOutPartial, PartialMethod::Spatial],
        &other,
    );
    check_trimmed(runs[0].1.as_ref().unwrap(), "zoomout, trimmed");
    let sp2 = runs[1].1.as_ref().unwrap();
    assert_eq!(sp2.vertex_map, sp.vertex_map);
    assert_eq!(sp2.region, closed_of(&sp2.vertex_map));
    assert!(sp2.vertex_map.iter().all(|&v| sp2.region[v as usize]));
    let masses = sp.spatial.as_ref().unwrap().row_masses();
    assert_eq!(sp.indicator.len(), masses.len());
    for (x, m) in sp.indicator.iter().zip(&masses) {
        assert_eq!(*x, m.clamp(0.0, 1.0));
    }
}
