//! # meshio — triangle meshes for shape matching
//!
//! The bottom crate of `spatialmaps`: a [`TriMesh`] type (f64 positions, u32 faces) with the
//! geometry every other crate needs (face areas and normals, the lumped vertex areas `s_i` of the
//! paper's §3, edge lengths, adjacency with boundary, components, area normalization), readers
//! and writers for OFF, PLY and OBJ, a [`MeshReport`] of everything that can be wrong with a real
//! mesh plus [`repair`], and ground-truth correspondences as [`SurfacePoint`]s.
//!
//! ```
//! use meshio::{primitives, TriMesh};
//! let sphere = primitives::icosphere(2);
//! assert_eq!(sphere.n_vertices(), 162);
//! // lumped areas sum to the total area
//! let s: f64 = sphere.vertex_areas().iter().sum();
//! assert!((s - sphere.total_area()).abs() < 1e-12);
//! let (unit, norm) = sphere.normalized().unwrap();
//! assert!((unit.total_area() - 1.0).abs() < 1e-12);
//! assert!((norm.scale * norm.scale - sphere.total_area()).abs() < 1e-12);
//! ```
//!
//! Costs: building a mesh is O(n + f); [`TriMesh::topology`] is O(f log f) once, cached.
//! Indices are 0-based everywhere; 1-based file formats are converted at the door.

mod error;
pub mod gt;
mod io;
pub mod locate;
mod mesh;
pub mod primitives;
mod report;
mod surface_point;

pub use error::{MeshError, Result};
pub use io::{
    Format, PlyEncoding, RawMesh, encode_ply, read_mesh, read_mesh_bytes, read_raw, read_raw_bytes,
    write_atomic, write_mesh, write_ply,
};
pub use locate::SurfaceLocator;
pub use mesh::{Aabb, Normalization, Topology, TriMesh, vec3};
pub use report::{
    DEGENERATE_AREA, Finding, MAX_EXAMPLES, MeshReport, RepairOptions, Repaired,
    coincident_vertices, repair,
};
pub use surface_point::{BARY_TOLERANCE, Correspondence, SurfacePoint};

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
