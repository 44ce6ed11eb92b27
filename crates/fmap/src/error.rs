//! Typed errors of the functional-map crate.

use thiserror::Error;

/// Everything that can go wrong in `fmap`.
#[derive(Debug, Error)]
pub enum FmapError {
    /// An eigenbasis or descriptor computation failed.
    #[error("spectral: {0}")]
    Spectral(#[from] spectral::SpectralError),
    /// A geodesic computation failed (sparse matching).
    #[error("geodesics: {0}")]
    Geodesic(#[from] geodesics::GeodesicError),
    /// A mesh could not be normalized or read.
    #[error("mesh: {0}")]
    Mesh(#[from] meshio::MeshError),
    /// An argument is out of range or inconsistent (sizes, dimensions, options).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// A dense factorization or decomposition failed (non-finite data).
    #[error("linear algebra: {0}")]
    LinearAlgebra(String),
}

/// `Result` with [`FmapError`].
pub type Result<T, E = FmapError> = std::result::Result<T, E>;
