//! The functional-map energy (paper eq. 4 plus the usual regularizers) and its exact solver.
//!
//! For a map `X` (`k_to × k_from`) from the coefficients of shape "from" to those of shape
//! "to", with descriptor coefficients `A = Φ_fromᵀ M_from F` (k_from × p) and
//! `B = Φ_toᵀ M_to G` (k_to × p):
//!
//! ```text
//! E(X) = μ_d ½‖X A − B‖²                       descriptor preservation
//!      + μ_l ½ Σ_ij mask_ij X_ij²              Laplacian commutativity
//!      + μ_c ½ Σ_q ‖X D_q^from − D_q^to X‖²    descriptor commutativity (D = Φᵀ M diag(f) Φ)
//!      + μ_o ½ Σ_q ‖X W_q^from − W_q^to X‖²    orientation (Ren et al. 2018)
//! ```
//!
//! `mask_ij` is pyFM's resolvent mask (Ren et al. 2019: `|R(λ_j) − R(μ_i)|²` with
//! `R(λ) = 1/(λ̂^γ − i)`, λ̂ = λ / max of both spectra, γ = 0.5), or the plain `(λ_j − μ_i)²`
//! (the classical `‖XΛ_from − Λ_to X‖²`). The weights `μ = w / τ` follow pyFM's
//! `normalize_weights=True` ("canonical taus": each term divided by its scale at a generic map
//! and by the effective number of descriptors), so a given `w` means the same as in pyFM.
//! Like pyFM, the first column (the image of the constant function) is fixed to `±e₀`.
//!
//! The energy is quadratic, so it is minimized **exactly**: the gradient is
//! `H(X) − μ_d B Aᵀ` with the linear operator
//! `H(X) = μ_d X AAᵀ + μ_l mask∘X + Σ_terms μ (X S_from + S_to X − Σ_q (D_q^to X D_q^fromᵀ + D_q^toᵀ X D_q^from))`
//! (`S_from = Σ D D ᵀ`, `S_to = Σ Dᵀ D` precomputed), and `H(X) = μ_d B Aᵀ` is solved on the free
//! columns by conjugate gradients with a block-Jacobi preconditioner (one Cholesky-factored
//! `k_from × k_from` block per row of X: the exact Hessian block of that row). With only the
//! descriptor and Laplacian terms the rows decouple, the preconditioner is the exact inverse,
//! and CG stops after one iteration. Cost per CG iteration: O(q k³) for q operators.
//! Small problems (at most [`FmapOptions::dense_max_unknowns`] free unknowns, e.g. ZoomOut's
//! 20 × 20 start) are instead solved directly: the Hessian is assembled densely, its
//! commutativity part `Σ_q D_q^from ⊗ D_q^to` as one GEMM, and Cholesky-factored.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use meshio::TriMesh;
use serde::{Deserialize, Serialize};
use spectral::Basis;

use crate::error::{FmapError, Result};
use crate::map::mat_mul;
use crate::operators::{multiplication_operators, orientation_operators};

mod solve;

/// Laplacian commutativity variant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum LaplacianTerm {
    /// pyFM's bounded resolvent mask with exponent γ (default γ = 0.5).
    Resolvent {
        /// Exponent γ ∈ (0, 1].
        gamma: f64,
    },
    /// The classical `‖XΛ₁ − Λ₂X‖²` (mask `(λ_j − μ_i)²`).
    Plain,
}

/// Which maps the orientation term favours.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Orientation {
    /// Orientation-preserving maps (direct solutions; default).
    #[default]
    Preserving,
    /// Orientation-reversing maps (left–right mirrored, "symmetric" solutions).
    Reversing,
}

