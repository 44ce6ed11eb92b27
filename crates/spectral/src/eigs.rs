//! The generalized eigenproblem `L φ = λ M φ`: options, the result type [`Basis`], the dense
//! path for small meshes and the dispatch to the shift-invert block Lanczos.

use faer::linalg::matmul::matmul;
use faer::sparse::linalg::matmul::sparse_dense_matmul;
use faer::{Accum, Mat, MatRef, Par};
use meshio::TriMesh;

use crate::error::{Result, SpectralError};
use crate::lanczos::{EigStats, KsParams, krylov_schur, sym_eig};
use crate::laplacian::{Laplacian, LaplacianKind};
use crate::shift_invert::{ShiftInvert, SymbolicAnalysis, check_mass, count_below};

/// Relative margin below λ_k of the inertia shift τ (eigenvalues in `[τ, λ_k]` are not checked).
const INERTIA_MARGIN: f64 = 1e-6;
/// Reruns allowed when the inertia check finds missing eigenvalues.
const MAX_INERTIA_RERUNS: usize = 8;

/// Which algorithm [`eigs`] uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EigMethod {
    /// Dense for `n ≤ dense_threshold`, Lanczos above.
    #[default]
    Auto,
    /// Dense generalized symmetric eigensolver (`M^{-1/2} L M^{-1/2}`, O(n³) time, O(n²) memory).
    Dense,
    /// Shift-invert thick-restart block Lanczos (Krylov–Schur).
    Lanczos,
}

/// Options of [`eigs`]. All fields have documented defaults ([`EigOptions::default`]).
#[derive(Clone, Debug)]
pub struct EigOptions {
    /// Shift σ in **area-normalized** units (default −0.01, as pyFM/scipy pipelines use on unit
    /// area meshes). Internally σ_mesh = σ / (total mass), so the solver behaves the same for a
    /// mesh in any units; eigenvalues are returned for the mesh as given. Must be negative.
    pub sigma: f64,
    /// Tolerance on the backward error of every returned pair (default 1e-10); see
    /// [`Basis::residuals`] for the definition.
    pub tol: f64,
    /// Lanczos block size b (default 8).
    pub block_size: usize,
    /// Krylov basis size m (default `max(2k, k + 4b)` rounded up to a multiple of b, capped so
    /// that `m + b ≤ n`).
    pub basis_size: Option<usize>,
    /// Ritz vectors kept at a thick restart (default: `m − b·max(1, ⌊(m − k)/(2b)⌋)`, i.e. about
    /// half of the surplus `m − k` is rebuilt per restart); rounded down to a multiple of b and
    /// clamped to `[k, m − b]`.
    pub restart_keep: Option<usize>,
    /// Maximal number of thick restarts (default 300).
    pub max_restarts: usize,
    /// Seed of the random start block (default 0x5EED). Same seed and input ⇒ identical bits
    /// with `par = Par::Seq`.
    pub seed: u64,
    /// [`EigMethod::Auto`] uses the dense path up to this many vertices (default 1000).
    pub dense_threshold: usize,
    /// Algorithm choice (default [`EigMethod::Auto`]).
    pub method: EigMethod,
    /// Parallelism of the factorization, solves and dense kernels (default `Par::Seq`; on
    /// small shared machines more threads were measured slower).
    pub par: Par,
    /// Check with a Sylvester inertia count (one LDLᵀ factorization of `L − τM`) that no
    /// eigenvalue below the k-th one was skipped, which a Krylov method can do for eigenspaces of
    /// multiplicity above the block size (e.g. many identical components); missing ones are
    /// searched for by rerunning with the found vectors locked (default true).
    pub inertia_check: bool,
    /// When true, a run that exhausts `max_restarts` returns the leading pairs that did converge
    /// (fewer than k) instead of [`SpectralError::NotConverged`] (default false). Every returned
    /// pair meets `tol` either way.
    pub allow_partial: bool,
}

