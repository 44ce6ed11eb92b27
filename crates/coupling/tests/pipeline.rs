//! End-to-end properties of the spatial map on synthetic pairs with known truth.

use coupling::{Constraints, Initialization, SpatialMapOptions, spatial_map};
use faer::Mat;
use meshio::{SurfacePoint, TriMesh, primitives};

/// A copy of `mesh` with vertex `i` moved to id `perm[i]`.
fn permuted(mesh: &TriMesh, perm: &[u32]) -> TriMesh {
    let mut pos = vec![[0.0; 3]; mesh.n_vertices()];
    for (i, p) in mesh.positions().iter().enumerate() {
        pos[perm[i] as usize] = *p;
    }
    let faces = mesh
        .faces()
        .iter()
        .map(|f| f.map(|v| perm[v as usize]))
        .collect();
    TriMesh::new(pos, faces).unwrap()
}

struct Pair {
    src: TriMesh,
    tgt: TriMesh,
    perm: Vec<u32>,
    init_map: Vec<u32>,
    basis_s: Mat<f64>,
    basis_t: Mat<f64>,
    desc_s: Mat<f64>,
    desc_t: Mat<f64>,
}

fn pair() -> Pair {
    let src = primitives::icosphere(3);
    let n = src.n_vertices();
    // a deterministic permutation: multiplication by a unit mod n
    let perm: Vec<u32> = (0..n).map(|i| ((i * 7 + 3) % n) as u32).collect();
    let tgt = permuted(&src, &perm);
    // the truth, every 4th vertex moved to a neighbour (one ring off)
    let init_map: Vec<u32> = (0..n)
        .map(|b| {
            if b % 4 == 0 {
                perm[src.topology().neighbors(b)[0] as usize]
            } else {
                perm[b]
            }
        })
        .collect();
    let f = |m: &TriMesh, i: usize, j: usize| {
        let p = m.positions()[i];
        // coordinates and a few smooth functions of them, as corresponding descriptors
        [p[0], p[1], p[2], p[0] * p[1], p[1] * p[2], p[2] * p[0]][j]
    };
    let basis = |m: &TriMesh| {
        Mat::<f64>::from_fn(m.n_vertices(), 4, |i, j| {
            if j == 0 { 1.0 } else { m.positions()[i][j - 1] }
        })
    };
    Pair {
        basis_s: basis(&src),
        basis_t: basis(&tgt),
        desc_s: Mat::from_fn(n, 6, |i, j| f(&src, i, j)),
        desc_t: Mat::from_fn(n, 6, |i, j| f(&tgt, i, j)),
        src,
        tgt,
        perm,
        init_map,
    }
}

/// The pair's initialization with the functional map `c` and the perturbed point map.
fn initialization<'a>(p: &'a Pair, c: &'a Mat<f64>) -> Initialization<'a> {
    Initialization {
        source_basis: p.basis_s.as_ref(),
        target_basis: p.basis_t.as_ref(),
        fmap: c.as_ref(),
        point_map: &p.init_map,
        inverse_map: None,
        source_descriptors: p.desc_s.as_ref(),
        target_descriptors: p.desc_t.as_ref(),
    }
}

fn options() -> SpatialMapOptions {
    SpatialMapOptions {
        constraints: Constraints::Full,
        ..SpatialMapOptions::default()
    }
}

#[test]
fn recovers_a_permutation_from_a_perturbed_map() {
    let p = pair();
    let c = Mat::<f64>::identity(4, 4);
    let init = initialization(&p, &c);
    let map = spatial_map(&p.src, &p.tgt, &init, &options(), None).unwrap();
    let n = p.src.n_vertices();
    let wrong_init = (0..n).filter(|&b| p.init_map[b] != p.perm[b]).count();
    assert!(wrong_init > n / 5);
    let wrong = (0..n).filter(|&b| map.vertex_map[b] != p.perm[b]).count();
    assert!(
        wrong <= n / 100,
        "{wrong} of {n} vertices wrong (initially {wrong_init})"
    );
    // the sub-vertex map lands on the right vertex
    let faces = p.tgt.faces();
    let wrong_sub = (0..n)
        .filter(|&b| map.sub_vertex_map[b].nearest_vertex(faces) != p.perm[b])
        .count();
    assert!(wrong_sub <= n / 100, "{wrong_sub} sub-vertex points off");
    // feasibility and monotonicity
    assert_eq!(map.report.constraints, Constraints::Full);
    assert!(
        map.report.violation <= 1e-9,
        "violation {}",
        map.report.violation
    );
    assert!(map.report.energy <= map.report.initial_energy);
    for w in map.report.log.windows(2) {
        assert!(w[1].violation <= 1e-9);
    }
    // the soft map's columns are distributions
    let omega = map.soft_map().unwrap();
    let vals = omega.val();
    let cp = omega.symbolic().col_ptr();
    for b in 0..n {
        let s: f64 = vals[cp[b]..cp[b + 1]].iter().sum();
        assert!((s - 1.0).abs() <= 1e-9, "column {b} sums to {s}");
    }
    // the sub-vertex points are valid surface points
    for sp in &map.sub_vertex_map {
        sp.check(p.tgt.n_vertices(), p.tgt.n_faces()).unwrap();
        if let SurfacePoint::Face { bary, .. } = sp {
            assert!(bary.iter().all(|&w| w >= -1e-12));
        }
    }
}

