//! # coupling — spatial maps: sparse couplings between shapes (the paper's contribution)
//!
//! Implements §4–§5 of "Spatial Maps: From Low Rank Spectral to Sparse Spatial Functional
//! Representations": a fuzzy correspondence `U` (m × n, **target rows × source columns**) with
//! the coupling constraints `U ≥ 0, U s_N = 1, Uᵀ s_M = 1` (eq. 5/20; both shapes
//! area-normalized, `s` = lumped vertex areas summing to 1), optimized on a **fixed sparse
//! support** built from a spectral functional map (§4.2), and turned into vertex and sub-vertex
//! maps (§5).
//!
//! * [`build_support`]: the support rule — per source vertex the geodesic ball around its
//!   initial image plus its best spectral entries `U₀ = Ψ C Φᵀ`, per target vertex a minimum
//!   number of entries around the inverse of the initial map ([`SupportOptions`]). `U₀` is only
//!   evaluated on candidates.
//! * Energy terms ([`Term`]: value + analytic gradient on the support): [`DataTerm`] (eq. 13,
//!   with the transfer operator `Π = U S_N`; the rustdoc says why not the literal form),
//!   [`DistortionTerm`] (eq. 14 with the thresholded Gaussian geodesic kernel of eq. 24, as a
//!   commutator in the Hilbert–Schmidt norm), [`VarianceTerm`] (eq. 18 and 19 from local
//!   geodesic distances; columns or rows longer than
//!   [`SpatialMapOptions::variance_exact_max`], which occur where one shape is locally
//!   much finer than the other, in a Euclidean moment form linear in their length) and
//!   [`HingeTerm`] (eq. 22, squared); [`Energy`] is their weighted sum and an
//!   [`optim::Objective`].
//! * [`spatial_map`]: the whole stage — support, energy, initial point (Sinkhorn scaling),
//!   FISTA over the transport polytope (or the multi-simplex for partial shapes, eq. 23; every
//!   term is quadratic, so FISTA needs one energy evaluation per iteration), soft map, vertex
//!   map (arg-max per column), sub-vertex map, one-to-one vertex map ([`assigned_vertex_map`],
//!   the least-squared-move assignment of the coupling's sub-vertex points to distinct target
//!   vertices), per-iteration log, support statistics and timings.
//! * [`spectral_sub_vertex_map`]: the default sub-vertex read-off ([`SubVertexMethod::Spectral`]):
//!   the vertex map's least-squares functional map, each source vertex's smoothed image
//!   projected exactly onto the target triangles around its vertex ([`project_onto_surface`]).
//!
//! ```
//! use coupling::{spatial_map, Initialization, SpatialMapOptions};
//! use faer::Mat;
//! use meshio::primitives;
//!
//! // A sphere matched to itself from a slightly wrong initial map: the spatial map recovers the
//! // identity. Descriptors: the coordinates (a stand-in for WKS); basis: any n × k matrix.
//! let mesh = primitives::icosphere(2);
//! let n = mesh.n_vertices();
//! let desc = Mat::<f64>::from_fn(n, 3, |i, j| mesh.positions()[i][j]);
//! let basis = Mat::<f64>::from_fn(n, 4, |i, j| if j == 0 { 1.0 } else { mesh.positions()[i][j - 1] });
//! let c = Mat::<f64>::identity(4, 4);
//! let mut init_map: Vec<u32> = (0..n as u32).collect();
//! for b in (0..n).step_by(7) {
//!     init_map[b] = mesh.topology().neighbors(b)[0]; // one ring off
//! }
//! let init = Initialization {
//!     source_basis: basis.as_ref(),
//!     target_basis: basis.as_ref(),
//!     fmap: c.as_ref(),
//!     point_map: &init_map,
//!     inverse_map: None,
//!     source_descriptors: desc.as_ref(),
//!     target_descriptors: desc.as_ref(),
//! };
//! let map = spatial_map(&mesh, &mesh, &init, &SpatialMapOptions::default(), None).unwrap();
//! assert!(map.report.violation < 1e-9);
//! assert!(map.report.energy <= map.report.initial_energy);
//! let correct = map.vertex_map.iter().enumerate().filter(|&(b, &a)| a as usize == b).count();
//! assert!(correct as f64 > 0.95 * n as f64);
//! ```
//!
//! Costs (n, m vertices; nnz = support size ≈ 20–30 per column by default, independent of the
//! resolution because every radius is in mean edge lengths): local distances O(n · ball_ρ ·
//! log); one energy + gradient O(nnz · (kernel ball + support size)); variance blocks
//! O(nnz · min(support size, `variance_exact_max`)) memory (4 bytes per pair; 24 bytes per
//! entry of the moment-form segments). No dense m × n or n × n matrix anywhere.
//! Deterministic: no randomness; the parallel parts (the terms, the distortion term's column
//! chunks) have fixed partitions and summation orders, so results do not depend on the thread
//! count.

mod error;
mod geometry;
mod maps;
mod options;
mod output;
mod pipeline;
mod readout;
mod support;
mod terms;

pub use error::{CouplingError, Result};
pub use geometry::{GeodesicKernel, ShapeGeometry, SymCsr};
pub use maps::{Assignment, SubVertexRule, assigned_vertex_map, sub_vertex_map, vertex_map};
pub use options::{
    Constraints, InitOptions, Initialization, LargeSupportFista, SpatialMapOptions, SubVertexMethod,
};
pub use output::{SpatialMap, SpatialMapReport, StageTimings};
pub use pipeline::{Problem, spatial_map, spectral_inverse_map};
pub use readout::{project_onto_surface, spectral_sub_vertex_map};
pub use support::{CountStats, Support, SupportOptions, SupportStats, build_support};
pub use terms::{DataTerm, DistortionTerm, Energy, HingeTerm, Term, VarianceSide, VarianceTerm};

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