impl Default for EigOptions {
    fn default() -> Self {
        EigOptions {
            sigma: -0.01,
            tol: 1e-10,
            block_size: 8,
            basis_size: None,
            restart_keep: None,
            max_restarts: 300,
            seed: 0x5EED,
            dense_threshold: 1000,
            method: EigMethod::Auto,
            par: Par::Seq,
            allow_partial: false,
            inertia_check: true,
        }
    }
}

/// A truncated Laplace–Beltrami eigenbasis: the `k` smallest eigenpairs of `L φ = λ M φ`.
#[derive(Clone, Debug)]
pub struct Basis {
    /// Eigenvalues λ, ascending, in the mesh's own units (1/length²). The first is ≈ 0 (one per
    /// connected component).
    pub eigenvalues: Vec<f64>,
    /// Eigenvectors Φ (n × k), **M-orthonormal**: `Φᵀ M Φ = I` (not Euclidean-orthonormal). Sign
    /// convention: the entry of largest magnitude of each column is positive.
    pub vectors: Mat<f64>,
    /// The lumped mass diagonal M the basis is orthonormal for (length n).
    pub mass: Vec<f64>,
    /// Backward error of each pair, `‖Lφ − λMφ‖₂ / ((‖L‖_∞ + |λ|·‖M‖_∞)·‖φ‖₂)` (Higham–Tisseur
    /// normwise backward error, with the ∞-norm bounding the 2-norm of the symmetric matrices):
    /// the pair is exact for matrices perturbed by this relative amount.
    pub residuals: Vec<f64>,
}

impl Basis {
    /// Number of pairs k.
    pub fn k(&self) -> usize {
        self.eigenvalues.len()
    }

    /// Number of vertices n.
    pub fn n(&self) -> usize {
        self.mass.len()
    }

    /// Spectral coefficients `Φᵀ M F` (k × q) of the functions in the columns of `f` (n × q):
    /// the A / B matrices of the paper's eq. (4). O(n k q).
    ///
    /// # Panics
    /// When `f.nrows() != n` (programmer error).
    pub fn project(&self, f: MatRef<'_, f64>) -> Mat<f64> {
        assert_eq!(f.nrows(), self.n(), "project: f must have n rows");
        let mut mf = f.to_owned();
        for j in 0..mf.ncols() {
            for (i, m) in self.mass.iter().enumerate() {
                mf[(i, j)] *= m;
            }
        }
        let mut out = Mat::<f64>::zeros(self.k(), f.ncols());
        matmul(
            out.as_mut(),
            Accum::Replace,
            self.vectors.as_ref().transpose(),
            mf.as_ref(),
            1.0,
            Par::Seq,
        );
        out
    }

    /// Functions `Φ C` (n × q) from spectral coefficients `coeffs` (k × q). O(n k q).
    ///
    /// # Panics
    /// When `coeffs.nrows() != k` (programmer error).
    pub fn reconstruct(&self, coeffs: MatRef<'_, f64>) -> Mat<f64> {
        assert_eq!(
            coeffs.nrows(),
            self.k(),
            "reconstruct: coeffs must have k rows"
        );
        let mut out = Mat::<f64>::zeros(self.n(), coeffs.ncols());
        matmul(
            out.as_mut(),
            Accum::Replace,
            self.vectors.as_ref(),
            coeffs,
            1.0,
            Par::Seq,
        );
        out
    }

    /// The first `k` pairs (all of them when `k ≥ self.k()`).
    pub fn truncated(&self, k: usize) -> Basis {
        let k = k.min(self.k());
        Basis {
            eigenvalues: self.eigenvalues[..k].to_vec(),
            vectors: self.vectors.as_ref().subcols(0, k).to_owned(),
            mass: self.mass.clone(),
            residuals: self.residuals[..k].to_vec(),
        }
    }

