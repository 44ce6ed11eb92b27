//! Typed errors of the crate.

use thiserror::Error;

/// Failure of the spatial-map pipeline or of one of its building blocks.
#[derive(Debug, Error)]
pub enum CouplingError {
    /// A mesh could not be used (e.g. zero area when normalizing).
    #[error("{which} mesh: {source}")]
    Mesh {
        /// `"source"` or `"target"`.
        which: &'static str,
        /// The underlying mesh error.
        #[source]
        source: meshio::MeshError,
    },
    /// Geodesic distances could not be computed.
    #[error("{which} geodesics: {source}")]
    Geodesics {
        /// `"source"` or `"target"`.
        which: &'static str,
        /// The underlying error.
        #[source]
        source: geodesics::GeodesicError,
    },
    /// An input has the wrong size or content.
    #[error("invalid input {what}: {reason}")]
    InvalidInput {
        /// Which input.
        what: &'static str,
        /// What is wrong (with the sizes found).
        reason: String,
    },
    /// An option is out of range.
    #[error("invalid option {name}: {reason}")]
    InvalidOptions {
        /// Option name.
        name: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// The support pattern could not be built or is unusable for the constraints.
    #[error("support: {0}")]
    Pattern(#[from] optim::PatternError),
    /// A projection (initial point) failed, e.g. an infeasible support.
    #[error("initial projection: {0}")]
    Projection(#[from] optim::ProjectionError),
    /// The optimizer failed.
    #[error("optimization: {0}")]
    Optim(#[from] optim::OptimError),
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, CouplingError>;
