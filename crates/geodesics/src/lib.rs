//! # geodesics — geodesic distances on triangle meshes
//!
//! Fast marching (Kimmel & Sethian 1998, "Computing geodesic paths on manifolds") on
//! [`meshio::TriMesh`], with what the Spatial Maps pipeline needs from it:
//!
//! * [`FastMarching`]: a solver that precomputes, once per mesh, the triangle stencils —
//!   obtuse angles split by **unfolding** neighbouring triangles until a virtual vertex falls in
//!   the cone where both sub-angles are acute (Kimmel–Sethian §4) — and answers many queries
//!   with reusable [`Workspace`]s (reset in proportion to what a query touched). Sources are
//!   vertices or arbitrary surface points ([`meshio::SurfacePoint`], seeded with exact in-plane
//!   distances at the face's corners), several at once (distance to the nearest), with an
//!   optional early stop at a radius. The triangle update is the circular-wavefront
//!   (point-source) solve by default, or Kimmel–Sethian's plane wave ([`UpdateRule`]), with
//!   edge (Dijkstra) updates where the characteristic leaves the triangle. Binary heap with
//!   lazy deletion, ties broken by vertex index: deterministic.
//!
//! ## The treatment of obtuse angles and non-causal updates (documented deviations)
//! Three choices on top of Kimmel–Sethian, all in [`FmmOptions`] (defaults on):
//! 1. **Unfolding** splits every obtuse corner into two virtual triangles with acute angles
//!    (`unfold_obtuse`), and the obtuse triangle itself is **kept** as a third update
//!    (`keep_obtuse`): it is the exact one-edge unfolding, which a long virtual strip only
//!    approximates on curved surfaces.
//! 2. **Reopening** (`reopen`): when a triangle update completes after its target was
//!    accepted (non-causal: a point source close to the triangle, an obtuse angle), a lower
//!    value reopens the target and the correction propagates. This makes planar meshes exact
//!    for point sources, obtuse triangles included (tested on a jittered grid).
//! 3. **One front per triangle update**: with several sources, a triangle update is used only
//!    when both supports were reached from the same source (tracked per vertex, see
//!    [`Workspace::nearest_source`]); mixing two fronts in one planar solve underestimates near
//!    the geodesic Voronoi boundaries. So multi-source = min of single sources.
//! * [`distances`]: the one-off form (what the CLI's `geodesics` subcommand calls).
//! * [`LocalDistances`]: all pairs within a radius R as a symmetric CSR matrix (paper §4.2:
//!   "a local sparse representation easily computed with a marching front approach"), in time
//!   and memory linear in the pairs kept; [`all_pairs`] for dense evaluation on small meshes.
//! * [`surface_distance`] / [`surface_distances`]: distances between surface points (errors of
//!   sub-vertex maps), and [`farthest_point_sampling`].
//!
//! Distances are in the mesh's own units (divide by √area for the usual normalized errors);
//! indices are 0-based; vertices not reachable from any source (other components, vertices in no
//! face, or beyond the radius) get `f64::INFINITY`. User input errors are typed
//! ([`GeodesicError`]), never panics.
//!
//! ```
//! use geodesics::{FastMarching, LocalDistances, distances};
//! use meshio::{SurfacePoint, primitives};
//!
//! // a flat 1 × 1 square: geodesic = Euclidean, and fast marching is exact from a vertex
//! let grid = primitives::grid(10, 10, 1.0);
//! let d = distances(&grid, &[SurfacePoint::Vertex(0)], None).unwrap();
//! let far = grid.positions()[120]; // (1, 1)
//! assert!((d[120] - (far[0].hypot(far[1]))).abs() < 1e-12);
//!
//! // radius-limited queries on the unit sphere, reusing one solver and one workspace
//! let sphere = primitives::icosphere(3);
//! let fm = FastMarching::new(&sphere);
//! let mut ws = fm.workspace();
//! fm.march(&mut ws, &[SurfacePoint::Vertex(0)], Some(0.3)).unwrap();
//! assert!(ws.visited().iter().all(|&v| ws.distance(v) <= 0.3));
//!
//! // the sparse local distance matrix is symmetric with a zero diagonal
//! let local = LocalDistances::from_solver(&fm, 0.3).unwrap();
//! assert_eq!(local.get(5, 5), Some(0.0));
//! let (cols, _) = local.row(5);
//! for &j in cols {
//!     assert_eq!(local.get(5, j), local.get(j, 5));
//! }
//! ```
//!
//! ## Cost
//! Building a [`FastMarching`] is O(f · max_unfold_steps); a full march O(n log n); a march
//! stopped at radius R costs O(m log m) for the m vertices within R. [`LocalDistances`] costs
//! Σ_i O(m_i log m_i) time and O(nnz) memory; [`all_pairs`] O(n² log n) time, O(n²) memory.
//! Measured (`cargo bench -p spatialmaps-geodesics --bench march -- --sample-size 10`, 2-core shared
//! machine): one full march on TOSCA david0 (52 565 vertices) 70 ms (gdist/MMP, exact: 4.3 s);
//! building the solver 104 ms; [`LocalDistances`] on TOSCA_r cat0 (5 000 vertices) at
//! R = 5 % of √area (254 356 stored pairs) 0.30 s.
//!
//! ## Accuracy
//! Against exact polyhedral geodesics (MMP, gdist 2.1) from 20 random vertices on each of seven
//! shared ~5k-vertex meshes (TOSCA_r cat0, david0, centaur0, victoria0, horse0; FAUST_r
//! tr_reg_000, tr_reg_010), relative error over all other vertices: mean 0.30–0.46 %,
//! 99th percentile 1.07–1.49 %, worst single vertex ≤ 10 %. Reproduce with
//! `examples/accuracy_vs_exact.rs` (its doc gives the commands). On planar meshes the error is
//! at rounding level; on the unit icosphere it converges at first order (mean error 2.9e-3 at
//! 10 242 vertices, largest at the antipode).
//!
//! ## Known limitations
//! Fast marching is a first-order approximation of the polyhedral distance; it is not MMP.
//! Non-manifold edges and boundaries stop the unfolding of obtuse angles (the obtuse triangle
//! is then used as it is). [`surface_distance`] is not exactly symmetric in its arguments.

mod error;
mod fmm;
mod fps;
mod local;
mod surface;

pub use error::GeodesicError;
pub use fmm::{FastMarching, FmmOptions, REOPEN_TOLERANCE, UpdateRule, Workspace, distances};
pub use fps::farthest_point_sampling;
pub use local::{LocalDistances, all_pairs};
pub use surface::{surface_distance, surface_distances};

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