    /// `max_ij |(Φᵀ M Φ − I)_ij|`, the loss of M-orthonormality. O(n k²).
    pub fn orthonormality_error(&self) -> f64 {
        let g = self.project(self.vectors.as_ref());
        let mut worst = 0.0f64;
        for j in 0..g.ncols() {
            for i in 0..g.nrows() {
                let target = if i == j { 1.0 } else { 0.0 };
                worst = worst.max((g[(i, j)] - target).abs());
            }
        }
        worst
    }
}

/// Backward errors of the pairs `(λ_j, Φ[:, j])` (see [`Basis::residuals`]).
pub fn residuals(
    lap: &Laplacian,
    eigenvalues: &[f64],
    vectors: MatRef<'_, f64>,
    par: Par,
) -> Vec<f64> {
    let k = eigenvalues.len();
    let mut lphi = Mat::<f64>::zeros(vectors.nrows(), k);
    sparse_dense_matmul(
        lphi.as_mut(),
        Accum::Replace,
        lap.stiffness.as_ref(),
        vectors,
        1.0,
        par,
    );
    let lnorm = lap.stiffness_norm_inf();
    let mnorm = lap.mass.iter().copied().fold(0.0f64, f64::max);
    (0..k)
        .map(|j| {
            let lam = eigenvalues[j];
            let mut r2 = 0.0;
            let mut p2 = 0.0;
            for i in 0..vectors.nrows() {
                let p = vectors[(i, j)];
                let r = lphi[(i, j)] - lam * lap.mass[i] * p;
                r2 += r * r;
                p2 += p * p;
            }
            r2.sqrt() / ((lnorm + lam.abs() * mnorm) * p2.sqrt())
        })
        .collect()
}

/// Flips each column so that its entry of largest magnitude (first one on ties) is positive.
fn fix_signs(v: &mut Mat<f64>) {
    for j in 0..v.ncols() {
        let mut best = 0usize;
        for i in 0..v.nrows() {
            if v[(i, j)].abs() > v[(best, j)].abs() {
                best = i;
            }
        }
        if v[(best, j)] < 0.0 {
            for i in 0..v.nrows() {
                v[(i, j)] = -v[(i, j)];
            }
        }
    }
}

/// A reusable eigensolver: keeps the symbolic Cholesky analysis of the last Laplacian it saw and
/// reuses it for the next one when the sparsity pattern is identical (same connectivity), saving
/// the AMD ordering and the symbolic factorization.
#[derive(Clone, Debug)]
pub struct EigSolver {
    opts: EigOptions,
    symbolic: Option<SymbolicAnalysis>,
    stats: Option<EigStats>,
}

impl EigSolver {
    /// A solver with the given options and no cached analysis.
    pub fn new(opts: EigOptions) -> Self {
        EigSolver {
            opts,
            symbolic: None,
            stats: None,
        }
    }

    /// A solver starting from an existing analysis (e.g. shared between threads).
    pub fn with_symbolic(opts: EigOptions, symbolic: SymbolicAnalysis) -> Self {
        EigSolver {
            opts,
            symbolic: Some(symbolic),
            stats: None,
        }
    }

    /// The options.
    pub fn options(&self) -> &EigOptions {
        &self.opts
    }

    /// Statistics of the last Lanczos solve (`None` after a dense solve or before any).
    pub fn last_stats(&self) -> Option<&EigStats> {
        self.stats.as_ref()
    }

    /// The cached symbolic analysis, if any.
    pub fn symbolic(&self) -> Option<&SymbolicAnalysis> {
        self.symbolic.as_ref()
    }

