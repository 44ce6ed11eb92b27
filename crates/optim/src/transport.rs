//! Projection onto the weighted transport polytope on a pattern (the full constraints of
//! eq. 20): `U ≥ 0, U s_N = 1, Uᵀ s_M = 1`.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::error::ProjectionError;
use crate::pattern::{SparsePattern, check_len};
use crate::projection::{
    Breakpoint, Projection, ProjectionInfo, check_finite, map_segments, simplex_tau,
};

/// How the dual of the transport projection is maximized.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TransportMethod {
    /// Each outer iteration: one exact column sweep, one exact row sweep, then one regularized
    /// semismooth Newton step on the joint dual (Jacobi-preconditioned CG, Armijo line search
    /// on the dual). Default; typically converges in a handful of outer iterations.
    Newton,
    /// Exact block coordinate ascent only (column sweep, row sweep). Cheaper per iteration,
    /// linear convergence that slows down on supports with a large graph diameter.
    BlockCoordinate,
}

/// Options of the transport projection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TransportOptions {
    /// Stop when the max constraint residual is `≤ tol` (the right-hand sides are 1, so this is
    /// relative). Default `1e-10`.
    pub tol: f64,
    /// Max outer iterations before [`ProjectionError::NotConverged`]. Default `2000`.
    pub max_iter: usize,
    /// Dual solver. Default [`TransportMethod::Newton`].
    pub method: TransportMethod,
    /// Max conjugate-gradient iterations per Newton step. Default `300`.
    pub max_cg_iter: usize,
    /// Stall test: after `stall_window` outer iterations the violation must have dropped below
    /// `stall_factor` × its value `stall_window` iterations earlier, else
    /// [`ProjectionError::Infeasible`] (on an infeasible support the violation converges to a
    /// positive constant while the duals diverge). `0` disables the test. Default `100`.
    pub stall_window: usize,
    /// See `stall_window`. Default `0.99`.
    pub stall_factor: f64,
    /// Relative tolerance of the mass consistency checks `Σ s_M = Σ s_N` (whole support and
    /// each connected component). Default `1e-11`.
    pub mass_tol: f64,
}

impl Default for TransportOptions {
    fn default() -> Self {
        Self {
            tol: 1e-10,
            max_iter: 2000,
            method: TransportMethod::Newton,
            max_cg_iter: 300,
            stall_window: 100,
            stall_factor: 0.99,
            mass_tol: 1e-11,
        }
    }
}

/// Armijo constant of the Newton line search on the dual.
const ARMIJO: f64 = 1e-4;
/// Max step halvings of the Newton line search.
const MAX_HALVINGS: usize = 30;
/// Cap of the Newton regularization `μ = min(MU_MAX, ‖∇D‖∞)` (relative to the Hessian diagonal).
const MU_MAX: f64 = 1e-2;
/// Cap of the CG forcing term `η = min(ETA_MAX, sqrt(‖∇D‖∞))`.
const ETA_MAX: f64 = 0.1;

