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
//!
//! ## Accuracy
//! Against exact polyhedral geodesics (MMP, gdist) on the shared ~5k-vertex TOSCA_r and FAUST_r
//! meshes, see `examples/accuracy_vs_exact.rs` for the reproducible measurement.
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
