//! Typed errors of the crate.

/// Everything that can go wrong when building a Laplacian, solving the eigenproblem or computing
/// descriptors. Each variant carries the context needed to act on it.
#[derive(Debug, thiserror::Error)]
pub enum SpectralError {
    /// The mesh has no faces (or only faces with repeated corners), so there is no operator.
    #[error("the mesh has no usable faces")]
    EmptyMesh,
    /// A vertex has zero (or non-finite) lumped mass: it is in no face, or only in zero-area
    /// faces. `M^{-1/2}` does not exist and `L − σM` is singular there. Remove unreferenced
    /// vertices (meshio repair) or use [`crate::LaplacianKind::Robust`], whose mollified
    /// intrinsic areas are positive for every referenced vertex.
    #[error(
        "vertex {vertex} has mass {mass} ({count} vertices with non-positive mass in total); \
             unreferenced vertices or all-degenerate neighbourhoods make L − σM singular"
    )]
    ZeroMass {
        /// The first offending vertex (0-based).
        vertex: usize,
        /// Its mass.
        mass: f64,
        /// How many vertices have non-positive mass.
        count: usize,
    },
    /// The request does not fit the problem (e.g. `k > n`, `k = 0`).
    #[error("invalid request: {0}")]
    InvalidArgument(String),
    /// The sparse Cholesky factorization of `L − σM` failed.
    #[error("sparse Cholesky of L − σM (σ = {sigma}) failed: {message}")]
    Factorization {
        /// The shift, in the mesh's own units (1/length²).
        sigma: f64,
        /// What faer reported.
        message: String,
    },
    /// The dense eigensolver (small-n path or the Rayleigh–Ritz step) failed.
    #[error("dense symmetric eigensolver failed: {0}")]
    DenseEigen(String),
    /// The iterative solver stopped before all requested pairs met the tolerance and the caller
    /// did not allow a partial result ([`crate::EigOptions::allow_partial`]).
    #[error(
        "eigensolver did not converge: {converged} of {requested} pairs converged after \
             {iterations} restarts (largest residual {max_residual:.3e})"
    )]
    NotConverged {
        /// Number of leading (smallest) pairs that met the tolerance.
        converged: usize,
        /// Number requested.
        requested: usize,
        /// Largest residual among the requested pairs.
        max_residual: f64,
        /// Restart cycles performed.
        iterations: usize,
    },
    /// The inertia check found more eigenvalues below `tau` than the Lanczos runs could
    /// recover (eigenspaces of very high multiplicity); increase the block size.
    #[error(
        "inertia check: {below} eigenvalues lie below {tau:e} but only {found} were found; \
             increase EigOptions::block_size"
    )]
    MissingEigenvalues {
        /// The shift of the check (mesh units).
        tau: f64,
        /// Eigenvalues below `tau` according to Sylvester's law of inertia.
        below: usize,
        /// Eigenvalues below `tau` among those computed.
        found: usize,
    },
    /// A descriptor argument is out of range (a landmark index ≥ n, a basis without a
    /// positive eigenvalue, ...).
    #[error("descriptor: {0}")]
    Descriptor(String),
}

/// Result alias of the crate.
pub type Result<T, E = SpectralError> = std::result::Result<T, E>;
