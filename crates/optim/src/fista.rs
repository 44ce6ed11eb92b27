//! FISTA (Beck & Teboulle 2009) with backtracking, adaptive restart (O'Donoghue & Candès 2015)
//! and a best-iterate safeguard, over a convex set given by a [`Projection`].

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::error::OptimError;
use crate::projection::Projection;

/// A smooth (possibly non-convex) objective `F(x)` on value vectors of a fixed length.
pub trait Objective {
    /// Returns `F(x)` and writes `∇F(x)` into `grad` (same length as `x`; every entry must be
    /// written). Called at feasible iterates and at extrapolated points that may lie slightly
    /// outside the feasible set (e.g. with small negative entries).
    fn eval(&mut self, x: &[f64], grad: &mut [f64]) -> f64;

    /// The per-term energies of the last [`eval`](Self::eval) (e.g. `("data", 0.3)`), for the
    /// log. Default: none.
    fn terms(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }

    /// Whether `F` is a quadratic polynomial (its gradient is affine). [`fista`] then forms the
    /// gradient and value at each extrapolated point `y = x_{k+1} + β (x_{k+1} − x_k)` from the
    /// two last evaluations, `∇F(y) = (1 + β) ∇F(x_{k+1}) − β ∇F(x_k)` and
    /// `F(y) = F(x_{k+1}) + ½ ⟨∇F(x_{k+1}) + ∇F(y), y − x_{k+1}⟩` — exact for a quadratic up to
    /// rounding — and skips the second objective evaluation of every iteration (half the cost
    /// when the objective dominates). Returning `true` for a non-quadratic `F` makes the
    /// extrapolated gradients wrong. Default `false`.
    fn is_quadratic(&self) -> bool {
        false
    }
}

/// When to reset the momentum (O'Donoghue & Candès 2015).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RestartScheme {
    /// Plain FISTA.
    Never,
    /// Restart when the energy increases: `F(x_{k+1}) > F(x_k)`.
    Function,
    /// Restart when the step opposes the momentum: `⟨y_k − x_{k+1}, x_{k+1} − x_k⟩ > 0`.
    Gradient,
    /// Either test. Default.
    Both,
}

/// Options of [`fista`]. All defaults are listed on the fields.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FistaOptions {
    /// Max iterations. Default `500`.
    pub max_iter: usize,
    /// Stop when `|F(x_{k+1}) − F(x_k)| / max(|F(x_k)|, 1e-300) < tol_f` for `patience`
    /// consecutive iterations. Default `1e-9`.
    pub tol_f: f64,
    /// See `tol_f`. Default `5`.
    pub patience: usize,
    /// Stop when the gradient-mapping norm `L ‖y_k − P(y_k − ∇F(y_k)/L)‖₂` (at the extrapolated
    /// point, `= x_k` after a restart) is `< tol_g`; absolute, in the units of ∇F; `0` disables.
    /// Default `1e-10`.
    pub tol_g: f64,
    /// Initial Lipschitz estimate `L₀` (step `1/L₀`). `None`: estimated from one extra
    /// gradient at `x₀ − h ∇F(x₀)`. Default `None`.
    pub initial_lipschitz: Option<f64>,
    /// Backtracking factor η > 1: `L ← η L` until the quadratic upper bound holds. Default `2`.
    pub backtrack_factor: f64,
    /// Factor in `(0, 1]` applied to `L` after every accepted step so the step can grow again
    /// (`1` = monotone L as in the original FISTA). Default `0.95`.
    pub lipschitz_shrink: f64,
    /// Max backtracking steps per iteration before stopping with
    /// [`StopReason::LineSearchFailed`]. Default `60`.
    pub max_backtracks: usize,
    /// Momentum restart rule. Default [`RestartScheme::Both`].
    pub restart: RestartScheme,
}

impl Default for FistaOptions {
    fn default() -> Self {
        Self {
            max_iter: 500,
            tol_f: 1e-9,
            patience: 5,
            tol_g: 1e-10,
            initial_lipschitz: None,
            backtrack_factor: 2.0,
            lipschitz_shrink: 0.95,
            max_backtracks: 60,
            restart: RestartScheme::Both,
        }
    }
}

