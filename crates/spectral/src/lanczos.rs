//! The thick-restart block Lanczos (Krylov–Schur) iteration on the shift-invert operator
//! (`shift_invert.rs`).
//!
//! The symmetric operator is `T = M^{1/2} (L − σM)^{-1} M^{1/2}` (σ < 0, so `L − σM` is
//! positive definite for a positive mass). Its eigenpairs `(θ, y)` give the generalized pairs of
//! `L φ = λ M φ` by `λ = σ + 1/θ`, `φ = M^{-1/2} y`; the largest θ are the smallest λ.

use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatMut, MatRef, Par};

use crate::error::{Result, SpectralError};
use crate::rng::SplitMix64;
use crate::shift_invert::ShiftInvert;

/// Work and wall-clock time spent in the phases of one Lanczos run (for tuning and reports).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EigStats {
    /// Thick restarts performed.
    pub restarts: usize,
    /// Applications of the operator to a block (one sparse solve pair each).
    pub block_solves: usize,
    /// Blocks that needed an extra Gram–Schmidt pass (out of `block_solves`): the second update
    /// of the first block of a cycle (orthogonalized by CGS2 against the whole basis), or a
    /// repeated full pass of a later block (DGKS criterion, after the local CGS2 and one full
    /// pass).
    pub reorth_applied: usize,
    /// Ritz pairs locked (deflated) at the last restart, the largest over inertia reruns.
    #[serde(default)]
    pub locked: usize,
    /// Krylov basis size m.
    pub basis_size: usize,
    /// Block size b.
    pub block_size: usize,
    /// Numeric Cholesky factorization (and symbolic analysis when not reused), seconds.
    pub factor_s: f64,
    /// Sparse triangular solves, seconds.
    pub solve_s: f64,
    /// Block Gram–Schmidt against the basis and in-block orthonormalization, seconds.
    pub orth_s: f64,
    /// Dense eigen-decompositions of the projected matrix and the backward-error predictions,
    /// seconds.
    pub rayleigh_ritz_s: f64,
    /// Basis compression at restarts and Ritz vector formation, seconds.
    pub restart_s: f64,
    /// Residual verification, seconds.
    pub verify_s: f64,
    /// Extra Lanczos runs started because the inertia check found missing eigenvalues.
    pub inertia_reruns: usize,
    /// The inertia (Sylvester) check, seconds.
    pub inertia_s: f64,
}

impl EigStats {
    /// Accumulates the work of another run (counts and times; sizes are taken from `o`).
    pub(crate) fn add(&mut self, o: &EigStats) {
        self.restarts += o.restarts;
        self.block_solves += o.block_solves;
        self.reorth_applied += o.reorth_applied;
        self.locked = self.locked.max(o.locked);
        self.basis_size = o.basis_size;
        self.block_size = o.block_size;
        self.solve_s += o.solve_s;
        self.orth_s += o.orth_s;
        self.rayleigh_ritz_s += o.rayleigh_ritz_s;
        self.restart_s += o.restart_s;
        self.verify_s += o.verify_s;
    }
}

/// Parameters of one Krylov–Schur run (already validated by the caller).
#[derive(Clone)]
pub(crate) struct KsParams {
    pub k: usize,
    pub block: usize,
    pub basis: usize,
    pub keep: usize,
    pub tol: f64,
    pub max_restarts: usize,
    pub seed: u64,
    pub par: Par,
}

/// Ritz pairs of T (θ descending), with their verified residuals.
pub(crate) struct KsOutput {
    pub theta: Vec<f64>,
    pub y: Mat<f64>,
    pub residuals: Vec<f64>,
    pub restarts: usize,
    pub stats: EigStats,
}

/// A run that stopped at `max_restarts`: the leading pairs that passed verification, and the
/// numbers for the error.
pub(crate) struct KsFailure {
    pub partial: KsOutput,
    pub max_residual: f64,
}

