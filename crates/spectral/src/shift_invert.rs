//! The shift-invert operator `T = M^{1/2} (L − σM)^{-1} M^{1/2}` on faer's sparse Cholesky
//! (its symbolic analysis reusable across meshes of one connectivity), and the inertia count
//! of `L − τM` that checks no eigenvalue was missed.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::reborrow::ReborrowMut;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, MatMut, Par, Side};

use crate::error::{Result, SpectralError};
use crate::laplacian::Laplacian;

/// The symbolic Cholesky analysis (fill-reducing AMD ordering, elimination tree, supernodes) of
/// `L − σM`. It depends only on the sparsity pattern of `L`, so it can be computed once and reused
/// for every mesh with the same connectivity (e.g. the poses of one TOSCA class) and every shift.
/// Cheap to clone (reference counted).
#[derive(Clone, Debug)]
pub struct SymbolicAnalysis {
    inner: Arc<SymbolicCholesky<usize>>,
    col_ptr: Arc<Vec<usize>>,
    row_idx: Arc<Vec<usize>>,
}

impl SymbolicAnalysis {
    /// Analyses the pattern of `lap.stiffness` (plus its diagonal).
    ///
    /// # Errors
    /// [`SpectralError::Factorization`] when faer cannot allocate the analysis.
    pub fn new(lap: &Laplacian) -> Result<Self> {
        let a = shifted(lap, 0.0);
        let inner = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| SpectralError::Factorization {
            sigma: 0.0,
            message: format!("symbolic analysis: {e:?}"),
        })?;
        Ok(SymbolicAnalysis {
            inner: Arc::new(inner),
            col_ptr: Arc::new(a.symbolic().col_ptr().to_vec()),
            row_idx: Arc::new(a.symbolic().row_idx().to_vec()),
        })
    }

    /// Whether `a` has exactly the pattern this analysis was computed for.
    fn matches(&self, a: &SparseColMat<usize, f64>) -> bool {
        a.symbolic().col_ptr() == self.col_ptr.as_slice()
            && a.symbolic().row_idx() == self.row_idx.as_slice()
    }

    /// Whether `lap` has the sparsity pattern this analysis was computed for.
    pub fn is_compatible(&self, lap: &Laplacian) -> bool {
        self.matches(&shifted(lap, 0.0))
    }

    /// Number of stored entries of the Cholesky factor (a measure of fill-in and of the cost of
    /// one solve: about `4·nnz(factor)` flops per right-hand side).
    pub fn factor_nnz(&self) -> usize {
        self.inner.len_val()
    }
}

/// `L − σM` with the diagonal always present in the pattern.
///
/// When every column of L is sorted, duplicate-free and holds its diagonal entry (as the
/// Laplacians built by this crate are), L's pattern is copied and only the diagonal values
/// change; otherwise the matrix is assembled from triplets. Both give the same pattern and
/// the same values (`L_ii + (−σ m_i)`).
fn shifted(lap: &Laplacian, sigma: f64) -> SparseColMat<usize, f64> {
    use faer::sparse::SymbolicSparseColMat;
    let l = lap.stiffness.as_ref();
    let n = l.nrows();
    if l.ncols() == n {
        let nnz = l.compute_nnz();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(nnz);
        let mut val = Vec::with_capacity(nnz);
        col_ptr.push(0);
        let mut direct = true;
        for j in 0..n {
            let rows = l.row_idx_of_col_raw(j);
            if !rows.windows(2).all(|w| w[0] < w[1]) || rows.binary_search(&j).is_err() {
                direct = false;
                break;
            }
            for (&i, &v) in rows.iter().zip(l.val_of_col(j)) {
                row_idx.push(i);
                val.push(if i == j { v + -sigma * lap.mass[i] } else { v });
            }
            col_ptr.push(row_idx.len());
        }
        if direct {
            let sym = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
            return SparseColMat::new(sym, val);
        }
    }
    let mut trip = Vec::with_capacity(l.compute_nnz() + n);
    for j in 0..l.ncols() {
        for (&i, &v) in l.row_idx_of_col_raw(j).iter().zip(l.val_of_col(j)) {
            trip.push(Triplet::new(i, j, v));
        }
    }
    for (i, &m) in lap.mass.iter().enumerate() {
        trip.push(Triplet::new(i, i, -sigma * m));
    }
    SparseColMat::try_new_from_triplets(n, n, &trip).expect("indices in range by construction")
}

/// The factored shift-invert operator `T = M^{1/2} (L − σM)^{-1} M^{1/2}`.
#[derive(Clone, Debug)]
pub struct ShiftInvert {
    symbolic: SymbolicAnalysis,
    values: Vec<f64>,
    sqrt_mass: Vec<f64>,
    sigma: f64,
    par: Par,
}