/// Weights and variants of the energy. Defaults are the reference pipeline's (pyFM `fit` with
/// `w_descr=1, w_lap=0.1, w_dcomm=1, w_orient=1`, resolvent γ = 0.5, normalized weights).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FmapOptions {
    /// Descriptor preservation weight (default 1).
    pub w_descr: f64,
    /// Laplacian commutativity weight (default 0.1).
    pub w_lap: f64,
    /// Descriptor commutativity weight (default 1; 0 disables the operators).
    pub w_dcomm: f64,
    /// Orientation weight (default 1; 0 disables).
    pub w_orient: f64,
    /// Laplacian term variant (default resolvent, γ = 0.5).
    pub laplacian: LaplacianTerm,
    /// Orientation preserving or reversing (default preserving).
    pub orientation: Orientation,
    /// Use pyFM's canonical normalization of the weights (default true). When false the `w`
    /// are used as the μ directly.
    pub normalize_weights: bool,
    /// Build the commutativity / orientation operators from the first this many descriptor
    /// columns only (default `None`: all columns, as pyFM). Landmark descriptors are many;
    /// they enter the preservation term only when this is set to the plain-descriptor count.
    pub operator_descriptors: Option<usize>,
    /// Fix the first column to `±e₀` (default true, as pyFM).
    pub fix_constant: bool,
    /// Relative residual at which CG stops (default 1e-10).
    pub tol: f64,
    /// Maximal CG iterations (default 2000).
    pub max_iter: usize,
    /// Problems with at most this many free unknowns (`k_to · (k_from − 1)` with the fixed
    /// constant column) are solved directly: the Hessian is assembled densely (O(N² q) with
    /// N unknowns and q operators, one GEMM) and Cholesky-factored (O(N³/3)); larger ones by CG.
    /// Default 1024 (up to 32 × 32 maps: the ZoomOut start k = 20 has 380 unknowns). 0 forces
    /// CG. If the dense factorization fails (not positive definite in floating point), CG runs.
    pub dense_max_unknowns: usize,
}

impl Default for FmapOptions {
    fn default() -> Self {
        FmapOptions {
            w_descr: 1.0,
            w_lap: 0.1,
            w_dcomm: 1.0,
            w_orient: 1.0,
            laplacian: LaplacianTerm::Resolvent { gamma: 0.5 },
            orientation: Orientation::Preserving,
            normalize_weights: true,
            operator_descriptors: None,
            fix_constant: true,
            tol: 1e-10,
            max_iter: 2000,
            dense_max_unknowns: 1024,
        }
    }
}

/// One shape as the energy sees it: its basis, the mesh the basis was computed on (for the
/// orientation operators) and its descriptors (n × p, the same columns on both shapes).
#[derive(Clone, Copy, Debug)]
pub struct ShapeData<'a> {
    /// Eigenbasis (M-orthonormal).
    pub basis: &'a Basis,
    /// The mesh of the basis (normalized copy in the pipeline).
    pub mesh: &'a TriMesh,
    /// Descriptors, n × p.
    pub descriptors: MatRef<'a, f64>,
}

/// Convergence record of [`FmapProblem::solve`].
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct SolveStats {
    /// CG iterations (0 for the dense direct solve).
    pub iterations: usize,
    /// Final relative residual `‖P(b − Hx)‖ / ‖P b‖`.
    pub relative_residual: f64,
    /// Energy at the solution.
    pub energy: f64,
}

/// A pair of operators (`from`, `to`) of one commutativity term.
type OpPair = (Mat<f64>, Mat<f64>);

/// `[D1_1 … D1_q]`, `[D1_1ᵀ … D1_qᵀ]`, `[D2_1 … D2_q]`, `[D2_1ᵀ … D2_qᵀ]` and whether all the
/// operators are symmetric (then the two cross terms coincide).
#[derive(Clone, Debug)]
struct Concat {
    d1: Mat<f64>,
    d1t: Mat<f64>,
    d2: Mat<f64>,
    d2t: Mat<f64>,
    symmetric: bool,
}

impl Concat {
    fn new(ops: &[OpPair]) -> Option<Self> {
        if ops.is_empty() {
            return None;
        }
        let (k1, k2, q) = (ops[0].0.nrows(), ops[0].1.nrows(), ops.len());
        let mut c = Concat {
            d1: Mat::zeros(k1, q * k1),
            d1t: Mat::zeros(k1, q * k1),
            d2: Mat::zeros(k2, q * k2),
            d2t: Mat::zeros(k2, q * k2),
            symmetric: true,
        };
        for (i, (a, b)) in ops.iter().enumerate() {
            c.d1.as_mut().subcols_mut(i * k1, k1).copy_from(a.as_ref());
            c.d1t
                .as_mut()
                .subcols_mut(i * k1, k1)
                .copy_from(a.as_ref().transpose());
            c.d2.as_mut().subcols_mut(i * k2, k2).copy_from(b.as_ref());
            c.d2t
                .as_mut()
                .subcols_mut(i * k2, k2)
                .copy_from(b.as_ref().transpose());
            c.symmetric &= is_symmetric(a) && is_symmetric(b);
        }
        Some(c)
    }

