//! The exact minimization of the functional-map energy ([`FmapProblem::solve`]): a direct
//! Cholesky solve of the assembled Hessian for small problems, else conjugate gradients with
//! the block-Jacobi preconditioner (see the parent module's documentation).

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

use super::{FmapProblem, OpPair, SolveStats, dot, fro2};
use crate::error::{FmapError, Result};
use crate::map::mat_mul;

impl FmapProblem {
    pub(super) fn first_free(&self) -> usize {
        usize::from(self.fix_constant)
    }

    /// Per-row Hessian blocks on the free columns, Cholesky-factored.
    pub(super) fn preconditioner(&self) -> Result<Vec<faer::linalg::solvers::Llt<f64>>> {
        let c0 = self.first_free();
        let nf = self.k_from - c0;
        let mut blocks = Vec::with_capacity(self.k_to);
        // shared part
        let mut base = Mat::<f64>::zeros(nf, nf);
        let sub = |m: &Mat<f64>| m.as_ref().submatrix(c0, c0, nf, nf).to_owned();
        if self.mu[0] > 0.0 {
            base += sub(&self.aat) * self.mu[0];
        }
        for (mu, s) in [(self.mu[2], &self.s_dcomm), (self.mu[3], &self.s_orient)] {
            if let (true, Some((s1, _))) = (mu > 0.0, s) {
                base += sub(s1) * mu;
            }
        }
        for r in 0..self.k_to {
            let mut blk = base.clone();
            for j in 0..nf {
                blk[(j, j)] += self.mu[1] * self.mask[(r, j + c0)];
            }
            for (mu, ops, s) in [
                (self.mu[2], &self.dcomm, &self.s_dcomm),
                (self.mu[3], &self.orient, &self.s_orient),
            ] {
                let Some((_, s2)) = s else { continue };
                if mu <= 0.0 {
                    continue;
                }
                for j in 0..nf {
                    blk[(j, j)] += mu * s2[(r, r)];
                }
                for (d1, d2) in ops.iter() {
                    let w = mu * d2[(r, r)];
                    if w == 0.0 {
                        continue;
                    }
                    for jj in 0..nf {
                        for ii in 0..nf {
                            blk[(ii, jj)] -= w * (d1[(ii + c0, jj + c0)] + d1[(jj + c0, ii + c0)]);
                        }
                    }
                }
            }
            let tr: f64 = (0..nf)
                .map(|j| blk[(j, j)].abs())
                .sum::<f64>()
                .max(f64::MIN_POSITIVE);
            let llt = match blk.llt(Side::Lower) {
                Ok(l) => l,
                Err(_) => {
                    for j in 0..nf {
                        blk[(j, j)] += 1e-10 * tr / nf as f64;
                    }
                    blk.llt(Side::Lower).map_err(|e| {
                        FmapError::LinearAlgebra(format!("preconditioner block {r}: {e:?}"))
                    })?
                }
            };
            blocks.push(llt);
        }
        Ok(blocks)
    }

    /// Minimizes the energy exactly: `H X = μ_d B Aᵀ` over the free columns, from `X₀` = the
    /// fixed first column and zeros, by a dense Cholesky factorization of the assembled Hessian
    /// when there are at most `dense_max_unknowns` free unknowns ([`SolveStats::iterations`]
    /// is then 0), else (or if that factorization fails) by block-Jacobi preconditioned CG.
    ///
    /// # Errors
    /// [`FmapError::LinearAlgebra`] if a preconditioner block cannot be factored or CG meets
    /// non-finite values.
    pub fn solve(&self) -> Result<(Mat<f64>, SolveStats)> {
        let nf = self.k_from - self.first_free();
        if nf > 0
            && self.k_to * nf <= self.dense_max_unknowns
            && let Some(r) = self.solve_dense()
        {
            return Ok(r);
        }
        self.solve_cg()
    }

    /// The Hessian on the free unknowns, `N × N` with `N = k_to · n_free`, unknown `(i, j)`
    /// (row i, free column j) at index `i + k_to · j` (column-major `vec` of the free block).
    pub(super) fn dense_hessian(&self) -> Mat<f64> {
        let c0 = self.first_free();
        let nf = self.k_from - c0;
        let kt = self.k_to;
        let n = kt * nf;
        let mut h = Mat::<f64>::zeros(n, n);
        let at = |i: usize, j: usize| i + kt * j;
        // μ_d X AAᵀ and the X S_from terms: H[(i,j),(i,j')] += M[j', j]
        let mut right = Mat::<f64>::zeros(nf, nf);
        if self.mu[0] > 0.0 {
            right += self.aat.as_ref().submatrix(c0, c0, nf, nf) * self.mu[0];
        }
        let mut left = Mat::<f64>::zeros(kt, kt);
        let mut ops: Vec<(f64, &OpPair)> = Vec::new();
        for (mu, s, list) in [
            (self.mu[2], &self.s_dcomm, &self.dcomm),
            (self.mu[3], &self.s_orient, &self.orient),
        ] {
            let Some((s1, s2)) = s else { continue };
            if mu <= 0.0 {
                continue;
            }
            right += s1.as_ref().submatrix(c0, c0, nf, nf) * mu;
            left += s2.as_ref() * mu;
            ops.extend(list.iter().map(|o| (mu, o)));
        }
        for j in 0..nf {
            for jp in 0..nf {
                let v = right[(jp, j)];
                for i in 0..kt {
                    h[(at(i, j), at(i, jp))] += v;
                }
            }
        }
        // S_to X: H[(i,j),(i',j)] += left[i, i']
        for j in 0..nf {
            for ip in 0..kt {
                for i in 0..kt {
                    h[(at(i, j), at(ip, j))] += left[(i, ip)];
                }
            }
        }
        if self.mu[1] > 0.0 {
            for j in 0..nf {
                for i in 0..kt {
                    h[(at(i, j), at(i, j))] += self.mu[1] * self.mask[(i, j + c0)];
                }
            }
        }
        if !ops.is_empty() {
            // K[(i,j),(i',j')] = Σ_q μ_q D_to[i,i'] D_from[j,j'] = G[(j,j'), (i,i')] with
            // G = U Vᵀ, U[(j,j'), q] = μ_q D_from[j,j'] (free), V[(i,i'), q] = D_to[i,i'];
            // the cross terms subtract K + Kᵀ
            let q = ops.len();
            let u = Mat::<f64>::from_fn(nf * nf, q, |r, c| {
                let (mu, (d1, _)) = ops[c];
                mu * d1[(r % nf + c0, r / nf + c0)]
            });
            let v = Mat::<f64>::from_fn(kt * kt, q, |r, c| ops[c].1.1[(r % kt, r / kt)]);
            let g = mat_mul(u.as_ref(), v.as_ref().transpose());
            for jp in 0..nf {
                for ip in 0..kt {
                    let col = at(ip, jp);
                    for j in 0..nf {
                        for i in 0..kt {
                            h[(at(i, j), col)] -=
                                g[(j + nf * jp, i + kt * ip)] + g[(jp + nf * j, ip + kt * i)];
                        }
                    }
                }
            }
        }
        h
    }