impl ShiftInvert {
    /// Factors `L − σM` (σ in the mesh's own units, 1/length²), reusing `symbolic` when given and
    /// compatible (otherwise a fresh analysis is made).
    ///
    /// # Errors
    /// [`SpectralError::ZeroMass`] for a non-positive mass, [`SpectralError::Factorization`] when
    /// `L − σM` is not numerically positive definite (σ ≥ 0 on a mesh with a null space, or a
    /// stiffness matrix that is not PSD).
    pub fn new(
        lap: &Laplacian,
        sigma: f64,
        par: Par,
        symbolic: Option<&SymbolicAnalysis>,
    ) -> Result<Self> {
        check_mass(&lap.mass)?;
        let a = shifted(lap, sigma);
        let symbolic = match symbolic {
            Some(s) if s.matches(&a) => s.clone(),
            _ => SymbolicAnalysis::new(lap)?,
        };
        let sym = &*symbolic.inner;
        let mut values = vec![0.0; sym.len_val()];
        let req = sym.factorize_numeric_llt_scratch::<f64>(par, Default::default());
        let mut buf = MemBuffer::new(req);
        sym.factorize_numeric_llt(
            &mut values,
            a.as_ref(),
            Side::Lower,
            LltRegularization::default(),
            par,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .map_err(|e| SpectralError::Factorization {
            sigma,
            message: format!("{e:?}"),
        })?;
        Ok(ShiftInvert {
            symbolic,
            values,
            sqrt_mass: lap.mass.iter().map(|m| m.sqrt()).collect(),
            sigma,
            par,
        })
    }

    /// Dimension n.
    pub fn n(&self) -> usize {
        self.sqrt_mass.len()
    }

    /// The shift σ (mesh units).
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// The symbolic analysis used (to reuse for another mesh of the same pattern).
    pub fn symbolic(&self) -> &SymbolicAnalysis {
        &self.symbolic
    }

    /// Scratch needed by [`ShiftInvert::apply_in_place`] for `ncols` right-hand sides.
    pub fn apply_scratch(&self, ncols: usize) -> StackReq {
        self.symbolic
            .inner
            .solve_in_place_scratch::<f64>(ncols, self.par)
            .or(StackReq::new::<f64>(self.n() * ncols))
    }

    /// `x ← T x` for a block of columns (one sparse forward/backward solve pair for all of them).
    ///
    /// With a simplicial factor (faer's choice for the sparse Laplacians of surface meshes) and a
    /// block of 4, 8 or 16 columns, the block is solved in a row-major copy, so that each entry of the factor updates all
    /// right-hand sides at once from contiguous memory (one pass over the factor per solve
    /// instead of one per four columns); the arithmetic is that of the column-major solve.
    pub fn apply_in_place(&self, mut x: MatMut<'_, f64>, stack: &mut MemStack) {
        use faer::sparse::linalg::cholesky::SymbolicCholeskyRaw;
        if let SymbolicCholeskyRaw::Simplicial(s) = self.symbolic.inner.raw() {
            let l = s.factor();
            let f = SimplicialFactor {
                col_ptr: l.col_ptr(),
                row_idx: l.row_idx(),
                values: &self.values,
                fwd: self.symbolic.inner.perm().map(|p| p.arrays().0),
                sqrt_mass: &self.sqrt_mass,
            };
            match x.ncols() {
                4 => return f.apply::<4>(x, stack),
                8 => return f.apply::<8>(x, stack),
                16 => return f.apply::<16>(x, stack),
                _ => {}
            }
        }
        scale_rows(x.rb_mut(), &self.sqrt_mass);
        LltRef::new(&self.symbolic.inner, &self.values).solve_in_place_with_conj(
            Conj::No,
            x.rb_mut(),
            self.par,
            stack,
        );
        scale_rows(x, &self.sqrt_mass);
    }
}

/// A simplicial Cholesky factor `P A Pᵀ = L Lᵀ` (diagonal first in each column of L) with the
/// mass scaling of [`ShiftInvert`], applied to row-major blocks of `B` right-hand sides.
struct SimplicialFactor<'a> {
    col_ptr: &'a [usize],
    row_idx: &'a [usize],
    values: &'a [f64],
    fwd: Option<&'a [usize]>,
    sqrt_mass: &'a [f64],
}