    /// The `k` smallest eigenpairs of `L φ = λ M φ` (see [`eigs`]).
    ///
    /// # Errors
    /// As [`eigs`].
    pub fn solve(&mut self, lap: &Laplacian, k: usize) -> Result<Basis> {
        let o = &self.opts;
        let n = lap.n();
        if k == 0 || k > n {
            return Err(SpectralError::InvalidArgument(format!(
                "k = {k} eigenpairs requested for n = {n} vertices"
            )));
        }
        if lap.stiffness.nrows() != n || lap.stiffness.ncols() != n {
            return Err(SpectralError::InvalidArgument(format!(
                "stiffness is {}×{} but mass has length {n}",
                lap.stiffness.nrows(),
                lap.stiffness.ncols()
            )));
        }
        if o.sigma >= 0.0 || o.sigma.is_nan() || o.tol <= 0.0 || o.tol.is_nan() || o.block_size == 0
        {
            return Err(SpectralError::InvalidArgument(format!(
                "need sigma < 0, tol > 0, block_size ≥ 1 (got {}, {}, {})",
                o.sigma, o.tol, o.block_size
            )));
        }
        check_mass(&lap.mass)?;
        let use_dense = match o.method {
            EigMethod::Dense => true,
            EigMethod::Lanczos => false,
            EigMethod::Auto => n <= o.dense_threshold,
        };
        let b = o.block_size;
        let round_up = |x: usize| x.div_ceil(b) * b;
        let mut m = round_up(
            o.basis_size
                .unwrap_or((2 * k).max(k + 4 * b))
                .max(k + 2 * b),
        );
        if m + b > n {
            m = (n.saturating_sub(b) / b) * b;
        }
        if use_dense || m < k + b {
            if !use_dense && o.method == EigMethod::Lanczos {
                return Err(SpectralError::InvalidArgument(format!(
                    "k = {k} with block size {b} needs n ≥ {} for Lanczos (n = {n}); use the dense method",
                    k + 2 * b
                )));
            }
            return dense(lap, k, o);
        }
        let nexp = ((m - k) / (2 * b)).max(1);
        let keep = match o.restart_keep {
            Some(p) => (p / b * b).max(k.div_ceil(b) * b).min(m - b),
            None => m - nexp * b,
        };
        let area = lap.total_mass();
        let sigma = o.sigma / area;
        self.stats = None;
        let t_factor = std::time::Instant::now();
        let op = ShiftInvert::new(lap, sigma, o.par, self.symbolic.as_ref())?;
        let factor_s = t_factor.elapsed().as_secs_f64();
        self.symbolic = Some(op.symbolic().clone());
        let inv_sqrt: Vec<f64> = lap.mass.iter().map(|x| 1.0 / x.sqrt()).collect();
        let to_phi = |y: MatRef<'_, f64>| -> Mat<f64> {
            let mut phi = y.to_owned();
            for j in 0..phi.ncols() {
                for (i, s) in inv_sqrt.iter().enumerate() {
                    phi[(i, j)] *= s;
                }
            }
            phi
        };
        let prm = KsParams {
            k,
            block: b,
            basis: m,
            keep,
            tol: o.tol,
            max_restarts: o.max_restarts,
            seed: o.seed,
            par: o.par,
        };
        let par = o.par;
        let verify = |theta: &[f64], y: MatRef<'_, f64>| {
            let lam: Vec<f64> = theta.iter().map(|t| sigma + 1.0 / t).collect();
            residuals(lap, &lam, to_phi(y).as_ref(), par)
        };
        // Backward errors of the Ritz pairs predicted from the Krylov–Schur relation
        // `T V = V H + F E` (exact up to rounding): `T y − θ y = F g` with `g = E s`, so the pencil
        // residual is `L φ − λ M φ = −(1/θ) G g` with `G = (L − σM) M^{-1/2} F`, whose norm needs
        // only the b × b Gram matrix `GᵀG`; `‖φ‖₂ ≥ 1/√max(M)` bounds the denominator.
        let lnorm = lap.stiffness_norm_inf();
        let mnorm = lap.mass.iter().copied().fold(0.0f64, f64::max);
        let phi_lb = 1.0 / mnorm.sqrt();
        let estimate = |theta: &[f64], front: MatRef<'_, f64>, es: MatRef<'_, f64>| {
            let x = to_phi(front);
            let mut g = Mat::<f64>::zeros(x.nrows(), x.ncols());
            sparse_dense_matmul(
                g.as_mut(),
                Accum::Replace,
                lap.stiffness.as_ref(),
                x.as_ref(),
                1.0,
                par,
            );
            for j in 0..g.ncols() {
                for (i, &mi) in lap.mass.iter().enumerate() {
                    g[(i, j)] -= sigma * mi * x[(i, j)];
                }
            }
            let mut gram = Mat::<f64>::zeros(g.ncols(), g.ncols());
            matmul(
                gram.as_mut(),
                Accum::Replace,
                g.as_ref().transpose(),
                g.as_ref(),
                1.0,
                par,
            );
            let mut ge = Mat::<f64>::zeros(g.ncols(), es.ncols());
            matmul(ge.as_mut(), Accum::Replace, gram.as_ref(), es, 1.0, par);
            theta
                .iter()
                .enumerate()
                .map(|(i, &t)| {
                    let q: f64 = (0..es.nrows()).map(|r| es[(r, i)] * ge[(r, i)]).sum();
                    let lam = sigma + 1.0 / t;
                    q.max(0.0).sqrt() / (t.abs() * (lnorm + lam.abs() * mnorm) * phi_lb)
                })
                .collect::<Vec<f64>>()
        };
        let mut locked: Option<(Vec<f64>, Mat<f64>)> = None;
        let mut total = EigStats::default();
        let ks = loop {
            let run = KsParams {
                seed: o
                    .seed
                    .wrapping_add((total.inertia_reruns as u64).wrapping_mul(0x9E37_79B9)),
                ..prm.clone()
            };
            let out = krylov_schur(
                &op,
                &run,
                locked.as_ref().map(|(t, y)| (t.as_slice(), y.as_ref())),
                verify,
                estimate,
            )?;
            let ks = match out {
                Ok(ks) => ks,
                Err(f) => {
                    total.add(&f.partial.stats);
                    total.factor_s = factor_s;
                    self.stats = Some(total.clone());
                    if !o.allow_partial || f.partial.theta.is_empty() {
                        return Err(SpectralError::NotConverged {
                            converged: f.partial.theta.len(),
                            requested: k,
                            max_residual: f.max_residual,
                            iterations: f.partial.restarts,
                        });
                    }
                    break f.partial;
                }
            };
            total.add(&ks.stats);
            if !o.inertia_check {
                break ks;
            }
            // Sylvester check: every eigenvalue below τ = λ_k(1 − 1e-6) must be among ours.
            let lam: Vec<f64> = ks.theta.iter().map(|t| sigma + 1.0 / t).collect();
            let tau = lam[k - 1] - INERTIA_MARGIN * lam[k - 1].abs();
            let have = lam.iter().filter(|&&l| l < tau).count();
            let t_in = std::time::Instant::now();
            let below = count_below(lap, tau, op.symbolic(), o.par);
            total.inertia_s += t_in.elapsed().as_secs_f64();
            match below {
                Some(c) if c > have => {
                    if total.inertia_reruns >= MAX_INERTIA_RERUNS {
                        total.factor_s = factor_s;
                        self.stats = Some(total.clone());
                        return Err(SpectralError::MissingEigenvalues {
                            tau,
                            below: c,
                            found: have,
                        });
                    }
                    // Keep what was found (a multiple of b, leaving room to expand), search again.
                    let p0 = (have / b * b).min(keep);
                    locked = Some((
                        ks.theta[..p0].to_vec(),
                        ks.y.as_ref().subcols(0, p0).to_owned(),
                    ));
                    total.inertia_reruns += 1;
                }
                _ => break ks,
            }
        };
        total.factor_s = factor_s;
        self.stats = Some(total);
        let eigenvalues: Vec<f64> = ks.theta.iter().map(|t| sigma + 1.0 / t).collect();
        let mut vectors = to_phi(ks.y.as_ref());
        fix_signs(&mut vectors);
        Ok(Basis {
            eigenvalues,
            vectors,
            mass: lap.mass.clone(),
            residuals: ks.residuals,
        })
    }
}