    /// `Σ_i D2_i V D1_iᵀ + D2_iᵀ V D1_i`.
    fn cross(&self, v: MatRef<'_, f64>, out: MatMut<'_, f64>, alpha: f64) {
        let (k2, k1) = (v.nrows(), v.ncols());
        let q = self.d1.ncols() / k1;
        let mut out = out;
        let mut stacked = Mat::<f64>::zeros(q * k2, k1);
        let mut once = |d1: &Mat<f64>, d2: &Mat<f64>, out: MatMut<'_, f64>, a: f64| {
            let t = mat_mul(v, d1.as_ref()); // k2 × q k1: blocks V·d1_i
            for i in 0..q {
                stacked
                    .as_mut()
                    .subrows_mut(i * k2, k2)
                    .copy_from(t.as_ref().subcols(i * k1, k1));
            }
            matmul(out, Accum::Add, d2.as_ref(), stacked.as_ref(), a, Par::Seq);
        };
        if self.symmetric {
            once(&self.d1, &self.d2, out.as_mut(), 2.0 * alpha);
        } else {
            once(&self.d1t, &self.d2, out.as_mut(), alpha);
            once(&self.d1, &self.d2t, out.as_mut(), alpha);
        }
    }
}

fn is_symmetric(m: &Mat<f64>) -> bool {
    (0..m.ncols()).all(|j| (0..j).all(|i| m[(i, j)] == m[(j, i)]))
}

/// The assembled quadratic energy of a functional map `X : from → to` (see the module docs).
#[derive(Clone, Debug)]
pub struct FmapProblem {
    k_from: usize,
    k_to: usize,
    a: Mat<f64>,
    b: Mat<f64>,
    aat: Mat<f64>,
    mask: Mat<f64>,
    /// μ of (descr, lap, dcomm, orient).
    pub mu: [f64; 4],
    dcomm: Vec<OpPair>,
    orient: Vec<OpPair>,
    /// (S_from, S_to) per term.
    s_dcomm: Option<OpPair>,
    /// Concatenated operators for the batched cross terms, per term.
    cat_dcomm: Option<Concat>,
    cat_orient: Option<Concat>,
    s_orient: Option<OpPair>,
    x0: Mat<f64>,
    fix_constant: bool,
    tol: f64,
    max_iter: usize,
    dense_max_unknowns: usize,
    /// Descriptor columns the operators were built from (the first `n_op`).
    n_op: usize,
    /// The weights (descr, lap, dcomm, orient) divided by their sum, and whether μ was
    /// normalized from them ([`FmapOptions::normalize_weights`]); kept for
    /// [`FmapProblem::with_descriptors`].
    w_unit: [f64; 4],
    normalize_weights: bool,
}