impl SimplicialFactor<'_> {
    /// `x ← M^{1/2} A^{-1} M^{1/2} x` for `x` with `B` columns.
    fn apply<const B: usize>(&self, mut x: MatMut<'_, f64>, stack: &mut MemStack) {
        let n = self.sqrt_mass.len();
        let (cp, ri, vals) = (self.col_ptr, self.row_idx, self.values);
        let (mut buf, _) = stack.make_with(n * B, |_| 0.0f64);
        let (z, _) = buf.as_chunks_mut::<B>();
        for (i, zi) in z.iter_mut().enumerate() {
            let src = self.fwd.map_or(i, |f| f[i]);
            let sm = self.sqrt_mass[src];
            for (c, zc) in zi.iter_mut().enumerate() {
                *zc = sm * x[(src, c)];
            }
        }
        // L y = z, column by column.
        for j in 0..n {
            let (lo, hi) = (cp[j], cp[j + 1]);
            let d = vals[lo];
            let mut zj = z[j];
            for v in zj.iter_mut() {
                *v /= d;
            }
            z[j] = zj;
            for (&i, &lij) in ri[lo + 1..hi].iter().zip(&vals[lo + 1..hi]) {
                let zi = &mut z[i];
                for c in 0..B {
                    zi[c] -= lij * zj[c];
                }
            }
        }
        // Lᵀ y = z, backwards.
        for j in (0..n).rev() {
            let (lo, hi) = (cp[j], cp[j + 1]);
            let mut zj = z[j];
            for (&i, &lij) in ri[lo + 1..hi].iter().zip(&vals[lo + 1..hi]) {
                let zi = &z[i];
                for c in 0..B {
                    zj[c] -= lij * zi[c];
                }
            }
            let d = vals[lo];
            for v in zj.iter_mut() {
                *v /= d;
            }
            z[j] = zj;
        }
        for (i, zi) in z.iter().enumerate() {
            let dst = self.fwd.map_or(i, |f| f[i]);
            let sm = self.sqrt_mass[dst];
            for (c, &zc) in zi.iter().enumerate() {
                x[(dst, c)] = sm * zc;
            }
        }
    }
}

/// Number of eigenvalues of `L φ = λ M φ` strictly below `tau` (Sylvester's law of inertia:
/// the number of negative pivots of an LDLᵀ factorization of `L − τM`), reusing `symbolic`.
/// Returns `None` when the unpivoted factorization hits a zero pivot (τ numerically equal to an
/// eigenvalue) — the caller then skips the check.
pub(crate) fn count_below(
    lap: &Laplacian,
    tau: f64,
    symbolic: &SymbolicAnalysis,
    par: Par,
) -> Option<usize> {
    use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
    use faer::sparse::linalg::cholesky::SymbolicCholeskyRaw;
    use faer::sparse::linalg::cholesky::supernodal::SupernodalLdltRef;
    let a = shifted(lap, tau);
    if !symbolic.matches(&a) {
        return None;
    }
    let sym = &*symbolic.inner;
    let mut values = vec![0.0; sym.len_val()];
    let req = sym.factorize_numeric_ldlt_scratch::<f64>(par, Default::default());
    let mut buf = MemBuffer::new(req);
    sym.factorize_numeric_ldlt(
        &mut values,
        a.as_ref(),
        Side::Lower,
        LdltRegularization::default(),
        par,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .ok()?;
    let mut negative = 0;
    let mut zero = false;
    let mut visit = |d: f64| {
        if d < 0.0 {
            negative += 1;
        } else if d == 0.0 || d.is_nan() {
            zero = true;
        }
    };
    match sym.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            let cp = s.col_ptr();
            for j in 0..s.nrows() {
                visit(values[cp[j]]);
            }
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let f = SupernodalLdltRef::new(s, &values);
            for k in 0..s.n_supernodes() {
                let m = f.supernode(k).val();
                for j in 0..m.ncols() {
                    visit(m[(j, j)]);
                }
            }
        }
    }
    if zero { None } else { Some(negative) }
}

pub(crate) fn check_mass(mass: &[f64]) -> Result<()> {
    let bad: Vec<usize> = (0..mass.len())
        .filter(|&i| mass[i].is_nan() || mass[i] <= 0.0 || mass[i].is_infinite())
        .collect();
    if let Some(&vertex) = bad.first() {
        return Err(SpectralError::ZeroMass {
            vertex,
            mass: mass[vertex],
            count: bad.len(),
        });
    }
    Ok(())
}

fn scale_rows(mut x: MatMut<'_, f64>, s: &[f64]) {
    for j in 0..x.ncols() {
        let mut col = x.rb_mut().col_mut(j);
        for (i, si) in s.iter().enumerate() {
            col[i] *= si;
        }
    }
}