#[test]
fn soft_rows_and_partial_modes_keep_columns_exact() {
    let p = pair();
    let c = Mat::<f64>::identity(4, 4);
    let init = initialization(&p, &c);
    for mode in [Constraints::SoftRows, Constraints::Partial] {
        let opts = SpatialMapOptions {
            constraints: mode,
            ..SpatialMapOptions::default()
        };
        let map = spatial_map(&p.src, &p.tgt, &init, &opts, None).unwrap();
        assert_eq!(map.report.constraints, mode);
        assert!(
            map.report.violation <= 1e-9,
            "{mode:?}: {}",
            map.report.violation
        );
        assert!(map.report.energy <= map.report.initial_energy);
    }
}

#[test]
fn spatial_map_is_deterministic() {
    let p = pair();
    let c = Mat::<f64>::identity(4, 4);
    let init = initialization(&p, &c);
    let mut opts = options();
    opts.fista.max_iter = 20;
    let mut calls = 0usize;
    let mut cb = |_: &optim::IterLog| calls += 1;
    let a = spatial_map(&p.src, &p.tgt, &init, &opts, Some(&mut cb)).unwrap();
    let b = spatial_map(&p.src, &p.tgt, &init, &opts, None).unwrap();
    assert_eq!(calls, a.report.log.len());
    assert_eq!(a.coupling, b.coupling);
    assert_eq!(a.vertex_map, b.vertex_map);
    assert_eq!(a.sub_vertex_map, b.sub_vertex_map);
    assert!(
        serde_json::to_string(&a.report)
            .unwrap()
            .contains("\"iter\"")
    );
}

#[test]
fn bad_inputs_are_typed_errors() {
    let p = pair();
    let c = Mat::<f64>::identity(4, 4);
    let short = vec![0u32; 3];
    let init = Initialization {
        point_map: &short,
        ..initialization(&p, &c)
    };
    let e = spatial_map(&p.src, &p.tgt, &init, &options(), None).unwrap_err();
    assert!(
        matches!(
            e,
            coupling::CouplingError::InvalidInput {
                what: "point_map",
                ..
            }
        ),
        "{e}"
    );
    let mut opts = options();
    opts.beta1 = -1.0;
    let init = Initialization {
        point_map: &p.init_map,
        ..init
    };
    let e = spatial_map(&p.src, &p.tgt, &init, &opts, None).unwrap_err();
    assert!(
        matches!(e, coupling::CouplingError::InvalidOptions { .. }),
        "{e}"
    );
}

/// The method of multipliers on the soft row marginals (stages with multiplier updates) ends no
/// farther from `U s_N = 1` than the fixed penalty, the staged log is one continuous run that
/// the progress callback sees line by line, and the one-to-one vertex map is a permutation here.
#[test]
fn row_multipliers_keep_the_row_residual_and_one_continuous_log() {
    let p = pair();
    let c = Mat::<f64>::identity(4, 4);
    let init = initialization(&p, &c);
    let base = SpatialMapOptions {
        constraints: Constraints::SoftRows,
        gamma_rows: 0.1,
        ..SpatialMapOptions::default()
    };
    let fixed = spatial_map(&p.src, &p.tgt, &init, &base, None).unwrap();
    let alm_opts = SpatialMapOptions {
        row_stages: 5,
        row_multipliers: true,
        ..base.clone()
    };
    let mut lines = Vec::new();
    let mut record = |l: &optim::IterLog| lines.push(l.iter);
    let alm = spatial_map(&p.src, &p.tgt, &init, &alm_opts, Some(&mut record)).unwrap();
    assert!(
        alm.report.transport_violation <= fixed.report.transport_violation + 1e-12,
        "{} vs {}",
        alm.report.transport_violation,
        fixed.report.transport_violation
    );
    let logged: Vec<usize> = alm.report.log.iter().map(|l| l.iter).collect();
    assert_eq!(logged, (0..logged.len()).collect::<Vec<_>>());
    assert_eq!(lines, logged, "progress sees the same lines as the log");
    let mut m = alm.matched_vertex_map.clone();
    m.sort_unstable();
    m.dedup();
    assert_eq!(m.len(), p.tgt.n_vertices(), "one-to-one on equal meshes");
}

