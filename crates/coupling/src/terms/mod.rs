//! The energy terms of eq. 20 / 23 on a fixed sparse support, each with its value and its
//! analytic gradient with respect to the stored entries of `U` (CSC order of the pattern).
//!
//! Notation (paper §3–§4, shapes area-normalized so `Σ s_N = Σ s_M = 1`): `U` is m × n (target
//! rows `a`, source columns `b`), `Π = U S_N` (`Π_ab = U_ab s_N[b]`, rows sum to 1: the transfer
//! operator `f ↦ Π f` of eq. 11) and `Ω = S_M U` (`Ω_ab = s_M[a] U_ab`, columns sum to 1:
//! column `b` is the distribution of the image of source vertex `b`, eq. 12).

use optim::{Objective, SparsePattern};

use crate::error::{CouplingError, Result};

mod data;
mod distortion;
mod hinge;
mod variance;

pub use data::DataTerm;
pub use distortion::DistortionTerm;
pub use hinge::HingeTerm;
pub use variance::{VarianceSide, VarianceTerm};

/// One term of the energy: a smooth function of the values of `U` on the pattern.
pub trait Term: Send {
    /// Short name used in the optimization log (`"data"`, `"distortion"`, ...).
    fn name(&self) -> &'static str;

    /// Returns the (unweighted) value `E(u)` and **adds** `scale · ∇E(u)` into `grad`
    /// (`u` and `grad` of length nnz, CSC order). Works for any finite `u`, also with
    /// negative entries (FISTA's extrapolated points).
    fn eval_add(&mut self, u: &[f64], scale: f64, grad: &mut [f64]) -> f64;

    /// Whether the term is a quadratic polynomial of `u` (affine gradient), so that the
    /// optimizer may extrapolate gradients ([`optim::Objective::is_quadratic`]). Default `false`.
    fn is_quadratic(&self) -> bool {
        false
    }

    /// For constraint-penalty terms with Lagrange multiplier estimates (the method of
    /// multipliers): updates them at `u` and returns the current max constraint violation;
    /// `None` (the default) for terms without multipliers.
    fn update_multipliers(&mut self, _u: &[f64]) -> Option<f64> {
        None
    }

    /// The value alone (default: through [`Term::eval_add`] with a scratch gradient).
    fn value(&mut self, u: &[f64]) -> f64 {
        let mut g = vec![0.0; u.len()];
        self.eval_add(u, 0.0, &mut g)
    }
}

fn check_areas(p: &SparsePattern, s_n: &[f64], s_m: &[f64]) -> Result<()> {
    if s_n.len() != p.ncols() || s_m.len() != p.nrows() {
        return Err(CouplingError::InvalidInput {
            what: "areas",
            reason: format!(
                "s_n has {} and s_m {} entries for a {} × {} pattern",
                s_n.len(),
                s_m.len(),
                p.nrows(),
                p.ncols()
            ),
        });
    }
    Ok(())
}

/// Entries per block of [`add_in_order`].
const ADD_BLOCK: usize = 1 << 14;

/// `grad[i] += parts[0][i]`, then `+= parts[1][i]`, … for every `i`: each entry sums the parts
/// in their order, as a serial loop over the parts would, so the result does not depend on the
/// thread count; the entries run in parallel blocks. Every part has `grad`'s length.
fn add_in_order(grad: &mut [f64], parts: &[&[f64]]) {
    use rayon::prelude::*;
    grad.par_chunks_mut(ADD_BLOCK)
        .enumerate()
        .for_each(|(b, g)| {
            let (off, len) = (b * ADD_BLOCK, g.len());
            for part in parts {
                for (a, &x) in g.iter_mut().zip(&part[off..off + len]) {
                    *a += x;
                }
            }
        });
}

/// The weighted sum of terms, `F(U) = Σ_t w_t E_t(U)`, as an [`optim::Objective`]; it records
/// the unweighted value of every term at the last evaluation for the log.
pub struct Energy {
    terms: Vec<(f64, Box<dyn Term>)>,
    last: Vec<(&'static str, f64)>,
    /// One gradient buffer per term (the terms are evaluated in parallel).
    scratch: Vec<Vec<f64>>,
}

impl std::fmt::Debug for Energy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Energy")
            .field(
                "terms",
                &self
                    .terms
                    .iter()
                    .map(|(w, t)| (t.name(), *w))
                    .collect::<Vec<_>>(),
            )
            .finish()
    }
}