/// The dense path: eigen-decomposition of `M^{-1/2} L M^{-1/2}`.
fn dense(lap: &Laplacian, k: usize, o: &EigOptions) -> Result<Basis> {
    let n = lap.n();
    let inv_sqrt: Vec<f64> = lap.mass.iter().map(|x| 1.0 / x.sqrt()).collect();
    let mut s = Mat::<f64>::zeros(n, n);
    let l = lap.stiffness.as_ref();
    for j in 0..n {
        for (&i, &v) in l.row_idx_of_col_raw(j).iter().zip(l.val_of_col(j)) {
            s[(i, j)] += v * inv_sqrt[i] * inv_sqrt[j];
        }
    }
    // exact symmetry of the input to the dense solver
    for j in 0..n {
        for i in 0..j {
            let x = 0.5 * (s[(i, j)] + s[(j, i)]);
            s[(i, j)] = x;
            s[(j, i)] = x;
        }
    }
    let (vals, u) = sym_eig(s.as_ref(), o.par)?;
    let eigenvalues = vals[..k].to_vec();
    let mut vectors = u.as_ref().subcols(0, k).to_owned();
    for j in 0..k {
        for (i, sc) in inv_sqrt.iter().enumerate() {
            vectors[(i, j)] *= sc;
        }
    }
    fix_signs(&mut vectors);
    let residuals = residuals(lap, &eigenvalues, vectors.as_ref(), o.par);
    if let Some(worst) = residuals.iter().copied().reduce(f64::max)
        && worst > o.tol
        && !o.allow_partial
    {
        return Err(SpectralError::NotConverged {
            converged: residuals.iter().take_while(|&&r| r <= o.tol).count(),
            requested: k,
            max_residual: worst,
            iterations: 0,
        });
    }
    Ok(Basis {
        eigenvalues,
        vectors,
        mass: lap.mass.clone(),
        residuals,
    })
}

