//! The indicator step of Partial Functional Maps: the `u`-dependent part of the energy (data,
//! area and the Modica–Mortola perimeter), its gradient, and projected gradient descent with
//! Armijo backtracking on the box `[0, 1]^m`.

use faer::{Mat, MatRef};

use crate::map::mat_mul;

/// The `u`-dependent part of the energy and its gradient.
pub(super) struct RegionProblem<'a> {
    /// Ψ[:, :k] (m × k).
    pub(super) psi: MatRef<'a, f64>,
    /// whole descriptors (m × q).
    pub(super) g: MatRef<'a, f64>,
    /// areas of the whole.
    pub(super) s: &'a [f64],
    /// stiffness (CSC).
    pub(super) l: &'a faer::sparse::SparseColMat<usize, f64>,
    /// target of the data term, C A (k × q).
    pub(super) ca: Mat<f64>,
    pub(super) area: f64,
    pub(super) mu_area: f64,
    pub(super) mu_per: f64,
    pub(super) eps: f64,
    pub(super) data_scale: f64,
}

impl RegionProblem<'_> {
    fn residual(&self, u: &[f64]) -> Mat<f64> {
        let (m, q) = (self.g.nrows(), self.g.ncols());
        let mut ug = Mat::<f64>::zeros(m, q);
        for t in 0..q {
            for a in 0..m {
                ug[(a, t)] = self.s[a] * u[a] * self.g[(a, t)];
            }
        }
        let b = mat_mul(self.psi.transpose(), ug.as_ref());
        Mat::<f64>::from_fn(self.ca.nrows(), q, |j, t| self.ca[(j, t)] - b[(j, t)])
    }

    fn lu(&self, u: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; u.len()];
        let cp = self.l.symbolic().col_ptr();
        let ri = self.l.symbolic().row_idx();
        let v = self.l.val();
        for j in 0..u.len() {
            for p in cp[j]..cp[j + 1] {
                out[ri[p]] += v[p] * u[j];
            }
        }
        out
    }

    fn energy(&self, u: &[f64]) -> f64 {
        let r = self.residual(u);
        let data = r.squared_norm_l2() * self.data_scale;
        let cov: f64 = u.iter().zip(self.s).map(|(u, s)| u * s).sum();
        let area = self.mu_area * ((self.area - cov) / self.area).powi(2);
        let lu = self.lu(u);
        let dir: f64 = u.iter().zip(&lu).map(|(a, b)| a * b).sum();
        let well: f64 = u
            .iter()
            .zip(self.s)
            .map(|(u, s)| s * u * u * (1.0 - u) * (1.0 - u))
            .sum();
        data + area + self.mu_per * (self.eps * dir + well / self.eps)
    }

    fn gradient(&self, u: &[f64]) -> Vec<f64> {
        let r = self.residual(u);
        let pr = mat_mul(self.psi, r.as_ref()); // m × q
        let cov: f64 = u.iter().zip(self.s).map(|(u, s)| u * s).sum();
        let lu = self.lu(u);
        (0..u.len())
            .map(|a| {
                let mut dot = 0.0;
                for t in 0..self.g.ncols() {
                    dot += pr[(a, t)] * self.g[(a, t)];
                }
                let s = self.s[a];
                let x = u[a];
                -2.0 * self.data_scale * s * dot
                    - 2.0 * self.mu_area * (self.area - cov) / (self.area * self.area) * s
                    + self.mu_per
                        * (2.0 * self.eps * lu[a]
                            + s * 2.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / self.eps)
            })
            .collect()
    }
}

/// Projected gradient descent with Armijo backtracking on `[0, 1]^m`.
pub(super) fn minimize_region(p: &RegionProblem<'_>, u: &mut Vec<f64>, steps: usize) -> f64 {
    let mut e = p.energy(u);
    let mut step = 1.0;
    for _ in 0..steps {
        let g = p.gradient(u);
        let mut accepted = false;
        for _ in 0..40 {
            let cand: Vec<f64> = u
                .iter()
                .zip(&g)
                .map(|(x, d)| (x - step * d).clamp(0.0, 1.0))
                .collect();
            let ec = p.energy(&cand);
            let dec: f64 = u
                .iter()
                .zip(&cand)
                .zip(&g)
                .map(|((x, c), d)| d * (x - c))
                .sum();
            if ec <= e - 1e-4 * dec {
                *u = cand;
                e = ec;
                step *= 2.0;
                accepted = true;
                break;
            }
            step *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    e
}