impl Energy {
    /// An empty energy.
    pub fn new() -> Self {
        Self {
            terms: Vec::new(),
            last: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Adds `weight · term` (terms with weight 0 are skipped at evaluation but still listed).
    pub fn push(&mut self, weight: f64, term: Box<dyn Term>) {
        self.terms.push((weight, term));
    }

    /// Evaluates every term: returns the weighted total, overwrites `grad` with its gradient,
    /// and records the unweighted per-term values ([`Energy::last_terms`]).
    ///
    /// The terms are evaluated in parallel (rayon, one gradient buffer each) and their
    /// gradients summed in term order afterwards, so the result is the same for any number of
    /// threads. Extra memory: one `f64` per entry and term.
    pub fn evaluate(&mut self, u: &[f64], grad: &mut [f64]) -> f64 {
        use rayon::prelude::*;
        self.scratch.resize_with(self.terms.len(), Vec::new);
        let values: Vec<Option<f64>> = self
            .terms
            .par_iter_mut()
            .zip(self.scratch.par_iter_mut())
            .map(|((w, t), g)| {
                if *w == 0.0 {
                    return None;
                }
                g.clear();
                g.resize(u.len(), 0.0);
                Some(t.eval_add(u, *w, g))
            })
            .collect();
        grad.fill(0.0);
        let parts: Vec<&[f64]> = self
            .scratch
            .iter()
            .zip(&values)
            .filter(|(_, v)| v.is_some())
            .map(|(g, _)| g.as_slice())
            .collect();
        add_in_order(grad, &parts);
        self.last.clear();
        let mut total = 0.0;
        for ((w, t), v) in self.terms.iter().zip(values) {
            match v {
                None => self.last.push((t.name(), f64::NAN)),
                Some(v) => {
                    self.last.push((t.name(), v));
                    total += *w * v;
                }
            }
        }
        total
    }

    /// Unweighted per-term values of the last [`Energy::evaluate`] (NaN for skipped terms).
    pub fn last_terms(&self) -> &[(&'static str, f64)] {
        &self.last
    }

    /// Calls [`Term::update_multipliers`] on every term; returns the largest violation reported
    /// (`None` if no term has multipliers).
    pub fn update_multipliers(&mut self, u: &[f64]) -> Option<f64> {
        self.terms
            .iter_mut()
            .filter_map(|(_, t)| t.update_multipliers(u))
            .reduce(f64::max)
    }

    /// Sets the weight of every term called `name`; returns how many there were. O(terms).
    pub fn set_weight(&mut self, name: &str, weight: f64) -> usize {
        let mut k = 0;
        for (w, t) in &mut self.terms {
            if t.name() == name {
                *w = weight;
                k += 1;
            }
        }
        k
    }

    /// `(name, weight)` of every term.
    pub fn weights(&self) -> Vec<(&'static str, f64)> {
        self.terms.iter().map(|(w, t)| (t.name(), *w)).collect()
    }
}

impl Default for Energy {
    fn default() -> Self {
        Self::new()
    }
}

impl Objective for Energy {
    fn eval(&mut self, x: &[f64], grad: &mut [f64]) -> f64 {
        self.evaluate(x, grad)
    }

    fn terms(&self) -> Vec<(&'static str, f64)> {
        self.last.clone()
    }

    /// True when every term of non-zero weight is quadratic ([`Term::is_quadratic`]).
    fn is_quadratic(&self) -> bool {
        self.terms
            .iter()
            .all(|(w, t)| *w == 0.0 || t.is_quadratic())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn add_in_order_sums_each_entry_as_a_serial_loop_for_any_thread_count() {
        // three blocks and a partial one; magnitudes far apart, so the order of the additions
        // shows in the bits
        let n = 3 * ADD_BLOCK + 123;
        let part = |k: u64| -> Vec<f64> {
            (0..n as u64)
                .map(|i| {
                    let h = (i * 2_654_435_761 + k * 97) % 1000;
                    (h as f64 - 500.0) * 10f64.powi((k as i32) * 7 - 7)
                })
                .collect()
        };
        let parts = [part(0), part(1), part(2)];
        let refs: Vec<&[f64]> = parts.iter().map(|p| p.as_slice()).collect();
        let start: Vec<f64> = (0..n).map(|i| 1e-3 * i as f64).collect();
        let mut serial = start.clone();
        for p in &refs {
            for (a, &x) in serial.iter_mut().zip(*p) {
                *a += x;
            }
        }
        let mut other_order = start.clone();
        for p in refs.iter().rev() {
            for (a, &x) in other_order.iter_mut().zip(*p) {
                *a += x;
            }
        }
        assert_ne!(
            serial, other_order,
            "the order must matter for this test to mean anything"
        );
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut g = start.clone();
            pool.install(|| add_in_order(&mut g, &refs));
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&g), bits(&serial), "{threads} threads");
        }
    }
}