/// The `k` smallest eigenpairs of `L φ = λ M φ` with `M = diag(lap.mass)`.
///
/// Dense for small n ([`EigOptions::dense_threshold`]), otherwise shift-invert block Lanczos on
/// `M^{1/2}(L − σM)^{-1}M^{1/2}` with σ = `opts.sigma / area`. Cost of the Lanczos path: one
/// sparse Cholesky (O(nnz(factor)) memory), then per restart about `(m − keep)/b` block solves
/// and O(n m²) of dense reorthogonalization (full: every new block is made orthogonal to the
/// whole basis); typically 2–6 restarts. When to stop is decided by a prediction of every
/// wanted pair's backward error from the Krylov–Schur relation (a b × b Gram matrix per
/// restart), pairs predicted 100× below `tol` are locked (no longer recombined), and the pairs
/// returned are always verified explicitly against the definition in [`Basis::residuals`].
///
/// # Errors
/// [`SpectralError::InvalidArgument`] (k = 0, k > n, σ ≥ 0, ...), [`SpectralError::ZeroMass`]
/// (unreferenced vertex), [`SpectralError::Factorization`], [`SpectralError::DenseEigen`],
/// [`SpectralError::NotConverged`] (unless `allow_partial`).
pub fn eigs(lap: &Laplacian, k: usize, opts: &EigOptions) -> Result<Basis> {
    EigSolver::new(opts.clone()).solve(lap, k)
}

/// Convenience: the cotangent Laplacian of `mesh` and its `k` smallest eigenpairs, in the mesh's
/// own units.
///
/// # Errors
/// As [`Laplacian::new`] and [`eigs`].
pub fn basis(mesh: &TriMesh, k: usize, opts: &EigOptions) -> Result<Basis> {
    let lap = Laplacian::new(mesh, LaplacianKind::Cotangent)?;
    eigs(&lap, k, opts)
}