/// One line of the optimization log (iteration 0 is the projected starting point).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterLog {
    /// Iteration number.
    pub iter: usize,
    /// `F(x_k)`.
    pub energy: f64,
    /// Per-term energies at `x_k` (from [`Objective::terms`]).
    pub terms: Vec<(String, f64)>,
    /// Accepted step `1/L`.
    pub step: f64,
    /// Constraint violation of `x_k` ([`Projection::violation`]).
    pub violation: f64,
    /// Whether the momentum was reset after this iteration.
    pub restarted: bool,
    /// Backtracking steps this iteration.
    pub backtracks: usize,
    /// Gradient-mapping norm `L ‖y − x_k‖₂` (0 at iteration 0).
    pub grad_map_norm: f64,
    /// Outer iterations of the projection calls this iteration (summed over backtracks).
    pub projection_iterations: usize,
    /// Wall-clock seconds since the start of [`fista`].
    pub seconds: f64,
}

/// Why [`fista`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StopReason {
    /// Relative energy change below `tol_f` for `patience` iterations.
    EnergyTolerance,
    /// Gradient-mapping norm below `tol_g`.
    GradientTolerance,
    /// `max_iter` reached.
    MaxIterations,
    /// Backtracking did not find a step within `max_backtracks` (e.g. a kink of a non-smooth
    /// term); the best iterate so far is returned.
    LineSearchFailed,
}

/// Result of [`fista`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FistaResult {
    /// The best (lowest-energy) feasible iterate, including the projected starting point.
    pub x: Vec<f64>,
    /// `F(x)`.
    pub energy: f64,
    /// Energy of the projected starting point `P(x₀)`; `energy ≤ initial_energy` always.
    pub initial_energy: f64,
    /// Iteration at which `x` was found (0 = the starting point).
    pub best_iter: usize,
    /// Iterations performed.
    pub iterations: usize,
    /// Why it stopped.
    pub stop: StopReason,
    /// Final Lipschitz estimate L.
    pub lipschitz: f64,
    /// Per-iteration log, `log[0]` being the starting point.
    pub log: Vec<IterLog>,
}

/// Relative slack of the sufficient-decrease test, absorbing rounding in `F`.
const DESCENT_SLACK: f64 = 1e-14;
/// Relative energy difference below which `F(x_{k+1})` and `F(y_k)` are treated as equal up to
/// rounding, and backtracking switches to the curvature test
/// `⟨∇F(x_{k+1}) − ∇F(y_k), x_{k+1} − y_k⟩ ≤ L ‖x_{k+1} − y_k‖²` (as TFOCS does).
const ENERGY_NOISE: f64 = 1e-10;
/// Relative size of the probe step used to estimate `L₀`.
const PROBE: f64 = 1e-6;