impl FmapProblem {
    /// Assembles the energy for `X` of size `k_to × k_from`.
    ///
    /// # Errors
    /// [`FmapError::InvalidArgument`] for k larger than a basis, descriptor matrices with the
    /// wrong row count or different column counts, negative or all-zero weights.
    pub fn new(
        from: &ShapeData<'_>,
        to: &ShapeData<'_>,
        k_from: usize,
        k_to: usize,
        opts: &FmapOptions,
    ) -> Result<Self> {
        for (name, s, k) in [("from", from, k_from), ("to", to, k_to)] {
            if k == 0 || k > s.basis.k() {
                return Err(FmapError::InvalidArgument(format!(
                    "k_{name} = {k} must be in 1..={}",
                    s.basis.k()
                )));
            }
            if s.descriptors.nrows() != s.basis.n() {
                return Err(FmapError::InvalidArgument(format!(
                    "{name}: {} descriptor rows for {} vertices",
                    s.descriptors.nrows(),
                    s.basis.n()
                )));
            }
            if s.mesh.n_vertices() != s.basis.n() {
                return Err(FmapError::InvalidArgument(format!(
                    "{name}: mesh has {} vertices, basis {}",
                    s.mesh.n_vertices(),
                    s.basis.n()
                )));
            }
        }
        let p = from.descriptors.ncols();
        if p != to.descriptors.ncols() || p == 0 {
            return Err(FmapError::InvalidArgument(format!(
                "descriptor column counts differ or are zero: {p} vs {}",
                to.descriptors.ncols()
            )));
        }
        let w = [opts.w_descr, opts.w_lap, opts.w_dcomm, opts.w_orient];
        if w.iter().any(|x| x.is_nan() || *x < 0.0) || w.iter().sum::<f64>() <= 0.0 {
            return Err(FmapError::InvalidArgument(format!(
                "weights must be ≥ 0 with a positive sum, got {w:?}"
            )));
        }
        let a = from.basis.truncated(k_from).project(from.descriptors);
        let b = to.basis.truncated(k_to).project(to.descriptors);
        let mask = lap_mask(
            &from.basis.eigenvalues[..k_from],
            &to.basis.eigenvalues[..k_to],
            opts.laplacian,
        );
        let n_op = opts.operator_descriptors.unwrap_or(p).min(p);
        let dcomm: Vec<OpPair> = if opts.w_dcomm > 0.0 {
            let f = multiplication_operators(from.basis, k_from, from.descriptors.subcols(0, n_op));
            let t = multiplication_operators(to.basis, k_to, to.descriptors.subcols(0, n_op));
            f.into_iter().zip(t).collect()
        } else {
            Vec::new()
        };
        let orient: Vec<OpPair> = if opts.w_orient > 0.0 {
            let f = orientation_operators(
                from.mesh,
                from.basis,
                k_from,
                from.descriptors.subcols(0, n_op),
                false,
            );
            let t = orientation_operators(
                to.mesh,
                to.basis,
                k_to,
                to.descriptors.subcols(0, n_op),
                opts.orientation == Orientation::Reversing,
            );
            f.into_iter().zip(t).collect()
        } else {
            Vec::new()
        };
        let total: f64 = w.iter().sum();
        let w = w.map(|x| x / total);
        let mu = if opts.normalize_weights {
            normalized_mu(&w, &canonical_taus(&a, &b, &dcomm, &orient, &mask))
        } else {
            [opts.w_descr, opts.w_lap, opts.w_dcomm, opts.w_orient]
        };
        let aat = mat_mul(a.as_ref(), a.as_ref().transpose());
        let s_of = |ops: &[OpPair]| -> Option<OpPair> {
            if ops.is_empty() {
                return None;
            }
            let mut s1 = Mat::<f64>::zeros(k_from, k_from);
            let mut s2 = Mat::<f64>::zeros(k_to, k_to);
            for (d1, d2) in ops {
                matmul(
                    s1.as_mut(),
                    Accum::Add,
                    d1.as_ref(),
                    d1.as_ref().transpose(),
                    1.0,
                    Par::Seq,
                );
                matmul(
                    s2.as_mut(),
                    Accum::Add,
                    d2.as_ref().transpose(),
                    d2.as_ref(),
                    1.0,
                    Par::Seq,
                );
            }
            Some((s1, s2))
        };
        let s_dcomm = s_of(&dcomm);
        let s_orient = s_of(&orient);
        let cat_dcomm = Concat::new(&dcomm);
        let cat_orient = Concat::new(&orient);
        let mut x0 = Mat::<f64>::zeros(k_to, k_from);
        if opts.fix_constant {
            let sign = (from.basis.vectors[(0, 0)] * to.basis.vectors[(0, 0)]).signum();
            let ratio =
                (to.basis.mass.iter().sum::<f64>() / from.basis.mass.iter().sum::<f64>()).sqrt();
            x0[(0, 0)] = sign * ratio;
        }
        Ok(FmapProblem {
            k_from,
            k_to,
            a,
            b,
            aat,
            mask,
            mu,
            dcomm,
            orient,
            s_dcomm,
            s_orient,
            cat_dcomm,
            cat_orient,
            x0,
            fix_constant: opts.fix_constant,
            tol: opts.tol,
            max_iter: opts.max_iter,
            dense_max_unknowns: opts.dense_max_unknowns,
            n_op,
            w_unit: w,
            normalize_weights: opts.normalize_weights,
        })
    }

