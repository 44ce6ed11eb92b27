//! The staged pipeline (`initial_fmap` + `refine_fmap`) is `match_prepared`, and one initial
//! solve can be shared by the methods that start from it.

mod common;

use common::small_opts;
use fmap::{
    InitialSolve, Landmarks, Method, PipelineOptions, PreparedShape, initial_fmap, match_prepared,
    refine_fmap, sparse_matches,
};

const ALL: [Method; 5] = [
    Method::Fm,
    Method::FmIcp,
    Method::Idpc,
    Method::Cpd,
    Method::ZoomOut,
];

fn prepared(opts: &PipelineOptions) -> (PreparedShape, PreparedShape) {
    let (src, tgt, _) = meshio::primitives::demo_pair(3);
    let (s, _, _) = PreparedShape::new(&src, opts).unwrap();
    let (t, _, _) = PreparedShape::new(&tgt, opts).unwrap();
    (s, t)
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

fn shared_solve_equals_match_prepared(opts: &PipelineOptions) {
    let (s, t) = prepared(opts);
    let matches = sparse_matches(&s, &t, opts).unwrap();
    // one solve per InitialSolve, shared by every method that starts from it
    let solves: Vec<(InitialSolve, fmap::FunctionalMap)> = [
        InitialSolve::Plain,
        InitialSolve::Full,
        InitialSolve::ZoomOutStart,
    ]
    .into_iter()
    .map(|w| (w, initial_fmap(&s, &t, w, &matches, opts).unwrap().0))
    .collect();
    for method in ALL {
        let (fm_ref, map_ref, matches_ref, tm, _) = match_prepared(&s, &t, method, opts).unwrap();
        assert_eq!(matches_ref, matches);
        let init = &solves
            .iter()
            .find(|(w, _)| *w == method.initial_solve())
            .unwrap()
            .1;
        let (fm, map) = refine_fmap(&s, &t, init.clone(), method, opts).unwrap();
        assert_eq!(map, map_ref, "{}: point maps differ", method.name());
        assert_eq!(max_abs_diff(&fm.c, &fm_ref.c), 0.0, "{}", method.name());
        // the refinement time lands in `refine` exactly for the refining methods
        assert_eq!(method.refines(), tm.p2p == 0.0, "{}", method.name());
    }
}

#[test]
fn shared_initial_solve_gives_the_match_prepared_maps() {
    shared_solve_equals_match_prepared(&small_opts());
}

#[test]
fn shared_initial_solve_with_landmarks_gives_the_match_prepared_maps() {
    let opts = PipelineOptions {
        landmarks: Landmarks::Given(vec![(0, 0), (100, 120), (300, 310), (500, 480)]),
        ..small_opts()
    };
    shared_solve_equals_match_prepared(&opts);
}

#[test]
fn idpc_fm_icp_and_cpd_share_the_full_solve() {
    assert_eq!(Method::Idpc.initial_solve(), InitialSolve::Full);
    assert_eq!(Method::FmIcp.initial_solve(), InitialSolve::Full);
    assert_eq!(Method::Cpd.initial_solve(), InitialSolve::Full);
    assert_eq!(Method::Fm.initial_solve(), InitialSolve::Plain);
    assert_eq!(Method::ZoomOut.initial_solve(), InitialSolve::ZoomOutStart);
    let o = PipelineOptions::default();
    assert_eq!(InitialSolve::Full.size_and_energy(&o).0, 75);
    assert_eq!(InitialSolve::ZoomOutStart.size_and_energy(&o).0, 20);
}

#[test]
fn initial_fmap_refuses_a_size_beyond_the_eigenpairs() {
    let opts = small_opts();
    let (s, t) = prepared(&opts);
    let big = PipelineOptions { k: 41, ..opts };
    assert!(matches!(
        initial_fmap(&s, &t, InitialSolve::Full, &[], &big),
        Err(fmap::FmapError::InvalidArgument(_))
    ));
}