/// Checks the data of a transport problem on `p`: lengths, strictly positive finite weights,
/// no empty row or column, `Σ s_M = Σ s_N`, and the same balance on every connected component
/// of the support's bipartite row/column graph (a necessary condition for feasibility).
/// Cost O(nnz α(nnz)).
pub(crate) fn validate_transport(
    p: &SparsePattern,
    s_n: &[f64],
    s_m: &[f64],
    mass_tol: f64,
) -> Result<(), ProjectionError> {
    check_len("s_n", p.ncols(), s_n.len())?;
    check_len("s_m", p.nrows(), s_m.len())?;
    for (what, w) in [("s_n", s_n), ("s_m", s_m)] {
        for (index, &value) in w.iter().enumerate() {
            if !(value.is_finite() && value > 0.0) {
                return Err(ProjectionError::InvalidWeight {
                    what,
                    index,
                    value,
                    requirement: "finite and > 0",
                });
            }
        }
    }
    if let Some(col) = p.nnz_per_col().iter().position(|&c| c == 0) {
        return Err(ProjectionError::EmptyColumn { col });
    }
    if let Some(row) = p.nnz_per_row().iter().position(|&c| c == 0) {
        return Err(ProjectionError::EmptyRow { row });
    }
    let target_mass: f64 = s_m.iter().sum();
    let source_mass: f64 = s_n.iter().sum();
    let scale = target_mass.max(source_mass);
    if (target_mass - source_mass).abs() > mass_tol * scale {
        return Err(ProjectionError::MassMismatch {
            target_mass,
            source_mass,
        });
    }
    // Connected components of the bipartite graph: nodes 0..m are rows, m..m+n columns.
    let (m, n) = (p.nrows(), p.ncols());
    let mut parent: Vec<usize> = (0..m + n).collect();
    fn root(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for j in 0..n {
        for &i in p.col_rows(j) {
            let (ri, rj) = (root(&mut parent, i as usize), root(&mut parent, m + j));
            if ri != rj {
                parent[ri.max(rj)] = ri.min(rj);
            }
        }
    }
    let mut tgt = vec![0.0; m + n];
    let mut src = vec![0.0; m + n];
    for i in 0..m {
        let r = root(&mut parent, i);
        tgt[r] += s_m[i];
    }
    for j in 0..n {
        let r = root(&mut parent, m + j);
        src[r] += s_n[j];
    }
    // Roots are the smallest node of their component, a row since no row or column is empty.
    for r in 0..m {
        if parent[r] == r && (tgt[r] - src[r]).abs() > mass_tol * scale {
            return Err(ProjectionError::ComponentMassMismatch {
                row: r,
                target_mass: tgt[r],
                source_mass: src[r],
            });
        }
    }
    Ok(())
}

/// Max constraint violation of `u` (residuals of the row and column constraints and of `u ≥ 0`).
fn transport_violation(p: &SparsePattern, s_n: &[f64], s_m: &[f64], u: &[f64]) -> f64 {
    if u.len() != p.nnz() || u.iter().any(|x| !x.is_finite()) {
        return f64::INFINITY;
    }
    let mut g = vec![0.0; p.nrows() + p.ncols()];
    gradient(p, s_n, s_m, u, &mut g);
    let neg = u.iter().fold(0.0f64, |acc, &x| acc.max(-x));
    g.iter().fold(neg, |acc, &x| acc.max(x.abs()))
}

/// `g = (U s_N − 1, Uᵀ s_M − 1)`: the gradient of the dual, the constraint residuals.
fn gradient(p: &SparsePattern, s_n: &[f64], s_m: &[f64], u: &[f64], g: &mut [f64]) {
    let m = p.nrows();
    let rows = p.row_idx();
    g[..m].fill(-1.0);
    for j in 0..p.ncols() {
        let mut cs = -1.0;
        for q in p.col_range(j) {
            let i = rows[q] as usize;
            g[i] += u[q] * s_n[j];
            cs += u[q] * s_m[i];
        }
        g[m + j] = cs;
    }
}

/// The borrowed problem data and the reusable buffers of one solve.
struct Solver<'a> {
    p: &'a SparsePattern,
    s_n: &'a [f64],
    s_m: &'a [f64],
    opts: &'a TransportOptions,
}

/// Scratch buffers kept between calls (sizes nnz and m + n).
#[derive(Debug, Clone, Default)]
struct Work {
    r: Vec<f64>,
    r_new: Vec<f64>,
    g: Vec<f64>,
    diag: Vec<f64>,
    d: Vec<f64>,
    res: Vec<f64>,
    z: Vec<f64>,
    dir: Vec<f64>,
    q: Vec<f64>,
    x_new: Vec<f64>,
}

