//! # spectral — Laplace–Beltrami operators, eigenbases and spectral descriptors
//!
//! * [`Laplacian`]: the cotangent stiffness matrix `L` (symmetric PSD, `L·1 = 0`, off-diagonals
//!   `−½(cot α + cot β)`) and the lumped mass `s_i = ⅓ Σ` adjacent face areas (paper §3), or a
//!   robust variant ([`LaplacianKind::Robust`]: intrinsic Delaunay on the mollified tufted cover,
//!   Sharp & Crane 2020) for degenerate and non-manifold meshes; [`diagnose`] tells which one a
//!   mesh needs.
//! * [`eigs`]: the k smallest pairs of `L φ = λ M φ`, by a dense solver for small meshes or by our
//!   shift-invert thick-restart block Lanczos (Krylov–Schur) on faer's sparse Cholesky; the result
//!   [`Basis`] is M-orthonormal (`Φᵀ M Φ = I`), ascending, with a backward error per pair
//!   ([`Basis::residuals`]), and deterministic for a given seed. Unconverged pairs are never
//!   returned silently ([`SpectralError::NotConverged`], or an explicit partial result with
//!   [`EigOptions::allow_partial`]); a Sylvester inertia count checks that no eigenvalue below
//!   λ_k was skipped ([`EigOptions::inertia_check`]).
//! * [`descriptors`]: heat and wave kernel signatures ([`hks`], [`wks`]) and their
//!   landmark-conditioned versions, mass-normalized, n × q.
//! * [`chiral_descriptors`]: `n · (∇f × ∇g)` of descriptor pairs, which changes sign under
//!   mirroring (tells left from right).
//! * [`biharmonic_embedding`]: rows whose Euclidean distances are biharmonic distances.
//!
//! ```
//! use spectral::{basis, EigOptions};
//! let sphere = meshio::primitives::icosphere(2); // unit sphere, 162 vertices
//! let b = basis(&sphere, 4, &EigOptions::default()).unwrap();
//! assert!(b.eigenvalues[0].abs() < 1e-9);
//! // l = 1 has eigenvalue l(l+1) = 2 on the unit sphere (≈, discretization error)
//! for l in &b.eigenvalues[1..4] { assert!((l - 2.0).abs() < 0.05); }
//! assert!(b.orthonormality_error() < 1e-10);
//! ```
//!
//! Costs: building `L` is O(n + f). The Lanczos path factors `L − σM` once (fill-reducing AMD
//! ordering; the symbolic analysis can be reused, see [`EigSolver`]), then every restart costs
//! about `(m − keep)/b` block solves and O(n·m²) flops of reorthogonalization (m ≈ 2k).
//! Units: everything is in the mesh's own units (λ in 1/length²); the shift is specified in
//! area-normalized units and scaled internally.

mod chiral;
pub mod descriptors;
mod distances;
mod eigs;
mod error;
pub mod intrinsic;
mod lanczos;
mod laplacian;
mod rng;
mod shift_invert;

pub use chiral::chiral_descriptors;
pub use descriptors::{HksOptions, WksOptions, hks, hks_landmarks, wks, wks_landmarks};
pub use distances::biharmonic_embedding;
pub use eigs::{Basis, EigMethod, EigOptions, EigSolver, basis, eigs, residuals};
pub use error::{Result, SpectralError};
pub use intrinsic::{RobustOptions, RobustReport};
pub use lanczos::EigStats;
pub use laplacian::{
    DEGENERATE_FACE_RATIO, Laplacian, LaplacianDiagnostics, LaplacianKind, diagnose, needs_robust,
};
pub use shift_invert::{ShiftInvert, SymbolicAnalysis};

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