/// Dot product with eight independent partial sums (vectorizable; a fixed summation order, so
/// the result is deterministic).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 8];
    let (ac, ar) = a.split_at(n / 8 * 8);
    let (bc, br) = b.split_at(n / 8 * 8);
    for (x, y) in ac.chunks_exact(8).zip(bc.chunks_exact(8)) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ar.iter().zip(br) {
        tail += x * y;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// Euclidean norm of column `j` of `x` (through [`dot`] when the column is contiguous).
fn col_norm(x: MatRef<'_, f64>, j: usize) -> f64 {
    let c = x.col(j);
    match c.try_as_col_major() {
        Some(c) => norm(c.as_slice()),
        None => (0..c.nrows()).map(|i| c[i] * c[i]).sum::<f64>().sqrt(),
    }
}

fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// Column `j` of a contiguous n × b column-major buffer, and the columns before it.
fn split_col(w: &mut [f64], n: usize, j: usize) -> (&[f64], &mut [f64]) {
    let (left, right) = w.split_at_mut(j * n);
    (left, &mut right[..n])
}

/// Orthonormalizes the columns of `w` (n × b, contiguous) among themselves after they were made
/// orthogonal to `prior` (column by column, CGS with one reorthogonalization), writing the triangular factor into `r`. A column
/// that is numerically dependent (norm ≤ 1e-13 of its norm before any orthogonalization) is
/// replaced by a random vector orthogonal to `prior` and the previous columns, with a zero
/// diagonal entry in `r`: the Krylov–Schur relation stays exact to that level.
fn block_orthonormalize(
    prior: MatRef<'_, f64>,
    w: &mut [f64],
    n: usize,
    b: usize,
    orig_norms: &[f64],
    r: &mut Mat<f64>,
    rng: &mut SplitMix64,
    par: Par,
) {
    r.fill(0.0);
    let mut cj = Mat::<f64>::zeros(b, 1);
    for j in 0..b {
        if j > 0 {
            // CGS2 of column j against the previous ones, as two GEMVs per pass.
            for _pass in 0..2 {
                let (left, wj) = split_col(w, n, j);
                let q = MatRef::from_column_major_slice(&left[..j * n], n, j);
                let mut wm = MatMut::from_column_major_slice_mut(wj, n, 1);
                project(cj.as_mut().subrows_mut(0, j), q, wm.rb(), par);
                matmul(
                    wm.rb_mut(),
                    Accum::Add,
                    q,
                    cj.as_ref().subrows(0, j),
                    -1.0,
                    par,
                );
                for i in 0..j {
                    r[(i, j)] += cj[(i, 0)];
                }
            }
        }
        let (_, wj) = split_col(w, n, j);
        let nrm = norm(wj);
        if nrm > 1e-13 * orig_norms[j] && nrm > f64::MIN_POSITIVE {
            wj.iter_mut().for_each(|x| *x /= nrm);
            r[(j, j)] = nrm;
            continue;
        }
        // Numerically dependent: refill with a random direction.
        loop {
            {
                let (_, wj) = split_col(w, n, j);
                wj.iter_mut().for_each(|x| *x = rng.next_signed());
            }
            for _pass in 0..2 {
                let (left, wj) = split_col(w, n, j);
                if prior.ncols() > 0 {
                    let mut c = Mat::<f64>::zeros(prior.ncols(), 1);
                    matmul(
                        c.as_mut(),
                        Accum::Replace,
                        prior.transpose(),
                        MatRef::from_column_major_slice(&*wj, n, 1),
                        1.0,
                        par,
                    );
                    matmul(
                        MatMut::from_column_major_slice_mut(&mut *wj, n, 1),
                        Accum::Add,
                        prior,
                        c.as_ref(),
                        -1.0,
                        par,
                    );
                }
                for i in 0..j {
                    let qi = &left[i * n..(i + 1) * n];
                    let c = dot(qi, wj);
                    axpy(-c, qi, wj);
                }
            }
            let (_, wj) = split_col(w, n, j);
            let nrm = norm(wj);
            if nrm > 1e-8 * (n as f64).sqrt() {
                wj.iter_mut().for_each(|x| *x /= nrm);
                break;
            }
        }
    }
}

/// `c ← Vᵀ W` for a tall V (n × p) and a narrow W (n × b), computed as `(Wᵀ V)ᵀ`: with faer's
/// GEMM that orientation does not repack V and was measured about 2× faster for n = 5000,
/// p = 128–224, b = 4–8.
fn project(mut c: MatMut<'_, f64>, v: MatRef<'_, f64>, w: MatRef<'_, f64>, par: Par) {
    let mut ct = Mat::<f64>::zeros(w.ncols(), v.ncols());
    matmul(ct.as_mut(), Accum::Replace, w.transpose(), v, 1.0, par);
    c.copy_from(ct.transpose());
}

/// Rows per chunk of the fused update/projection in [`cgs2`] (the chunk of V stays in cache).
const CGS_CHUNK: usize = 128;

/// Block classical Gram–Schmidt with one reorthogonalization, `W ← (I − V Vᵀ)² W`, as GEMMs.
/// `c1`, `c2` receive the two coefficient blocks (their sum is `Vᵀ W_original`). The update
/// of the first pass and the projection of the second are fused per row chunk, so V is streamed
/// three times instead of four (the kernel is memory-bound for narrow blocks). The second update
/// is skipped (and `c2` zeroed) when every column's second-pass coefficients are already below
/// `REORTH_SKIP` times its norm, i.e. when it would change W by less than that relative amount.
/// Returns whether the second update was applied.
fn cgs2(
    v: MatRef<'_, f64>,
    mut w: MatMut<'_, f64>,
    mut c1: MatMut<'_, f64>,
    mut c2: MatMut<'_, f64>,
    par: Par,
) -> bool {
    let n = v.nrows();
    project(c1.rb_mut(), v, w.rb(), par);
    c2.fill(0.0);
    let mut r0 = 0;
    while r0 < n {
        let r = CGS_CHUNK.min(n - r0);
        let vc = v.subrows(0, n).subrows(r0, r);
        let mut wc = w.rb_mut().subrows_mut(r0, r);
        matmul(wc.rb_mut(), Accum::Add, vc, c1.rb(), -1.0, Par::Seq);
        matmul(
            c2.rb_mut(),
            Accum::Add,
            vc.transpose(),
            wc.rb(),
            1.0,
            Par::Seq,
        );
        r0 += r;
    }
    let negligible = (0..w.ncols()).all(|j| {
        let wn = col_norm(w.rb(), j);
        col_norm(c2.rb(), j) <= REORTH_SKIP * wn
    });
    if negligible {
        c2.fill(0.0);
        return false;
    }
    let mut r0 = 0;
    while r0 < n {
        let r = CGS_CHUNK.min(n - r0);
        matmul(
            w.rb_mut().subrows_mut(r0, r),
            Accum::Add,
            v.subrows(r0, r),
            c2.rb(),
            -1.0,
            Par::Seq,
        );
        r0 += r;
    }
    true
}

/// DGKS threshold (Daniel, Gragg, Kaufman & Stewart 1976): a Gram–Schmidt pass that leaves a
/// column with less than this fraction of its norm is repeated.
const DGKS_ETA: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Orthogonalization of a block `W = T q_j` that is not the first of its cycle, as
/// `(I − V Vᵀ)^{1..2} (I − Q Qᵀ)² W` with `Q = V[:, lo..]` (the predecessor and current blocks):
/// in exact arithmetic W has no component outside Q (three-term block recurrence of a symmetric
/// operator), so the large coefficients and the cancellation are handled by the cheap local CGS2,
/// and one full pass over V (two streams, instead of the three of [`cgs2`]) removes the
/// rounding-level rest. The full pass is repeated only for a column that it shrinks below
/// [`DGKS_ETA`] of its norm (then it had removed more than rounding error). `c1` receives the
/// local coefficients (rows `lo..`, zero above), `c2` those of the full passes; the sum is
/// `Vᵀ W_original` up to rounding. Returns whether a repeated full pass was needed.
fn local_then_full(
    v: MatRef<'_, f64>,
    lo: usize,
    mut w: MatMut<'_, f64>,
    mut c1: MatMut<'_, f64>,
    mut c2: MatMut<'_, f64>,
    par: Par,
) -> bool {
    let cur = v.ncols();
    let q = v.subcols(lo, cur - lo);
    c1.fill(0.0);
    let mut cl = Mat::<f64>::zeros(cur - lo, w.ncols());
    for _pass in 0..2 {
        project(cl.as_mut(), q, w.rb(), par);
        matmul(w.rb_mut(), Accum::Add, q, cl.as_ref(), -1.0, par);
        let mut dst = c1.rb_mut().subrows_mut(lo, cur - lo);
        for j in 0..dst.ncols() {
            for i in 0..dst.nrows() {
                dst[(i, j)] += cl[(i, j)];
            }
        }
    }
    let mut cf = Mat::<f64>::zeros(cur, w.ncols());
    c2.fill(0.0);
    let mut repeated = false;
    for pass in 0..3 {
        let before: Vec<f64> = (0..w.ncols()).map(|j| col_norm(w.rb(), j)).collect();
        project(cf.as_mut(), v, w.rb(), par);
        matmul(w.rb_mut(), Accum::Add, v, cf.as_ref(), -1.0, par);
        for j in 0..cf.ncols() {
            for i in 0..cur {
                c2[(i, j)] += cf[(i, j)];
            }
        }
        let ok = (0..w.ncols()).all(|j| col_norm(w.rb(), j) >= DGKS_ETA * before[j]);
        if ok {
            break;
        }
        // A column (numerically) in span(V) is left to the rank-deficiency handling of
        // `block_orthonormalize` after at most three passes.
        repeated = pass < 2;
    }
    repeated
}

/// Locking threshold: at a restart, the leading Ritz pairs whose predicted backward error is at
/// most `LOCK_FACTOR · ktol` (a hundred times below the tolerance) are locked: their vectors stay
/// fixed in the basis, their couplings to the rest of the projected matrix (of the size of their
/// residual) are dropped, and the Rayleigh–Ritz step and the basis compression only work on the
/// rest. New vectors are still orthogonalized against them. Every returned pair, locked or not,
/// is verified explicitly; a locked pair that fails is unlocked.
const LOCK_FACTOR: f64 = 1e-2;

/// Rows per chunk of the in-place basis compression at a thick restart.
const RESTART_CHUNK: usize = 256;

/// See [`cgs2`]: second-pass corrections below this relative size are not applied.
const REORTH_SKIP: f64 = 1e-14;

/// Symmetric eigendecomposition of a small dense matrix (lower triangle read), ascending.
pub(crate) fn sym_eig(a: MatRef<'_, f64>, par: Par) -> Result<(Vec<f64>, Mat<f64>)> {
    use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
    let n = a.nrows();
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    let req = self_adjoint_evd_scratch::<f64>(n, ComputeEigenvectors::Yes, par, Default::default());
    let mut buf = MemBuffer::new(req);
    self_adjoint_evd(
        a,
        s.as_mut(),
        Some(u.as_mut()),
        par,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|e| SpectralError::DenseEigen(format!("{e:?}")))?;
    let vals = (0..n).map(|i| s[i]).collect();
    Ok((vals, u))
}

/// Thick-restart block Lanczos in Krylov–Schur form on `op`, for the `k` largest eigenvalues.
///
/// `verify(theta, y)` returns the residual (as defined by the caller) of each candidate Ritz pair;
/// the iteration ends when the `k` leading Ritz pairs all have residual ≤ `prm.tol`.
/// `estimate(theta, F, E S)` predicts the same residuals without forming the Ritz vectors, from
/// the frontier block `F = V[:, m..m+b]` and the Krylov–Schur coupling `E S` (b × k) of the Ritz
/// pairs (`T y_i − θ_i y_i = F (E S)[:, i]` up to rounding); all k predictions ≤ `ktol` decide
/// when to verify; `ktol` starts at `prm.tol` and is tightened ×0.01 (down to 1e-15) whenever
/// verification fails.
///
/// `locked` = `(θ, Y)` with orthonormal Y (n × p₀, p₀ a multiple of b and < m) seeds the basis
/// with (nearly) invariant vectors found earlier; the random start block is then made orthogonal
/// to them, so the run searches the rest of the spectrum while keeping them.
pub(crate) fn krylov_schur(
    op: &ShiftInvert,
    prm: &KsParams,
    locked: Option<(&[f64], MatRef<'_, f64>)>,
    mut verify: impl FnMut(&[f64], MatRef<'_, f64>) -> Vec<f64>,
    mut estimate: impl FnMut(&[f64], MatRef<'_, f64>, MatRef<'_, f64>) -> Vec<f64>,
) -> Result<std::result::Result<KsOutput, KsFailure>> {
    let n = op.n();
    let (b, m, k, par) = (prm.block, prm.basis, prm.k, prm.par);
    debug_assert!(
        m.is_multiple_of(b)
            && prm.keep.is_multiple_of(b)
            && prm.keep >= k
            && prm.keep < m
            && m + b <= n
    );
    let mut rng = SplitMix64::new(prm.seed);
    let mut v = Mat::<f64>::zeros(n, m + b);
    let mut h = Mat::<f64>::zeros(m, m);
    let mut e = Mat::<f64>::zeros(b, m);
    let mut w = vec![0.0; n * b];
    let mut c = Mat::<f64>::zeros(m + b, b);
    let mut c2 = Mat::<f64>::zeros(m + b, b);
    let mut r = Mat::<f64>::zeros(b, b);
    let mut buf = MemBuffer::new(op.apply_scratch(b));

    // Start block: random, orthonormalized (against the locked vectors too).
    let p0 = locked.map_or(0, |(t, _)| t.len());
    if let Some((theta0, y0)) = locked {
        v.as_mut().subcols_mut(0, p0).copy_from(y0);
        for (i, &t) in theta0.iter().enumerate() {
            h[(i, i)] = t;
        }
    }
    w.iter_mut().for_each(|x| *x = rng.next_signed());
    if p0 > 0 {
        let prior = v.as_ref().subcols(0, p0);
        let mut c0 = Mat::<f64>::zeros(p0, b);
        for _pass in 0..2 {
            let mut wm = MatMut::from_column_major_slice_mut(&mut w, n, b);
            matmul(
                c0.as_mut(),
                Accum::Replace,
                prior.transpose(),
                wm.rb(),
                1.0,
                par,
            );
            matmul(wm.rb_mut(), Accum::Add, prior, c0.as_ref(), -1.0, par);
        }
    }
    let ones = vec![1.0; b];
    block_orthonormalize(
        v.as_ref().subcols(0, p0),
        &mut w,
        n,
        b,
        &ones,
        &mut r,
        &mut rng,
        par,
    );
    v.as_mut()
        .subcols_mut(p0, b)
        .copy_from(MatRef::from_column_major_slice(&w, n, b));

    let mut stats = EigStats {
        basis_size: m,
        block_size: b,
        ..Default::default()
    };
    let mut active = p0;
    // First column of the current cycle's expansion (its first block couples to every vector
    // kept at the restart, the later ones only to their predecessor block in exact arithmetic).
    let mut cycle_start = p0;
    // Locked Ritz pairs: V[:, :nl] with H[:nl, :nl] = diag(θ) and no coupling to the rest.
    let mut nl = 0usize;
    let mut ktol = prm.tol;
    let mut restarts = 0usize;
    loop {
        // Expansion: T V_front, CGS2 against the basis, block QR.
        while active < m {
            let cur = active + b;
            {
                let mut wm = MatMut::from_column_major_slice_mut(&mut w, n, b);
                wm.copy_from(v.as_ref().subcols(active, b));
                let t = Instant::now();
                op.apply_in_place(wm, MemStack::new(&mut buf));
                stats.solve_s += t.elapsed().as_secs_f64();
                stats.block_solves += 1;
            }
            let t_orth = Instant::now();
            let orig: Vec<f64> = w.chunks_exact(n).map(norm).collect();
            let vb = v.as_ref().subcols(0, cur);
            {
                let wm = MatMut::from_column_major_slice_mut(&mut w, n, b);
                let applied = if active == cycle_start {
                    cgs2(
                        vb,
                        wm,
                        c.as_mut().subrows_mut(0, cur),
                        c2.as_mut().subrows_mut(0, cur),
                        par,
                    )
                } else {
                    local_then_full(
                        vb,
                        active - b,
                        wm,
                        c.as_mut().subrows_mut(0, cur),
                        c2.as_mut().subrows_mut(0, cur),
                        par,
                    )
                };
                stats.reorth_applied += applied as usize;
            }
            for j in 0..b {
                for i in 0..cur {
                    // Couplings to locked vectors are dropped (deflation, see `LOCK_FACTOR`).
                    let x = if i < nl { 0.0 } else { c[(i, j)] + c2[(i, j)] };
                    h[(i, active + j)] = x;
                    if i < active {
                        h[(active + j, i)] = x;
                    }
                }
            }
            for j in 0..b {
                for i in 0..j {
                    let x = 0.5 * (h[(active + i, active + j)] + h[(active + j, active + i)]);
                    h[(active + i, active + j)] = x;
                    h[(active + j, active + i)] = x;
                }
            }
            block_orthonormalize(vb, &mut w, n, b, &orig, &mut r, &mut rng, par);
            v.as_mut()
                .subcols_mut(cur, b)
                .copy_from(MatRef::from_column_major_slice(&w, n, b));
            e.fill(0.0);
            e.as_mut().subcols_mut(active, b).copy_from(r.as_ref());
            active = cur;
            stats.orth_s += t_orth.elapsed().as_secs_f64();
        }

        // Rayleigh–Ritz on the unlocked part of the projected matrix; θ descending.
        let t_rr = Instant::now();
        let (theta, s_act) = loop {
            let q = m - nl;
            let (asc, s_asc) = sym_eig(h.as_ref().subrows(nl, q).subcols(nl, q), par)?;
            let mut theta: Vec<f64> = (0..nl).map(|i| h[(i, i)]).collect();
            theta.extend(asc.iter().rev());
            if nl > 0 && theta[nl] > theta[nl - 1] {
                // A new Ritz value above a locked one: unlock (H stays a valid projection).
                nl = 0;
                continue;
            }
            let mut s_act = Mat::<f64>::zeros(q, q);
            for j in 0..q {
                s_act
                    .as_mut()
                    .col_mut(j)
                    .copy_from(s_asc.as_ref().col(q - 1 - j));
            }
            break (theta, s_act);
        };
        let q = m - nl;
        let mut es = Mat::<f64>::zeros(b, m);
        matmul(
            es.as_mut().subcols_mut(nl, q),
            Accum::Replace,
            e.as_ref().subcols(nl, q),
            s_act.as_ref(),
            1.0,
            par,
        );
        let bwd = estimate(
            &theta[..k],
            v.as_ref().subcols(m, b),
            es.as_ref().subcols(0, k),
        );
        let nconv = (0..k).take_while(|&i| bwd[i] <= ktol).count();
        stats.rayleigh_ritz_s += t_rr.elapsed().as_secs_f64();
        let last = restarts >= prm.max_restarts;
        let mut unlock = false;
        if nconv == k || (last && nconv > 0) {
            let t_y = Instant::now();
            // Locked pairs count as converged (bwd = 0 above), so nconv ≥ nl.
            let mut y = Mat::<f64>::zeros(n, nconv);
            y.as_mut()
                .subcols_mut(0, nl)
                .copy_from(v.as_ref().subcols(0, nl));
            matmul(
                y.as_mut().subcols_mut(nl, nconv - nl),
                Accum::Replace,
                v.as_ref().subcols(nl, q),
                s_act.as_ref().subcols(0, nconv - nl),
                1.0,
                par,
            );
            stats.restart_s += t_y.elapsed().as_secs_f64();
            let t_v = Instant::now();
            let res = verify(&theta[..nconv], y.as_ref());
            stats.verify_s += t_v.elapsed().as_secs_f64();
            let good = res.iter().take_while(|&&x| x <= prm.tol).count();
            if good == k {
                return Ok(Ok(KsOutput {
                    theta: theta[..k].to_vec(),
                    y,
                    residuals: res,
                    restarts,
                    stats,
                }));
            }
            if last {
                let max_residual = res
                    .iter()
                    .copied()
                    .fold(0.0f64, f64::max)
                    .max((nconv..k).map(|i| bwd[i]).fold(0.0f64, f64::max));
                let y = y.as_ref().subcols(0, good).to_owned();
                return Ok(Err(KsFailure {
                    partial: KsOutput {
                        theta: theta[..good].to_vec(),
                        y,
                        residuals: res[..good].to_vec(),
                        restarts,
                        stats,
                    },
                    max_residual,
                }));
            }
            if nconv == k {
                ktol = (ktol * 1e-2).max(1e-15);
            }
            // A locked pair that fails verification is unlocked after this restart, so that
            // its coupling to new vectors is recorded again.
            unlock = res[..nl].iter().any(|&x| x > prm.tol);
        } else if last {
            let max_residual = (0..k).map(|i| bwd[i]).fold(0.0f64, f64::max);
            return Ok(Err(KsFailure {
                partial: KsOutput {
                    theta: Vec::new(),
                    y: Mat::zeros(n, 0),
                    residuals: Vec::new(),
                    restarts,
                    stats,
                },
                max_residual,
            }));
        }

        // Thick restart: keep the `keep` leading Ritz vectors and the frontier block; lock the
        // leading pairs that are converged well below the tolerance.
        restarts += 1;
        stats.restarts = restarts;
        let t_rs = Instant::now();
        let p = prm.keep;
        let nl_new = nl
            + (nl..k.min(p))
                .take_while(|&i| bwd[i] <= LOCK_FACTOR * ktol)
                .count();
        // V[:, nl..p] ← V[:, nl..m] S_act[:, :p − nl], in place by row chunks (no n × p
        // temporary); the locked columns are unchanged.
        let mut tmp = Mat::<f64>::zeros(RESTART_CHUNK.min(n), p - nl);
        let mut r0 = 0;
        while r0 < n {
            let rows = RESTART_CHUNK.min(n - r0);
            matmul(
                tmp.as_mut().subrows_mut(0, rows),
                Accum::Replace,
                v.as_ref().subrows(r0, rows).subcols(nl, q),
                s_act.as_ref().subcols(0, p - nl),
                1.0,
                par,
            );
            v.as_mut()
                .subrows_mut(r0, rows)
                .subcols_mut(nl, p - nl)
                .copy_from(tmp.as_ref().subrows(0, rows));
            r0 += rows;
        }
        let front = v.as_ref().subcols(m, b).to_owned();
        v.as_mut().subcols_mut(p, b).copy_from(front.as_ref());
        h.fill(0.0);
        for i in 0..p {
            h[(i, i)] = theta[i];
        }
        e.fill(0.0);
        e.as_mut()
            .subcols_mut(nl_new, p - nl_new)
            .copy_from(es.as_ref().subcols(nl_new, p - nl_new));
        nl = if unlock { 0 } else { nl_new };
        stats.locked = nl;
        active = p;
        cycle_start = p;
        stats.restart_s += t_rs.elapsed().as_secs_f64();
    }
}