    /// The same energy with other descriptors whose first `operator_descriptors` columns are
    /// those the operators were built from (typically: columns appended), without building the
    /// commutativity and orientation operators again. Only `A`, `B`, `AAᵀ` and, with
    /// [`FmapOptions::normalize_weights`], μ are recomputed, by the same code as
    /// [`FmapProblem::new`]: the result is the problem `new` builds from `from`, `to` and the
    /// same options with `operator_descriptors` set to this problem's operator count. O(n k p)
    /// for the projections instead of O(n k q) work per operator descriptor. The lifted starts
    /// of the initialization search use it to add eigenfunctions to the plain solve's
    /// descriptors.
    ///
    /// # Errors
    /// [`FmapError::InvalidArgument`] when the descriptors do not fit the bases (rows, column
    /// counts) or their first operator columns project to other coefficients than this
    /// problem's (relative difference above 1e-10: not the descriptors of the operators).
    pub fn with_descriptors(&self, from: &ShapeData<'_>, to: &ShapeData<'_>) -> Result<Self> {
        let p = from.descriptors.ncols();
        for (name, s, k) in [("from", from, self.k_from), ("to", to, self.k_to)] {
            if k > s.basis.k() || s.descriptors.nrows() != s.basis.n() {
                return Err(FmapError::InvalidArgument(format!(
                    "with_descriptors: {name} has {} descriptor rows and {} eigenpairs for k = {k}",
                    s.descriptors.nrows(),
                    s.basis.k()
                )));
            }
        }
        if p != to.descriptors.ncols() || p < self.n_op || p == 0 {
            return Err(FmapError::InvalidArgument(format!(
                "with_descriptors: {p} and {} columns, the operators need the first {}",
                to.descriptors.ncols(),
                self.n_op
            )));
        }
        let a = from.basis.truncated(self.k_from).project(from.descriptors);
        let b = to.basis.truncated(self.k_to).project(to.descriptors);
        for (name, new, old) in [("from", &a, &self.a), ("to", &b, &self.b)] {
            let (mut diff, mut size) = (0.0f64, 0.0f64);
            for j in 0..self.n_op {
                for i in 0..new.nrows() {
                    diff = diff.max((new[(i, j)] - old[(i, j)]).abs());
                    size = size.max(old[(i, j)].abs());
                }
            }
            if diff > 1e-10 * size.max(f64::MIN_POSITIVE) {
                return Err(FmapError::InvalidArgument(format!(
                    "with_descriptors: the first {} {name} columns are not the operators' descriptors (coefficients differ by {diff:.3e})",
                    self.n_op
                )));
            }
        }
        // not normalized, μ is the options' weights, which do not depend on the descriptors
        let mu = if self.normalize_weights {
            normalized_mu(
                &self.w_unit,
                &canonical_taus(&a, &b, &self.dcomm, &self.orient, &self.mask),
            )
        } else {
            self.mu
        };
        let aat = mat_mul(a.as_ref(), a.as_ref().transpose());
        Ok(FmapProblem {
            a,
            b,
            aat,
            mu,
            ..self.clone()
        })
    }

    /// `(k_to, k_from)`.
    pub fn shape(&self) -> (usize, usize) {
        (self.k_to, self.k_from)
    }

    /// The number of leading descriptor columns the commutativity and orientation operators
    /// were built from ([`FmapOptions::operator_descriptors`], clamped to the columns given).
    pub fn operator_descriptors(&self) -> usize {
        self.n_op
    }

