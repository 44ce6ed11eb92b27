//! # optim — sparse couplings on a fixed support
//!
//! Generic numerics for the spatial map of the paper (§4, §4.2): a coupling `U` (m × n,
//! target rows × source columns) is optimized on a FIXED sparsity pattern
//! ([`SparsePattern`], CSC with a CSR permutation; values are a plain `Vec<f64>` of length
//! nnz) over one of two convex sets, with FISTA ([`fista`]).
//!
//! ## The constraint sets and their exact projections
//!
//! With `s_N` (length n) and `s_M` (length m) the lumped vertex areas of source and target:
//!
//! * **Full matching, eq. 20** — the weighted transport polytope
//!   `U ≥ 0, U s_N = 1, Uᵀ s_M = 1` ([`TransportProjection`], [`project_transport_polytope`]).
//!   The projection `min ½‖U − V‖²` has the Lagrangian dual (a ∈ ℝᵐ, b ∈ ℝⁿ)
//!
//!   `D(a, b) = Σ_ij ½V_ij² − ½ Σ_ij max(0, V_ij − a_i s_N[j] − b_j s_M[i])² − Σ a − Σ b`,
//!
//!   concave and C¹ with `∇D = (U s_N − 1, Uᵀ s_M − 1)` at
//!   `U(a, b) = max(0, V − a s_Nᵀ − s_M bᵀ)` (the KKT conditions). Strong duality holds (linear
//!   constraints), so any maximizer gives THE projection, and the constraint residual is the
//!   only error: `U(a, b)` is the exact projection onto the set with right-hand sides perturbed
//!   by the residual, which is driven below `tol` (default 1e-10). Maximizing `D` over `b`
//!   with `a` fixed splits into one weighted-simplex threshold problem per column (and over
//!   `a` into one per row), solved exactly by sorting breakpoints: a sweep is O(nnz log nnz_col).
//!   The default [`TransportMethod::Newton`] alternates a column sweep, a row sweep and a
//!   semismooth Newton step `(H + μ Diag H) d = ∇D` with `H = A diag(U > 0) Aᵀ` (matrix-free,
//!   O(nnz) per CG iteration, `μ = min(10⁻², ‖∇D‖∞)`), accepted by an Armijo test on `D`; every
//!   part increases `D`, so the method converges. Measured on mesh-like local supports (g × g
//!   grid, 30 nearest target points per source point, far-from-feasible random input; bench
//!   `transport`): n = 5041, nnz = 151k: cold 10 outer / 458 CG iterations, 0.34 s; warm
//!   (input perturbed by 1e-3 relative, duals kept, as between FISTA calls) 2 / 156, 0.12 s.
//!   n = 50176, nnz = 1.5M: cold 36 / 2152, 17 s; warm 3 / 658, 6.0 s. The cost per CG
//!   iteration is linear in nnz (≈ 5–6 ns per entry); the CG count grows with the diameter of
//!   the support graph (≈ √n on a surface), so the total is superlinear. Known limitation: on
//!   supports with a very large graph diameter (e.g. a 1-D band of width 30 over 5000 columns)
//!   the truncated CG stalls and convergence is slow (use a larger `max_cg_iter`).
//!   Feasibility needs `Σ s_M = Σ s_N` on the whole support and on every connected component of
//!   it (checked up front, as are empty rows/columns); a Hall-type obstruction shows up as a
//!   stalled residual and is reported as [`ProjectionError::Infeasible`].
//! * **Partial matching, eq. 23** — the weighted multi-simplex `U ≥ 0, Uᵀ s_M = 1`
//!   ([`MultiSimplexProjection`], [`project_weighted_multisimplex`]): each column separately,
//!   `u_i = max(0, v_i − τ w_i)` with τ the root of a monotone piecewise-linear function found
//!   by sorting `v_i / w_i`. One pass, O(nnz log nnz_col), exact up to rounding. (The paper's
//!   change of variable `Ω = S_M U` turns this into the standard multi-simplex: use `w = 1`.)
//!
//! [`sinkhorn_scale`] scales a positive kernel on the support to satisfy both marginals
//! (`U = diag(r) K diag(c)`), the paper's suggested initial point.
//!
//! ## FISTA
//! [`fista`] minimizes any [`Objective`] (energy + gradient on the pattern) over any
//! [`Projection`], with backtracking on the Lipschitz constant, adaptive restart and a
//! best-iterate safeguard, logging every iteration ([`IterLog`]) and calling an optional
//! progress callback.
//!
//! ```
//! use std::sync::Arc;
//! use optim::{fista, FistaOptions, Objective, SparsePattern, TransportOptions, TransportProjection};
//!
//! // A 3 × 3 coupling on a tridiagonal support, uniform areas 1/3 (area-normalized shapes).
//! let entries = [(0, 0), (1, 0), (0, 1), (1, 1), (2, 1), (1, 2), (2, 2)];
//! let pattern = Arc::new(SparsePattern::from_entries(3, 3, &entries).unwrap());
//! let s = vec![1.0 / 3.0; 3];
//! let mut proj = TransportProjection::new(pattern.clone(), s.clone(), s.clone(),
//!     TransportOptions::default()).unwrap();
//!
//! // Objective: ½‖U − T‖² towards a target T, whose minimizer is the projection of T.
//! struct Dist(Vec<f64>);
//! impl Objective for Dist {
//!     fn eval(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
//!         let mut f = 0.0;
//!         for i in 0..x.len() { g[i] = x[i] - self.0[i]; f += 0.5 * g[i] * g[i]; }
//!         f
//!     }
//! }
//! let target = vec![3.0, 0.0, 0.0, 3.0, 0.0, 0.0, 3.0];
//! let x0 = vec![1.0; pattern.nnz()];
//! let res = fista(&mut Dist(target.clone()), &mut proj, &x0, &FistaOptions::default(), None).unwrap();
//! assert!(res.energy <= res.initial_energy);
//! // The identity-like coupling is feasible: U = 3 on the diagonal.
//! for &(i, v) in &[(0usize, 0usize), (1, 1), (2, 2)] {
//!     let q = pattern.find(i, v).unwrap();
//!     assert!((res.x[q] - 3.0).abs() < 1e-6);
//! }
//! ```
//!
//! Costs: pattern construction O(nnz); multi-simplex projection O(nnz log nnz_col); a
//! transport outer iteration O(nnz log nnz_col + n_cg · nnz); Sinkhorn O(nnz) per round.
//! Indices are 0-based. Everything is deterministic (the `rayon` feature only parallelizes
//! independent per-row/per-column work).

mod error;
mod fista;
mod pattern;
mod projection;
mod simplex;
mod sinkhorn;
mod transport;

pub use error::{OptimError, PatternError, ProjectionError};
pub use fista::{FistaOptions, FistaResult, IterLog, Objective, RestartScheme, StopReason, fista};
pub use pattern::SparsePattern;
pub use projection::{Projection, ProjectionInfo};
pub use simplex::{MultiSimplexProjection, project_weighted_multisimplex};
pub use sinkhorn::{SinkhornOptions, SinkhornResult, sinkhorn_scale};
pub use transport::{
    TransportMethod, TransportOptions, TransportProjection, project_transport_polytope,
    transport_polytope_violation,
};

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