/// Options deserialize from partial JSON: fields left out keep their defaults (used by
/// `cargo xtask bench-* --spatial-options FILE`).
#[test]
fn options_from_partial_json_keep_defaults() {
    let o: SpatialMapOptions =
        serde_json::from_str(r#"{"support": {"radius_edges": 2.5}, "beta1": 10.0}"#).unwrap();
    let d = SpatialMapOptions::default();
    assert_eq!(o.support.radius_edges, 2.5);
    assert_eq!(o.support.top_t, d.support.top_t);
    assert_eq!(o.beta1, 10.0);
    assert_eq!(o.beta2, d.beta2);
    assert_eq!(o.fista, d.fista);
}

/// With every column and row in the variance's Euclidean moment form (the form long segments
/// take between shapes of very different resolution), the perturbed map is still repaired,
/// and the report counts the segments.
#[test]
fn the_moment_form_of_the_variance_also_repairs_the_map() {
    let p = pair();
    let c = Mat::<f64>::identity(4, 4);
    let init = initialization(&p, &c);
    let n = p.src.n_vertices();
    let opts = SpatialMapOptions {
        variance_exact_max: 2,
        ..options()
    };
    let map = spatial_map(&p.src, &p.tgt, &init, &opts, None).unwrap();
    let [cols, rows] = map.report.variance_moment_segments;
    assert!(cols > n / 2 && rows > n / 2, "{cols} columns, {rows} rows");
    let wrong = (0..n).filter(|&b| map.vertex_map[b] != p.perm[b]).count();
    assert!(wrong <= n / 100, "{wrong} of {n} vertices wrong");
    assert!(map.report.energy <= map.report.initial_energy);
    let exact = spatial_map(&p.src, &p.tgt, &init, &options(), None).unwrap();
    assert_eq!(exact.report.variance_moment_segments, [0, 0]);
    // the moment form entered the optimization (Euclidean and geodesic distances differ on
    // the sphere), and without the variances there is nothing to count
    let (e, e0) = (map.report.energy, exact.report.energy);
    assert!((e - e0).abs() > 1e-6 * e0, "{e} vs {e0}");
    let no_variance = SpatialMapOptions {
        beta1: 0.0,
        beta2: 0.0,
        ..opts
    };
    let free = spatial_map(&p.src, &p.tgt, &init, &no_variance, None).unwrap();
    assert_eq!(free.report.variance_moment_segments, [0, 0]);
}

/// On a support larger than `large_support.above_entries` FISTA runs the large-support
/// schedule, which is the same as giving that schedule in `fista`; at or below it, `fista`.
/// `null` in JSON turns the rule off.
#[test]
fn large_supports_run_their_own_fista_schedule() {
    use coupling::LargeSupportFista;
    let p = pair();
    let c = Mat::<f64>::identity(4, 4);
    let init = initialization(&p, &c);
    let mut opts = options();
    opts.fista.max_iter = 20;
    let plain = spatial_map(&p.src, &p.tgt, &init, &opts, None).unwrap();
    let nnz = plain.coupling.len();
    assert_eq!(plain.report.fista_max_iter, 20);
    let rule = |above_entries| LargeSupportFista {
        above_entries,
        max_iter: 7,
        lipschitz_shrink: 0.8,
    };
    // at the threshold: the rule does not apply
    opts.large_support = Some(rule(nnz));
    let at = spatial_map(&p.src, &p.tgt, &init, &opts, None).unwrap();
    assert_eq!(at.coupling, plain.coupling);
    assert_eq!(at.report.fista_max_iter, 20);
    // above it: the large-support schedule, exactly as if given in `fista`
    opts.large_support = Some(rule(nnz - 1));
    let large = spatial_map(&p.src, &p.tgt, &init, &opts, None).unwrap();
    assert_eq!(large.report.fista_max_iter, 7);
    assert!(large.report.iterations <= 7);
    let mut direct = options();
    direct.fista.max_iter = 7;
    direct.fista.lipschitz_shrink = 0.8;
    direct.large_support = None;
    let d = spatial_map(&p.src, &p.tgt, &init, &direct, None).unwrap();
    assert_eq!(large.coupling, d.coupling);
    assert_eq!(large.sub_vertex_map, d.sub_vertex_map);
    assert_ne!(large.coupling, plain.coupling);
    // the shrink is part of the schedule: 7 iterations at the default 0.95 differ
    direct.fista.lipschitz_shrink = SpatialMapOptions::default().fista.lipschitz_shrink;
    let slow = spatial_map(&p.src, &p.tgt, &init, &direct, None).unwrap();
    assert_ne!(slow.coupling, large.coupling);
    let off: SpatialMapOptions = serde_json::from_str(r#"{"large_support": null}"#).unwrap();
    assert_eq!(off.large_support, None);
    let empty: SpatialMapOptions = serde_json::from_str("{}").unwrap();
    assert_eq!(empty.large_support, Some(LargeSupportFista::default()));
    let part: SpatialMapOptions =
        serde_json::from_str(r#"{"large_support": {"max_iter": 90}}"#).unwrap();
    assert_eq!(
        part.large_support,
        Some(LargeSupportFista {
            max_iter: 90,
            ..LargeSupportFista::default()
        })
    );
    // a bad schedule is refused up front, on any pair
    let mut bad = options();
    bad.large_support = Some(LargeSupportFista {
        lipschitz_shrink: 1.5,
        ..LargeSupportFista::default()
    });
    assert!(spatial_map(&p.src, &p.tgt, &init, &bad, None).is_err());
    assert_eq!(
        SpatialMapOptions::default().large_support,
        Some(LargeSupportFista::default())
    );
}