    /// The same energy with the `from` shape's descriptor columns `cols` negated, without
    /// assembling it again: only `A` changes sign in those columns (`AAᵀ`, the weights of
    /// `normalize_weights` and the operators do not depend on the signs), so the result is
    /// exactly the problem [`FmapProblem::new`] would build from the negated descriptors.
    /// O(k p) for the copy of `A`, plus the clone of the operators. The lifted starts of the
    /// initialization search solve one problem per sign of each added column this way.
    ///
    /// # Errors
    /// [`FmapError::InvalidArgument`] for a column beyond the descriptors, or among the first
    /// `operator_descriptors` columns (the operators would change with its sign).
    pub fn with_from_columns_negated(&self, cols: &[usize]) -> Result<FmapProblem> {
        let p = self.a.ncols();
        if let Some(&c) = cols.iter().find(|&&c| c >= p || c < self.n_op) {
            return Err(FmapError::InvalidArgument(format!(
                "descriptor column {c} cannot be negated: columns {}..{p} are outside the operators",
                self.n_op
            )));
        }
        let mut out = self.clone();
        for &c in cols {
            out.a.col_mut(c).iter_mut().for_each(|x| *x = -*x);
        }
        Ok(out)
    }

    /// Descriptor coefficients `(A, B)` (k_from × p, k_to × p).
    pub fn coefficients(&self) -> (&Mat<f64>, &Mat<f64>) {
        (&self.a, &self.b)
    }

    /// The energy `E(X)` (module docs). O(q k³).
    ///
    /// # Panics
    /// When `x` is not `k_to × k_from` (programmer error).
    pub fn energy(&self, x: MatRef<'_, f64>) -> f64 {
        assert_eq!((x.nrows(), x.ncols()), (self.k_to, self.k_from));
        let mut e = 0.0;
        if self.mu[0] > 0.0 {
            let mut r = mat_mul(x, self.a.as_ref());
            r -= &self.b;
            e += self.mu[0] * 0.5 * fro2(r.as_ref());
        }
        if self.mu[1] > 0.0 {
            let mut s = 0.0;
            for j in 0..self.k_from {
                for i in 0..self.k_to {
                    s += self.mask[(i, j)] * x[(i, j)] * x[(i, j)];
                }
            }
            e += self.mu[1] * 0.5 * s;
        }
        for (mu, ops) in [(self.mu[2], &self.dcomm), (self.mu[3], &self.orient)] {
            if mu > 0.0 {
                let mut s = 0.0;
                for (d1, d2) in ops.iter() {
                    let mut r = mat_mul(x, d1.as_ref());
                    matmul(r.as_mut(), Accum::Add, d2.as_ref(), x, -1.0, Par::Seq);
                    s += fro2(r.as_ref());
                }
                e += mu * 0.5 * s;
            }
        }
        e
    }

    /// The gradient `∇E(X) = H(X) − μ_d B Aᵀ` (k_to × k_from, all columns, including the fixed
    /// first one). O(q k³).
    ///
    /// # Panics
    /// When `x` is not `k_to × k_from` (programmer error).
    pub fn gradient(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        assert_eq!((x.nrows(), x.ncols()), (self.k_to, self.k_from));
        let mut g = self.apply_h(x);
        matmul(
            g.as_mut(),
            Accum::Add,
            self.b.as_ref(),
            self.a.as_ref().transpose(),
            -self.mu[0],
            Par::Seq,
        );
        g
    }

    /// The Hessian applied to `v` (the energy is quadratic: `H` is constant).
    fn apply_h(&self, v: MatRef<'_, f64>) -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(self.k_to, self.k_from);
        if self.mu[0] > 0.0 {
            matmul(
                out.as_mut(),
                Accum::Add,
                v,
                self.aat.as_ref(),
                self.mu[0],
                Par::Seq,
            );
        }
        if self.mu[1] > 0.0 {
            for j in 0..self.k_from {
                for i in 0..self.k_to {
                    out[(i, j)] += self.mu[1] * self.mask[(i, j)] * v[(i, j)];
                }
            }
        }
        for (mu, cat, s) in [
            (self.mu[2], &self.cat_dcomm, &self.s_dcomm),
            (self.mu[3], &self.cat_orient, &self.s_orient),
        ] {
            let Some((s1, s2)) = s else { continue };
            if mu <= 0.0 {
                continue;
            }
            matmul(out.as_mut(), Accum::Add, v, s1.as_ref(), mu, Par::Seq);
            matmul(out.as_mut(), Accum::Add, s2.as_ref(), v, mu, Par::Seq);
            if let Some(cat) = cat {
                // − Σ D2 V D1ᵀ + D2ᵀ V D1
                cat.cross(v, out.as_mut(), -mu);
            }
        }
        out
    }
}