impl Work {
    fn resize(&mut self, nnz: usize, k: usize) {
        for v in [&mut self.r, &mut self.r_new] {
            v.resize(nnz, 0.0);
        }
        for v in [
            &mut self.g,
            &mut self.diag,
            &mut self.d,
            &mut self.res,
            &mut self.z,
            &mut self.dir,
            &mut self.q,
            &mut self.x_new,
        ] {
            v.resize(k, 0.0);
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Solver<'_> {
    /// `r_p = v_p − a_i s_N[j] − b_j s_M[i]` (the unclipped primal; `U = max(0, r)`).
    fn residuals(&self, v: &[f64], x: &[f64], r: &mut [f64]) {
        let m = self.p.nrows();
        let rows = self.p.row_idx();
        for j in 0..self.p.ncols() {
            let (bj, snj) = (x[m + j], self.s_n[j]);
            for q in self.p.col_range(j) {
                let i = rows[q] as usize;
                r[q] = v[q] - x[i] * snj - bj * self.s_m[i];
            }
        }
    }

    /// Exact maximization of the dual over the column multipliers b (a fixed).
    fn column_sweep(&self, v: &[f64], x: &mut [f64]) {
        let p = self.p;
        let m = p.nrows();
        let (xa, xb) = x.split_at_mut(m);
        let xa: &[f64] = xa;
        let rows = p.row_idx();
        map_segments(xb, |j, bp: &mut Vec<Breakpoint>| {
            bp.clear();
            let snj = self.s_n[j];
            for q in p.col_range(j) {
                let i = rows[q] as usize;
                let val = v[q] - xa[i] * snj;
                let w = self.s_m[i];
                bp.push((val / w, w * val, w * w));
            }
            simplex_tau(bp, 1.0)
        });
    }

    /// Exact maximization of the dual over the row multipliers a (b fixed).
    fn row_sweep(&self, v: &[f64], x: &mut [f64]) {
        let p = self.p;
        let m = p.nrows();
        let (xa, xb) = x.split_at_mut(m);
        let xb: &[f64] = xb;
        let (cols, pos) = (p.row_cols(), p.row_positions());
        map_segments(xa, |i, bp: &mut Vec<Breakpoint>| {
            bp.clear();
            let smi = self.s_m[i];
            for k in p.row_range(i) {
                let j = cols[k] as usize;
                let val = v[pos[k]] - xb[j] * smi;
                let w = self.s_n[j];
                bp.push((val / w, w * val, w * w));
            }
            simplex_tau(bp, 1.0)
        });
    }

    /// `out = (H + μ Diag(H)) x` restricted to the active entries (`r > 0`), where
    /// `H = A diag(active) Aᵀ` is the generalized Hessian of the negated dual.
    fn hess_vec(&self, r: &[f64], diag: &[f64], mu: f64, x: &[f64], out: &mut [f64]) {
        let m = self.p.nrows();
        let rows = self.p.row_idx();
        for (o, (&dk, &xk)) in out.iter_mut().zip(diag.iter().zip(x)) {
            *o = mu * dk * xk;
        }
        for j in 0..self.p.ncols() {
            let (snj, xbj) = (self.s_n[j], x[m + j]);
            let mut acc = 0.0;
            for q in self.p.col_range(j) {
                if r[q] > 0.0 {
                    let i = rows[q] as usize;
                    let smi = self.s_m[i];
                    let e = x[i] * snj + xbj * smi;
                    out[i] += snj * e;
                    acc += smi * e;
                }
            }
            out[m + j] += acc;
        }
    }

    /// One semismooth Newton step on the dual from `x`; returns the CG iterations used.
    /// On entry `w.r` holds the residuals at `x`. Leaves `x` unchanged if the line search fails.
    fn newton_step(&self, v: &[f64], x: &mut [f64], w: &mut Work) -> usize {
        let p = self.p;
        let m = p.nrows();
        let rows = p.row_idx();
        // Gradient of the dual and Hessian diagonal on the active set.
        for (uq, &rq) in w.r_new.iter_mut().zip(&w.r) {
            *uq = rq.max(0.0);
        }
        gradient(p, self.s_n, self.s_m, &w.r_new, &mut w.g);
        w.diag.fill(0.0);
        for j in 0..p.ncols() {
            let snj = self.s_n[j];
            let mut acc = 0.0;
            for q in p.col_range(j) {
                if w.r[q] > 0.0 {
                    let i = rows[q] as usize;
                    let smi = self.s_m[i];
                    w.diag[i] += snj * snj;
                    acc += smi * smi;
                }
            }
            w.diag[m + j] = acc;
        }
        let ginf = w.g.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
        if ginf == 0.0 {
            return 0;
        }
        // Coordinates without active entries are left to the sweeps.
        for (gk, &dk) in w.g.iter_mut().zip(&w.diag) {
            if dk == 0.0 {
                *gk = 0.0;
            }
        }
        let mu = ginf.min(MU_MAX);
        let eta = ginf.sqrt().min(ETA_MAX);
        // Preconditioned CG on (H + μ Diag) d = g, starting from d = 0.
        w.d.fill(0.0);
        w.res.copy_from_slice(&w.g);
        let gnorm = dot(&w.g, &w.g).sqrt();
        let prec = |res: &[f64], diag: &[f64], z: &mut [f64]| {
            for ((zk, &rk), &dk) in z.iter_mut().zip(res).zip(diag) {
                *zk = if dk > 0.0 {
                    rk / (dk * (1.0 + mu))
                } else {
                    0.0
                };
            }
        };
        prec(&w.res, &w.diag, &mut w.z);
        w.dir.copy_from_slice(&w.z);
        let mut rz = dot(&w.res, &w.z);
        let mut cg = 0;
        while cg < self.opts.max_cg_iter {
            cg += 1;
            self.hess_vec(&w.r, &w.diag, mu, &w.dir, &mut w.q);
            let pq = dot(&w.dir, &w.q);
            if pq.is_nan() || pq <= 0.0 {
                break;
            }
            let alpha = rz / pq;
            for k in 0..w.d.len() {
                w.d[k] += alpha * w.dir[k];
                w.res[k] -= alpha * w.q[k];
            }
            if dot(&w.res, &w.res).sqrt() <= eta * gnorm {
                break;
            }
            prec(&w.res, &w.diag, &mut w.z);
            let rz_new = dot(&w.res, &w.z);
            let beta = rz_new / rz;
            rz = rz_new;
            for k in 0..w.dir.len() {
                w.dir[k] = w.z[k] + beta * w.dir[k];
            }
        }
        let gd = dot(&w.g, &w.d);
        if !(gd > 0.0 && gd.is_finite()) {
            return cg;
        }
        // Armijo backtracking on the dual D(x) = Σ ½v² − ½ Σ max(0, r)² − Σ x, using the
        // cancellation-free increment ΔD = ½ Σ (u_old − u_new)(u_old + u_new) − t Σ d.
        let sum_d: f64 = w.d.iter().sum();
        let mut t = 1.0;
        for _ in 0..MAX_HALVINGS {
            for k in 0..x.len() {
                w.x_new[k] = x[k] + t * w.d[k];
            }
            self.residuals(v, &w.x_new, &mut w.r_new);
            let mut dd = 0.0;
            for (&ro, &rn) in w.r.iter().zip(&w.r_new) {
                let (uo, un) = (ro.max(0.0), rn.max(0.0));
                dd += 0.5 * (uo - un) * (uo + un);
            }
            dd -= t * sum_d;
            if dd >= ARMIJO * t * gd {
                x.copy_from_slice(&w.x_new);
                return cg;
            }
            t *= 0.5;
        }
        cg
    }

    /// Runs the dual ascent from the duals `x` (warm start) and writes `U` into `out`.
    fn solve(
        &self,
        v: &[f64],
        x: &mut [f64],
        w: &mut Work,
        out: &mut [f64],
    ) -> Result<ProjectionInfo, ProjectionError> {
        let p = self.p;
        w.resize(p.nnz(), p.nrows() + p.ncols());
        let viol_of = |w: &mut Work, x: &[f64], out: &mut [f64]| {
            self.residuals(v, x, &mut w.r);
            for (o, &r) in out.iter_mut().zip(&w.r) {
                *o = r.max(0.0);
            }
            gradient(p, self.s_n, self.s_m, out, &mut w.g);
            w.g.iter().fold(0.0f64, |a, &g| a.max(g.abs()))
        };
        let mut viol = viol_of(w, x, out);
        let mut history = vec![viol];
        let mut inner = 0;
        let mut iterations = 0;
        while viol.is_nan() || viol > self.opts.tol {
            if iterations >= self.opts.max_iter {
                return Err(ProjectionError::NotConverged {
                    violation: viol,
                    iterations,
                });
            }
            iterations += 1;
            self.column_sweep(v, x);
            self.row_sweep(v, x);
            if self.opts.method == TransportMethod::Newton {
                self.residuals(v, x, &mut w.r);
                inner += self.newton_step(v, x, w);
            }
            if x.iter().any(|t| !t.is_finite()) {
                return Err(ProjectionError::Infeasible {
                    violation: viol,
                    iterations,
                });
            }
            viol = viol_of(w, x, out);
            history.push(viol);
            let win = self.opts.stall_window;
            if win > 0
                && iterations >= win
                && viol > self.opts.tol
                && viol > self.opts.stall_factor * history[iterations - win]
            {
                return Err(ProjectionError::Infeasible {
                    violation: viol,
                    iterations,
                });
            }
        }
        Ok(ProjectionInfo {
            iterations,
            inner_iterations: inner,
            violation: viol,
        })
    }
}

/// Euclidean projection onto the weighted transport polytope restricted to a pattern
/// (eq. 20's constraints): `minimize ‖U − V‖²_F` over `U ≥ 0` on the pattern with
/// `Σ_j U_ij s_N[j] = 1` for every row i and `Σ_i U_ij s_M[i] = 1` for every column j.
///
/// One-off version of [`TransportProjection`] (cold start from zero duals); see the crate
/// docs for the method. Inputs: `s_n` (length n) and `s_m` (length m) strictly positive with
/// equal sums (area-normalized shapes: both 1); `v`, `out` of length nnz in CSC order.
///
/// # Errors
/// Malformed input; [`ProjectionError::EmptyRow`] / [`ProjectionError::EmptyColumn`];
/// [`ProjectionError::MassMismatch`] / [`ProjectionError::ComponentMassMismatch`] when the
/// masses cannot balance; [`ProjectionError::Infeasible`] when the violation stalls (a
/// Hall-type obstruction of the support); [`ProjectionError::NotConverged`] at `max_iter`.
pub fn project_transport_polytope(
    pattern: &SparsePattern,
    s_n: &[f64],
    s_m: &[f64],
    v: &[f64],
    out: &mut [f64],
    opts: &TransportOptions,
) -> Result<ProjectionInfo, ProjectionError> {
    validate_transport(pattern, s_n, s_m, opts.mass_tol)?;
    pattern.check_values("v", v)?;
    pattern.check_values("out", out)?;
    check_finite("v", v)?;
    let mut x = vec![0.0; pattern.nrows() + pattern.ncols()];
    let mut w = Work::default();
    Solver {
        p: pattern,
        s_n,
        s_m,
        opts,
    }
    .solve(v, &mut x, &mut w, out)
}

/// Stateful [`Projection`] onto the weighted transport polytope (eq. 20); see
/// [`project_transport_polytope`]. Validates the data once, keeps the dual variables between
/// calls (warm start: consecutive FISTA iterates are close, so a call typically needs one or
/// two outer iterations) and reuses its scratch buffers (≈ 2 nnz + 10 (m + n) floats).
#[derive(Debug, Clone)]
pub struct TransportProjection {
    pattern: Arc<SparsePattern>,
    s_n: Vec<f64>,
    s_m: Vec<f64>,
    opts: TransportOptions,
    duals: Vec<f64>,
    work: Work,
}

impl TransportProjection {
    /// Builds the projection; `s_n` (length n) and `s_m` (length m) are the lumped vertex areas
    /// of source and target (strictly positive, equal sums).
    ///
    /// # Errors
    /// As [`project_transport_polytope`] for the data checks.
    pub fn new(
        pattern: Arc<SparsePattern>,
        s_n: Vec<f64>,
        s_m: Vec<f64>,
        opts: TransportOptions,
    ) -> Result<Self, ProjectionError> {
        validate_transport(&pattern, &s_n, &s_m, opts.mass_tol)?;
        let duals = vec![0.0; pattern.nrows() + pattern.ncols()];
        Ok(Self {
            pattern,
            s_n,
            s_m,
            opts,
            duals,
            work: Work::default(),
        })
    }

    /// The pattern.
    pub fn pattern(&self) -> &Arc<SparsePattern> {
        &self.pattern
    }

    /// The options.
    pub fn options(&self) -> &TransportOptions {
        &self.opts
    }

    /// Replaces the options (the duals are kept).
    pub fn set_options(&mut self, opts: TransportOptions) {
        self.opts = opts;
    }

    /// Current dual variables: row multipliers `a` (length m) and column multipliers `b`
    /// (length n); the last projection is `U_ij = max(0, V_ij − a_i s_N[j] − b_j s_M[i])`.
    pub fn duals(&self) -> (&[f64], &[f64]) {
        self.duals.split_at(self.pattern.nrows())
    }

    /// Forgets the warm start (duals back to zero).
    pub fn reset_duals(&mut self) {
        self.duals.fill(0.0);
    }
}

impl Projection for TransportProjection {
    fn project(&mut self, v: &[f64], out: &mut [f64]) -> Result<ProjectionInfo, ProjectionError> {
        self.pattern.check_values("v", v)?;
        self.pattern.check_values("out", out)?;
        check_finite("v", v)?;
        let solver = Solver {
            p: &self.pattern,
            s_n: &self.s_n,
            s_m: &self.s_m,
            opts: &self.opts,
        };
        let saved = self.duals.clone();
        let res = solver.solve(v, &mut self.duals, &mut self.work, out);
        if res.is_err() {
            // A failed solve may leave diverged duals; keep the last good warm start.
            self.duals = saved;
        }
        res
    }

    fn violation(&self, u: &[f64]) -> f64 {
        transport_violation(&self.pattern, &self.s_n, &self.s_m, u)
    }
}

/// Max constraint violation of `u` for the transport polytope on `pattern` (residuals of
/// `U s_N = 1`, `Uᵀ s_M = 1` and `U ≥ 0`); `f64::INFINITY` for a wrong length or non-finite
/// entries. Cost O(nnz).
pub fn transport_polytope_violation(
    pattern: &SparsePattern,
    s_n: &[f64],
    s_m: &[f64],
    u: &[f64],
) -> f64 {
    if s_n.len() != pattern.ncols() || s_m.len() != pattern.nrows() {
        return f64::INFINITY;
    }
    transport_violation(pattern, s_n, s_m, u)
}