    /// The direct solve of [`FmapProblem::solve`]; `None` when the Cholesky factorization fails.
    pub(super) fn solve_dense(&self) -> Option<(Mat<f64>, SolveStats)> {
        let c0 = self.first_free();
        let nf = self.k_from - c0;
        let kt = self.k_to;
        let mut x = self.x0.clone();
        let mut r = self.gradient(x.as_ref());
        r *= -1.0;
        let mut rhs = Mat::<f64>::from_fn(kt * nf, 1, |t, _| r[(t % kt, t / kt + c0)]);
        let bnorm = fro2(rhs.as_ref()).sqrt();
        if bnorm == 0.0 {
            let e = self.energy(x.as_ref());
            return Some((
                x,
                SolveStats {
                    iterations: 0,
                    relative_residual: 0.0,
                    energy: e,
                },
            ));
        }
        let h = self.dense_hessian();
        let llt = h.llt(Side::Lower).ok()?;
        llt.solve_in_place(rhs.as_mut());
        if !rhs.col(0).iter().all(|v| v.is_finite()) {
            return None;
        }
        for t in 0..kt * nf {
            x[(t % kt, t / kt + c0)] += rhs[(t, 0)];
        }
        // the true residual, through the operator
        let mut res = self.gradient(x.as_ref());
        if c0 == 1 {
            res.col_mut(0).fill(0.0);
        }
        let e = self.energy(x.as_ref());
        Some((
            x,
            SolveStats {
                iterations: 0,
                relative_residual: fro2(res.as_ref()).sqrt() / bnorm,
                energy: e,
            },
        ))
    }

    /// The CG solve of [`FmapProblem::solve`].
    pub(super) fn solve_cg(&self) -> Result<(Mat<f64>, SolveStats)> {
        let c0 = self.first_free();
        let nf = self.k_from - c0;
        let mut x = self.x0.clone();
        if nf == 0 {
            let e = self.energy(x.as_ref());
            return Ok((
                x,
                SolveStats {
                    iterations: 0,
                    relative_residual: 0.0,
                    energy: e,
                },
            ));
        }
        let project = |m: &mut Mat<f64>| {
            if c0 == 1 {
                m.col_mut(0).fill(0.0);
            }
        };
        // residual r = −∇E(x), restricted
        let mut r = self.gradient(x.as_ref());
        r *= -1.0;
        project(&mut r);
        let bnorm = fro2(r.as_ref()).sqrt();
        if bnorm == 0.0 {
            let e = self.energy(x.as_ref());
            return Ok((
                x,
                SolveStats {
                    iterations: 0,
                    relative_residual: 0.0,
                    energy: e,
                },
            ));
        }
        let pre = self.preconditioner()?;
        let apply_pre = |r: &Mat<f64>| -> Mat<f64> {
            let mut z = Mat::<f64>::zeros(self.k_to, self.k_from);
            for (row, llt) in pre.iter().enumerate() {
                let mut rhs = Mat::<f64>::zeros(nf, 1);
                for j in 0..nf {
                    rhs[(j, 0)] = r[(row, j + c0)];
                }
                llt.solve_in_place(rhs.as_mut());
                for j in 0..nf {
                    z[(row, j + c0)] = rhs[(j, 0)];
                }
            }
            z
        };
        let mut z = apply_pre(&r);
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let mut iterations = 0;
        let mut rel = 1.0;
        while iterations < self.max_iter {
            let mut hp = self.apply_h(p.as_ref());
            project(&mut hp);
            let php = dot(&p, &hp);
            if php.is_nan() || php <= 0.0 {
                if php.is_finite() {
                    break;
                }
                return Err(FmapError::LinearAlgebra("CG: non-finite curvature".into()));
            }
            let alpha = rz / php;
            x += &p * alpha;
            r -= &hp * alpha;
            iterations += 1;
            rel = fro2(r.as_ref()).sqrt() / bnorm;
            if rel <= self.tol {
                break;
            }
            z = apply_pre(&r);
            let rz_new = dot(&r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            p = &z + &p * beta;
        }
        let e = self.energy(x.as_ref());
        Ok((
            x,
            SolveStats {
                iterations,
                relative_residual: rel,
                energy: e,
            },
        ))
    }
}