fn fro2(m: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            s += m[(i, j)] * m[(i, j)];
        }
    }
    s
}

fn dot(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            s += a[(i, j)] * b[(i, j)];
        }
    }
    s
}

/// The Laplacian mask (k_to × k_from) of [`LaplacianTerm`].
pub fn lap_mask(ev_from: &[f64], ev_to: &[f64], term: LaplacianTerm) -> Mat<f64> {
    let (k1, k2) = (ev_from.len(), ev_to.len());
    match term {
        LaplacianTerm::Plain => Mat::from_fn(k2, k1, |i, j| (ev_from[j] - ev_to[i]).powi(2)),
        LaplacianTerm::Resolvent { gamma } => {
            let scale = ev_from
                .iter()
                .chain(ev_to)
                .fold(0.0f64, |m, x| m.max(x.abs()))
                .max(f64::MIN_POSITIVE);
            let parts = |l: f64| {
                let g = (l.abs() / scale).powf(gamma);
                (g / (g * g + 1.0), 1.0 / (g * g + 1.0))
            };
            let p1: Vec<(f64, f64)> = ev_from.iter().map(|&l| parts(l)).collect();
            let p2: Vec<(f64, f64)> = ev_to.iter().map(|&l| parts(l)).collect();
            Mat::from_fn(k2, k1, |i, j| {
                (p1[j].0 - p2[i].0).powi(2) + (p1[j].1 - p2[i].1).powi(2)
            })
        }
    }
}

/// pyFM's effective number of descriptors `(tr G)² / ‖G‖²_F`, `G = F[1:]ᵀ F[1:]`.
fn effective_p(f: &Mat<f64>) -> f64 {
    let k = f.nrows();
    if k < 2 {
        return 1.0;
    }
    let fr = f.as_ref().subrows(1, k - 1);
    let g = mat_mul(fr, fr.transpose()); // same nonzero spectrum as Fᵀ F
    let tr: f64 = (0..g.nrows()).map(|i| g[(i, i)]).sum();
    let den = fro2(g.as_ref());
    if den > 0.0 { tr * tr / den } else { 1.0 }
}

/// pyFM's `canonical_taus` (descr, lap, dcomm, orient).
/// μ of the normalized weights: each unit weight divided by its term's canonical scale.
fn normalized_mu(w_unit: &[f64; 4], taus: &[f64; 4]) -> [f64; 4] {
    std::array::from_fn(|t| w_unit[t] / taus[t])
}

fn canonical_taus(
    a: &Mat<f64>,
    b: &Mat<f64>,
    dcomm: &[OpPair],
    orient: &[OpPair],
    mask: &Mat<f64>,
) -> [f64; 4] {
    let (k1, k2) = (a.nrows() as f64, b.nrows() as f64);
    let m = k1.min(k2);
    let p_eff = (0.5 * (effective_p(a) + effective_p(b))).max(1e-12);
    let guard = |v: f64| if v > 0.0 { v } else { 1.0 };
    let tau_descr = guard(m * fro2(a.as_ref().subrows(1, a.nrows() - 1)) / k1 / p_eff);
    let mask_sum: f64 = (0..mask.ncols())
        .map(|j| (0..mask.nrows()).map(|i| mask[(i, j)]).sum::<f64>())
        .sum();
    let tau_lap = guard(m * mask_sum / (k1 * k2));
    let op_tau = |ops: &[OpPair], skew: bool| -> f64 {
        if ops.is_empty() {
            return 1.0;
        }
        let (mut total, mut positive) = (0.0, 0.0);
        for (o1, o2) in ops {
            let pos = k2 * fro2(o1.as_ref()) + k1 * fro2(o2.as_ref());
            positive += pos;
            let tr = |o: &Mat<f64>| (0..o.nrows()).map(|i| o[(i, i)]).sum::<f64>();
            total += if skew {
                pos
            } else {
                pos - 2.0 * tr(o1) * tr(o2)
            };
        }
        let total = total.max(0.0);
        if total <= 1e-12 * positive {
            return 1.0;
        }
        total * m / (k1 * k2) / p_eff
    };
    [
        tau_descr,
        tau_lap,
        op_tau(dcomm, false),
        op_tau(orient, true),
    ]
}
