//! Typed errors of the crate.

/// Everything that can go wrong with user input to the geodesic routines.
///
/// Source errors carry the position of the offending source in the list the caller passed
/// (`index`, 0-based) so a bad line of a correspondence file can be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeodesicError {
    /// A vertex source refers to a vertex that does not exist.
    #[error("source {index}: vertex {vertex} out of range (the mesh has {n_vertices} vertices)")]
    VertexOutOfRange {
        /// Position of the source in the caller's list.
        index: usize,
        /// The offending 0-based vertex index.
        vertex: u32,
        /// Number of vertices of the mesh.
        n_vertices: usize,
    },
    /// A face source refers to a face that does not exist.
    #[error("source {index}: face {face} out of range (the mesh has {n_faces} faces)")]
    FaceOutOfRange {
        /// Position of the source in the caller's list.
        index: usize,
        /// The offending 0-based face index.
        face: u32,
        /// Number of faces of the mesh.
        n_faces: usize,
    },
    /// Barycentric weights that are not a convex combination (non-finite, below
    /// −[`meshio::BARY_TOLERANCE`], or not summing to 1 within it).
    #[error("source {index}: barycentric weights {bary:?} are not a convex combination")]
    InvalidBarycentric {
        /// Position of the source in the caller's list.
        index: usize,
        /// The offending weights.
        bary: [f64; 3],
    },
    /// No source was given where at least one is needed.
    #[error("no source given")]
    NoSources,
    /// A radius that is negative or NaN (`+∞` is accepted and means "no limit").
    #[error("invalid radius {radius} (expected a number ≥ 0)")]
    InvalidRadius {
        /// The offending radius.
        radius: f64,
    },
    /// More samples requested than the mesh has vertices.
    #[error("{requested} samples requested but the mesh has only {n_vertices} vertices")]
    TooManySamples {
        /// Requested number of samples.
        requested: usize,
        /// Number of vertices of the mesh.
        n_vertices: usize,
    },
}
