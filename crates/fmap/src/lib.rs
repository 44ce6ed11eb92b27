//! # fmap — functional maps between shapes
//!
//! The spectral stage of the Spatial Maps pipeline (paper §4.2 starts from a spectral
//! functional map; §5 compares against FM, CPD and IDPC), with the reference pipeline's
//! (pyFM 1.3.1) conventions and weights:
//!
//! * [`FunctionalMap`]: `c` (`k_target × k_source`) maps functions on the **source** to
//!   functions on the **target**, `c · a_src ≈ a_tgt` (paper eq. 4). It is the transpose of
//!   the pull-back pyFM calls `FM_12` when its `mesh1` is the target.
//! * [`FmapProblem`]: the quadratic energy (descriptor preservation, resolvent or plain
//!   Laplacian commutativity, descriptor commutativity, orientation), with pyFM's weight
//!   normalization. It is minimized **exactly**: by a dense Cholesky factorization of the Hessian for small
//!   maps, by block-Jacobi preconditioned CG otherwise.
//! * [`point_map`] / [`nearest_neighbors`]: exact nearest neighbours in the spectral
//!   embedding (a blocked GEMM brute force), and [`fmap_from_point_map`].
//! * Refinements: [`icp`], [`zoomout`], [`cpd`] (coherent point drift in the embedding);
//!   [`zoomout_auto`]: the sub-sampled ZoomOut above 10k vertices (linear in the vertex count).
//! * [`game_theoretic_matches`]: sparse matches (Rodolà et al. 2012) by replicator dynamics
//!   on a geodesic-consistency payoff.
//! * [`match_shapes`]: the one-call pipeline (area normalization, 128 eigenpairs, WKS, the
//!   map, the point map, stage timings).
//!
//! ```
//! use fmap::{fmap_from_point_map, point_map, P2pRule, PipelineOptions, PreparedShape};
//! let sphere = meshio::primitives::icosphere(2);
//! let opts = PipelineOptions { n_eigen: 10, ..Default::default() };
//! let (s, _, _) = PreparedShape::new(&sphere, &opts).unwrap();
//! // the identity point map gives the identity functional map, and back
//! let id: Vec<u32> = (0..sphere.n_vertices() as u32).collect();
//! let fm = fmap_from_point_map(&id, &s.basis, &s.basis, 9, 9).unwrap();
//! for i in 0..9 {
//!     assert!((fm.c[(i, i)] - 1.0).abs() < 1e-10);
//! }
//! assert_eq!(point_map(&fm, &s.basis, &s.basis, P2pRule::PyFm).unwrap(), id);
//! ```
//!
//! Conventions: point maps are `Vec<u32>` with `map[i]` = target vertex of source vertex `i`
//! (0-based). All computations use the area-normalized meshes (`TriMesh::normalized`). Results
//! are deterministic (rayon parallelism only over independent blocks).

mod agreement;
mod anchors;
mod energy;
mod error;
mod map;
mod matching;
mod nn;
pub mod operators;
pub mod partial;
pub mod partial_search;
mod pipeline;
mod refine;
mod scale;
pub mod search;

pub use agreement::descriptor_disagreement;
pub use energy::{
    FmapOptions, FmapProblem, LaplacianTerm, Orientation, ShapeData, SolveStats, lap_mask,
};
pub use error::{FmapError, Result};
pub use map::{
    FunctionalMap, P2pRule, fmap_from_point_map, inverse_point_map, nearest_neighbors,
    nearest_neighbors_exhaustive, nearest_orthogonal, point_map,
};
pub use matching::{MatcherOptions, game_theoretic_matches, replicator_dynamics};
pub use pipeline::*;
pub use refine::{
    CpdOptions, DescriptorGuide, IcpOptions, ZoomOutOptions, cpd, icp, zoomout,
    zoomout_with_descriptors,
};
pub use scale::{
    Sampling, inverse_point_map_sampled, local_nearest, uses_sampled_zoomout, zoomout_auto,
    zoomout_auto_with_descriptors, zoomout_sampled, zoomout_sampled_with_descriptors,
};

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