fn norm2(a: &[f64]) -> f64 {
    a.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

fn finite(f: f64, g: &[f64]) -> bool {
    f.is_finite() && g.iter().all(|x| x.is_finite())
}

fn owned_terms<O: Objective>(obj: &O) -> Vec<(String, f64)> {
    obj.terms()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
}

fn validate(opts: &FistaOptions) -> Result<(), OptimError> {
    let bad = |name, reason| Err(OptimError::InvalidOptions { name, reason });
    if !(opts.backtrack_factor > 1.0 && opts.backtrack_factor.is_finite()) {
        return bad("backtrack_factor", "must be finite and > 1");
    }
    if !(opts.lipschitz_shrink > 0.0 && opts.lipschitz_shrink <= 1.0) {
        return bad("lipschitz_shrink", "must be in (0, 1]");
    }
    if !(opts.tol_f >= 0.0 && opts.tol_g >= 0.0) {
        return bad("tol_f/tol_g", "must be >= 0");
    }
    if let Some(l) = opts.initial_lipschitz
        && !(l > 0.0 && l.is_finite())
    {
        return bad("initial_lipschitz", "must be finite and > 0");
    }
    Ok(())
}

/// Minimizes a smooth objective over the convex set of `proj` with accelerated projected
/// gradient (FISTA, Beck & Teboulle 2009):
///
/// `x_{k+1} = P(y_k − ∇F(y_k)/L)`, `t_{k+1} = (1 + √(1 + 4t_k²))/2`,
/// `y_{k+1} = x_{k+1} + (t_k − 1)/t_{k+1} (x_{k+1} − x_k)`,
///
/// with backtracking (`L ← ηL` until `F(x_{k+1}) ≤ F(y_k) + ⟨∇F(y_k), x_{k+1} − y_k⟩ +
/// L/2 ‖x_{k+1} − y_k‖²`, or, once the two energies agree to 1e-10 relative and the value test
/// drowns in rounding, until `⟨∇F(x_{k+1}) − ∇F(y_k), x_{k+1} − y_k⟩ ≤ L ‖x_{k+1} − y_k‖²`;
/// then `L ← shrink · L`), adaptive momentum restart (O'Donoghue &
/// Candès 2015, [`RestartScheme`]), and a monotone safeguard: the best feasible iterate is
/// returned, so the result never has a higher energy than the projected start `P(x₀)` — also
/// for non-convex objectives, where FISTA converges to a stationary point only in practice.
///
/// Cost per iteration: one objective evaluation and one projection per backtracking trial,
/// plus one evaluation at the extrapolated point (skipped after a restart, and always for a
/// quadratic objective, see [`Objective::is_quadratic`]). `callback` is
/// called with every log line, including the starting point.
///
/// # Errors
/// [`OptimError::Projection`] if a projection fails (including a wrong length of `x0`,
/// reported by the projection as a [`crate::PatternError::LengthMismatch`]),
/// [`OptimError::NonFiniteObjective`] if the energy or gradient at the start or an
/// extrapolated point is not finite (a non-finite trial point is treated as a failed
/// backtracking step), [`OptimError::InvalidOptions`].
pub fn fista<O: Objective, P: Projection>(
    obj: &mut O,
    proj: &mut P,
    x0: &[f64],
    opts: &FistaOptions,
    mut callback: Option<&mut dyn FnMut(&IterLog)>,
) -> Result<FistaResult, OptimError> {
    validate(opts)?;
    let start = Instant::now();
    let n = x0.len();
    let mut x = vec![0.0; n];
    let info = proj.project(x0, &mut x)?;
    let mut gx = vec![0.0; n];
    let mut fx = obj.eval(&x, &mut gx);
    if !finite(fx, &gx) {
        return Err(OptimError::NonFiniteObjective { iter: 0 });
    }
    let initial_energy = fx;
    let mut log = Vec::new();
    let terms0 = owned_terms(obj);

    // Initial Lipschitz estimate.
    let mut lip = match opts.initial_lipschitz {
        Some(l) => l,
        None => {
            let gnorm = norm2(&gx);
            let mut l = 1.0;
            if gnorm > 0.0 {
                let h = PROBE * norm2(&x).max(1.0) / gnorm;
                let z: Vec<f64> = x.iter().zip(&gx).map(|(a, g)| a - h * g).collect();
                let mut gz = vec![0.0; n];
                let fz = obj.eval(&z, &mut gz);
                if finite(fz, &gz) {
                    let est = dist2(&gz, &gx) / (h * gnorm);
                    if est.is_finite() && est > 0.0 {
                        l = est;
                    }
                }
            }
            l
        }
    };
    let entry0 = IterLog {
        iter: 0,
        energy: fx,
        terms: terms0,
        step: 1.0 / lip,
        violation: info.violation,
        restarted: false,
        backtracks: 0,
        grad_map_norm: 0.0,
        projection_iterations: info.iterations,
        seconds: start.elapsed().as_secs_f64(),
    };
    if let Some(cb) = callback.as_deref_mut() {
        cb(&entry0);
    }
    log.push(entry0);

    let mut best_x = x.clone();
    let mut best_f = fx;
    let mut best_iter = 0;
    let mut y = x.clone();
    let mut fy = fx;
    let mut gy = gx.clone();
    let mut t = 1.0f64;
    let mut z = vec![0.0; n];
    let mut p = vec![0.0; n];
    let mut gp = vec![0.0; n];
    let mut stall = 0usize;
    let mut stop = StopReason::MaxIterations;
    let mut iterations = 0;
    let quadratic = obj.is_quadratic();

    for k in 1..=opts.max_iter {
        // Backtracking line search on L.
        let mut accepted = false;
        let mut fp;
        let mut backtracks = 0;
        let mut proj_iters = 0;
        let mut violation;
        loop {
            for i in 0..n {
                z[i] = y[i] - gy[i] / lip;
            }
            let pi = proj.project(&z, &mut p)?;
            proj_iters += pi.iterations;
            violation = pi.violation; // of `p`, as `Projection::violation` (not recomputed)
            fp = obj.eval(&p, &mut gp);
            if finite(fp, &gp) {
                let (mut lin, mut sq, mut curv) = (0.0, 0.0, 0.0);
                for i in 0..n {
                    let d = p[i] - y[i];
                    lin += gy[i] * d;
                    sq += d * d;
                    curv += (gp[i] - gy[i]) * d;
                }
                let scale = fy.abs().max(fp.abs());
                let ok = if (fp - fy).abs() <= ENERGY_NOISE * scale {
                    // Energies equal up to rounding: the value test is meaningless, use the
                    // curvature along the step instead (exact for quadratics).
                    curv <= lip * sq
                } else {
                    fp <= fy + lin + 0.5 * lip * sq + DESCENT_SLACK * scale
                };
                if ok {
                    accepted = true;
                    break;
                }
            }
            if backtracks >= opts.max_backtracks {
                break;
            }
            backtracks += 1;
            lip *= opts.backtrack_factor;
        }
        iterations = k;
        if !accepted {
            stop = StopReason::LineSearchFailed;
            break;
        }
        let terms = owned_terms(obj);
        let grad_map_norm = lip * dist2(&y, &p);
        // Restart tests (x holds x_k, p holds x_{k+1}).
        let f_restart = fp > fx;
        let mut g_restart_dot = 0.0;
        for i in 0..n {
            g_restart_dot += (y[i] - p[i]) * (p[i] - x[i]);
        }
        let g_restart = g_restart_dot > 0.0;
        let restarted = match opts.restart {
            RestartScheme::Never => false,
            RestartScheme::Function => f_restart,
            RestartScheme::Gradient => g_restart,
            RestartScheme::Both => f_restart || g_restart,
        };
        let rel = (fp - fx).abs() / fx.abs().max(1e-300);
        if fp < best_f {
            best_f = fp;
            best_x.copy_from_slice(&p);
            best_iter = k;
        }
        let entry = IterLog {
            iter: k,
            energy: fp,
            terms,
            step: 1.0 / lip,
            violation,
            restarted,
            backtracks,
            grad_map_norm,
            projection_iterations: proj_iters,
            seconds: start.elapsed().as_secs_f64(),
        };
        if let Some(cb) = callback.as_deref_mut() {
            cb(&entry);
        }
        log.push(entry);

        // Momentum and the next extrapolated point.
        let beta = if restarted {
            t = 1.0;
            0.0
        } else {
            let t_new = 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt());
            let beta = (t - 1.0) / t_new;
            t = t_new;
            beta
        };
        if beta == 0.0 {
            y.copy_from_slice(&p);
            fy = fp;
            gy.copy_from_slice(&gp);
        } else {
            for i in 0..n {
                y[i] = p[i] + beta * (p[i] - x[i]);
            }
            if quadratic {
                // affine gradient: ∇F(y) = (1 + β)∇F(x_{k+1}) − β∇F(x_k), and the exact
                // quadratic interpolation of F between x_{k+1} and y
                let mut half = 0.0;
                for i in 0..n {
                    gy[i] = gp[i] + beta * (gp[i] - gx[i]);
                    half += (gp[i] + gy[i]) * (y[i] - p[i]);
                }
                fy = fp + 0.5 * half;
            } else {
                fy = obj.eval(&y, &mut gy);
            }
            if !finite(fy, &gy) {
                return Err(OptimError::NonFiniteObjective { iter: k });
            }
        }
        x.copy_from_slice(&p);
        gx.copy_from_slice(&gp);
        fx = fp;
        lip *= opts.lipschitz_shrink;

        // Stopping tests.
        stall = if rel < opts.tol_f { stall + 1 } else { 0 };
        if stall >= opts.patience.max(1) {
            stop = StopReason::EnergyTolerance;
            break;
        }
        if grad_map_norm < opts.tol_g {
            stop = StopReason::GradientTolerance;
            break;
        }
    }
    Ok(FistaResult {
        x: best_x,
        energy: best_f,
        initial_energy,
        best_iter,
        iterations,
        stop,
        lipschitz: lip,
        log,
    })
}
