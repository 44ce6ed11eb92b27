//! The fixed support of a sparse coupling: an m × n pattern stored column-major (CSC) with a
//! precomputed row-major (CSR) permutation for row-wise operations.

use std::ops::Range;

use faer::sparse::{SparseColMat, SymbolicSparseColMat};

use crate::error::PatternError;

/// An m × n sparsity pattern (target rows × source columns in the paper's convention).
///
/// Storage is CSC: the entries of column `j` occupy positions `col_ptr[j]..col_ptr[j+1]` of a
/// value vector of length [`nnz`](Self::nnz); `row_idx` is strictly increasing inside each
/// column. A CSR view is precomputed: the entries of row `i` are `row_ptr[i]..row_ptr[i+1]` of
/// [`row_cols`](Self::row_cols) (their column indices, increasing) and
/// [`row_positions`](Self::row_positions) (their positions in the CSC value vector).
///
/// Values are never stored here: they live in a plain `Vec<f64>` of length `nnz` aligned with
/// the CSC order, so one pattern serves many value vectors (iterates, gradients, kernels).
///
/// Memory: `8(n+1) + 4 nnz` bytes for CSC plus `8(m+1) + 12 nnz` for the CSR permutation.
#[derive(Debug, Clone, PartialEq)]
pub struct SparsePattern {
    nrows: usize,
    ncols: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<u32>,
    row_ptr: Vec<usize>,
    row_col: Vec<u32>,
    row_pos: Vec<usize>,
}

impl SparsePattern {
    /// Builds a pattern from CSC arrays, validating them.
    ///
    /// Inputs: `col_ptr` of length `ncols + 1` (starts at 0, non-decreasing, ends at
    /// `row_idx.len()`), `row_idx` strictly increasing within each column, all `< nrows`.
    /// Cost O(nnz + m + n).
    ///
    /// # Errors
    /// [`PatternError`] naming the first broken invariant.
    pub fn new(
        nrows: usize,
        ncols: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<u32>,
    ) -> Result<Self, PatternError> {
        if nrows > u32::MAX as usize {
            return Err(PatternError::TooManyRows { nrows });
        }
        if col_ptr.len() != ncols + 1 {
            return Err(PatternError::ColPtrLength {
                expected: ncols + 1,
                got: col_ptr.len(),
            });
        }
        let nnz = row_idx.len();
        if col_ptr[0] != 0 {
            return Err(PatternError::ColPtrInvalid { col: 0, nnz });
        }
        for j in 0..ncols {
            if col_ptr[j + 1] < col_ptr[j] || col_ptr[j + 1] > nnz {
                return Err(PatternError::ColPtrInvalid { col: j, nnz });
            }
        }
        if col_ptr[ncols] != nnz {
            return Err(PatternError::ColPtrInvalid { col: ncols, nnz });
        }
        for j in 0..ncols {
            let rows = &row_idx[col_ptr[j]..col_ptr[j + 1]];
            for (k, &r) in rows.iter().enumerate() {
                if r as usize >= nrows {
                    return Err(PatternError::RowOutOfBounds {
                        col: j,
                        row: r as usize,
                        nrows,
                    });
                }
                if k > 0 && rows[k - 1] >= r {
                    return Err(PatternError::UnsortedOrDuplicate {
                        col: j,
                        row: r as usize,
                    });
                }
            }
        }
        // CSR permutation by counting sort; walking columns in order keeps row_col sorted.
        let mut row_ptr = vec![0usize; nrows + 1];
        for &r in &row_idx {
            row_ptr[r as usize + 1] += 1;
        }
        for i in 0..nrows {
            row_ptr[i + 1] += row_ptr[i];
        }
        let mut next = row_ptr.clone();
        let mut row_col = vec![0u32; nnz];
        let mut row_pos = vec![0usize; nnz];
        for j in 0..ncols {
            for p in col_ptr[j]..col_ptr[j + 1] {
                let r = row_idx[p] as usize;
                let q = next[r];
                next[r] += 1;
                row_col[q] = j as u32;
                row_pos[q] = p;
            }
        }
        Ok(Self {
            nrows,
            ncols,
            col_ptr,
            row_idx,
            row_ptr,
            row_col,
            row_pos,
        })
    }

    /// Builds a pattern from a list of `(row, col)` entries in any order; duplicates are merged.
    /// Cost O(nnz log nnz).
    ///
    /// # Errors
    /// [`PatternError::RowOutOfBounds`] / [`PatternError::ColOutOfBounds`] for indices out of
    /// range, [`PatternError::TooManyRows`] if `nrows > u32::MAX`.
    pub fn from_entries(
        nrows: usize,
        ncols: usize,
        entries: &[(usize, usize)],
    ) -> Result<Self, PatternError> {
        if nrows > u32::MAX as usize {
            return Err(PatternError::TooManyRows { nrows });
        }
        let mut e: Vec<(usize, usize)> = Vec::with_capacity(entries.len());
        for &(i, j) in entries {
            if j >= ncols {
                return Err(PatternError::ColOutOfBounds { col: j, ncols });
            }
            if i >= nrows {
                return Err(PatternError::RowOutOfBounds {
                    col: j,
                    row: i,
                    nrows,
                });
            }
            e.push((j, i));
        }
        e.sort_unstable();
        e.dedup();
        let mut col_ptr = vec![0usize; ncols + 1];
        for &(j, _) in &e {
            col_ptr[j + 1] += 1;
        }
        for j in 0..ncols {
            col_ptr[j + 1] += col_ptr[j];
        }
        let row_idx = e.iter().map(|&(_, i)| i as u32).collect();
        Self::new(nrows, ncols, col_ptr, row_idx)
    }

    /// The full m × n pattern (every entry present), column-major. Cost O(mn).
    ///
    /// # Errors
    /// [`PatternError::TooManyRows`] if `nrows > u32::MAX`.
    pub fn dense(nrows: usize, ncols: usize) -> Result<Self, PatternError> {
        if nrows > u32::MAX as usize {
            return Err(PatternError::TooManyRows { nrows });
        }
        let col_ptr = (0..=ncols).map(|j| j * nrows).collect();
        let row_idx = (0..ncols).flat_map(|_| 0..nrows as u32).collect();
        Self::new(nrows, ncols, col_ptr, row_idx)
    }

    /// Number of rows m.
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns n.
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Number of stored entries (length of every value vector on this pattern).
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// CSC column pointers (length n + 1).
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }

    /// CSC row indices (length nnz), strictly increasing within each column.
    pub fn row_idx(&self) -> &[u32] {
        &self.row_idx
    }

    /// CSR row pointers (length m + 1) into [`row_cols`](Self::row_cols) /
    /// [`row_positions`](Self::row_positions).
    pub fn row_ptr(&self) -> &[usize] {
        &self.row_ptr
    }

    /// Column index of every entry in CSR order (length nnz), increasing within each row.
    pub fn row_cols(&self) -> &[u32] {
        &self.row_col
    }

    /// CSC position of every entry in CSR order (length nnz): a permutation of `0..nnz`.
    pub fn row_positions(&self) -> &[usize] {
        &self.row_pos
    }

    /// Positions of column `j`'s entries in a value vector. Panics if `j >= ncols` (programmer
    /// error).
    pub fn col_range(&self, j: usize) -> Range<usize> {
        self.col_ptr[j]..self.col_ptr[j + 1]
    }

    /// Row indices of column `j`.
    pub fn col_rows(&self, j: usize) -> &[u32] {
        &self.row_idx[self.col_range(j)]
    }

    /// Range of row `i`'s entries in the CSR arrays.
    pub fn row_range(&self, i: usize) -> Range<usize> {
        self.row_ptr[i]..self.row_ptr[i + 1]
    }

    /// Position of entry `(i, j)` in a value vector, if it is on the pattern. O(log nnz_col).
    pub fn find(&self, i: usize, j: usize) -> Option<usize> {
        if i >= self.nrows || j >= self.ncols {
            return None;
        }
        let r = self.col_range(j);
        self.row_idx[r.clone()]
            .binary_search(&(i as u32))
            .ok()
            .map(|k| r.start + k)
    }

    /// Number of entries of every column (length n).
    pub fn nnz_per_col(&self) -> Vec<usize> {
        self.col_ptr.windows(2).map(|w| w[1] - w[0]).collect()
    }

    /// Number of entries of every row (length m).
    pub fn nnz_per_row(&self) -> Vec<usize> {
        self.row_ptr.windows(2).map(|w| w[1] - w[0]).collect()
    }

    /// Checks that a value vector fits the pattern.
    ///
    /// # Errors
    /// [`PatternError::LengthMismatch`] if `values.len() != nnz`.
    pub fn check_values(&self, what: &'static str, values: &[f64]) -> Result<(), PatternError> {
        check_len(what, self.nnz(), values.len())
    }

    /// Weighted row sums `r_i = Σ_j U_ij w_j` (e.g. `U s_N` with `w = s_N`, length n).
    /// Cost O(nnz).
    ///
    /// # Errors
    /// [`PatternError::LengthMismatch`] if `values.len() != nnz` or `col_weights.len() != n`.
    pub fn weighted_row_sums(
        &self,
        values: &[f64],
        col_weights: &[f64],
    ) -> Result<Vec<f64>, PatternError> {
        self.check_values("values", values)?;
        check_len("col_weights", self.ncols, col_weights.len())?;
        let mut r = vec![0.0; self.nrows];
        for j in 0..self.ncols {
            let w = col_weights[j];
            for p in self.col_range(j) {
                r[self.row_idx[p] as usize] += values[p] * w;
            }
        }
        Ok(r)
    }

    /// Weighted column sums `c_j = Σ_i U_ij w_i` (e.g. `Uᵀ s_M` with `w = s_M`, length m).
    /// Cost O(nnz).
    ///
    /// # Errors
    /// [`PatternError::LengthMismatch`] if `values.len() != nnz` or `row_weights.len() != m`.
    pub fn weighted_col_sums(
        &self,
        values: &[f64],
        row_weights: &[f64],
    ) -> Result<Vec<f64>, PatternError> {
        self.check_values("values", values)?;
        check_len("row_weights", self.nrows, row_weights.len())?;
        Ok((0..self.ncols)
            .map(|j| {
                self.col_range(j)
                    .map(|p| values[p] * row_weights[self.row_idx[p] as usize])
                    .sum()
            })
            .collect())
    }

    /// Values permuted to CSR order (`out[q] = values[row_positions[q]]`).
    ///
    /// # Errors
    /// [`PatternError::LengthMismatch`] if `values.len() != nnz`.
    pub fn values_to_csr(&self, values: &[f64]) -> Result<Vec<f64>, PatternError> {
        self.check_values("values", values)?;
        Ok(self.row_pos.iter().map(|&p| values[p]).collect())
    }

    /// A faer sparse matrix with this pattern and `values` (copied). Cost O(nnz + n).
    ///
    /// # Errors
    /// [`PatternError::LengthMismatch`] if `values.len() != nnz`.
    pub fn to_faer(&self, values: &[f64]) -> Result<SparseColMat<usize, f64>, PatternError> {
        self.check_values("values", values)?;
        let row_idx: Vec<usize> = self.row_idx.iter().map(|&r| r as usize).collect();
        // The invariants faer checks are exactly the ones validated in `new`.
        let symbolic = SymbolicSparseColMat::new_checked(
            self.nrows,
            self.ncols,
            self.col_ptr.clone(),
            None,
            row_idx,
        );
        Ok(SparseColMat::new(symbolic, values.to_vec()))
    }

    /// The pattern and CSC-ordered values of a faer sparse matrix. Accepts non-compact storage
    /// (`col_nnz`) and unsorted row indices; stored explicit zeros stay on the pattern.
    /// Cost O(nnz log nnz_col).
    ///
    /// # Errors
    /// [`PatternError::UnsortedOrDuplicate`] if a column repeats a row index,
    /// [`PatternError::TooManyRows`] if `nrows > u32::MAX`.
    pub fn from_faer(mat: &SparseColMat<usize, f64>) -> Result<(Self, Vec<f64>), PatternError> {
        let sym = mat.symbolic();
        let (nrows, ncols) = (sym.nrows(), sym.ncols());
        if nrows > u32::MAX as usize {
            return Err(PatternError::TooManyRows { nrows });
        }
        let cp = sym.col_ptr();
        let cn = sym.col_nnz();
        let ri = sym.row_idx();
        let val = mat.val();
        let mut col_ptr = Vec::with_capacity(ncols + 1);
        col_ptr.push(0usize);
        let mut row_idx = Vec::new();
        let mut values = Vec::new();
        let mut col: Vec<(usize, f64)> = Vec::new();
        for j in 0..ncols {
            let start = cp[j];
            let end = match cn {
                Some(cn) => start + cn[j],
                None => cp[j + 1],
            };
            col.clear();
            col.extend((start..end).map(|p| (ri[p], val[p])));
            col.sort_by_key(|&(r, _)| r);
            for k in 0..col.len() {
                if k > 0 && col[k].0 == col[k - 1].0 {
                    return Err(PatternError::UnsortedOrDuplicate {
                        col: j,
                        row: col[k].0,
                    });
                }
                row_idx.push(col[k].0 as u32);
                values.push(col[k].1);
            }
            col_ptr.push(row_idx.len());
        }
        Ok((Self::new(nrows, ncols, col_ptr, row_idx)?, values))
    }
}

pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    got: usize,
) -> Result<(), PatternError> {
    if expected == got {
        Ok(())
    } else {
        Err(PatternError::LengthMismatch {
            what,
            expected,
            got,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csr_view_is_the_transpose() {
        let p =
            SparsePattern::from_entries(3, 4, &[(2, 0), (0, 0), (1, 1), (0, 3), (2, 3), (1, 2)])
                .unwrap();
        assert_eq!(p.col_ptr(), &[0, 2, 3, 4, 6]);
        assert_eq!(p.row_idx(), &[0, 2, 1, 1, 0, 2]);
        assert_eq!(p.row_ptr(), &[0, 2, 4, 6]);
        assert_eq!(p.row_cols(), &[0, 3, 1, 2, 0, 3]);
        for i in 0..3 {
            for q in p.row_range(i) {
                let pos = p.row_positions()[q];
                assert_eq!(p.row_idx()[pos] as usize, i);
                assert_eq!(p.find(i, p.row_cols()[q] as usize), Some(pos));
            }
        }
        assert_eq!(p.nnz_per_row(), vec![2, 2, 2]);
        assert_eq!(p.nnz_per_col(), vec![2, 1, 1, 2]);
        assert_eq!(p.find(1, 0), None);
    }

    #[test]
    fn invalid_patterns_are_rejected() {
        assert!(matches!(
            SparsePattern::new(2, 1, vec![0, 2], vec![1, 0]),
            Err(PatternError::UnsortedOrDuplicate { col: 0, row: 0 })
        ));
        assert!(matches!(
            SparsePattern::new(2, 1, vec![0, 1], vec![2]),
            Err(PatternError::RowOutOfBounds { .. })
        ));
        assert!(matches!(
            SparsePattern::new(2, 2, vec![0, 1], vec![0]),
            Err(PatternError::ColPtrLength { .. })
        ));
        assert!(matches!(
            SparsePattern::new(2, 2, vec![0, 2, 1], vec![0]),
            Err(PatternError::ColPtrInvalid { .. })
        ));
    }

    #[test]
    fn weighted_sums_match_dense_products() {
        let p = SparsePattern::dense(3, 2).unwrap();
        let u = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // columns (1,2,3), (4,5,6)
        let rs = p.weighted_row_sums(&u, &[0.5, 2.0]).unwrap();
        assert_eq!(rs, vec![8.5, 11.0, 13.5]);
        let cs = p.weighted_col_sums(&u, &[1.0, 0.0, 2.0]).unwrap();
        assert_eq!(cs, vec![7.0, 16.0]);
        assert!(p.weighted_row_sums(&u, &[1.0]).is_err());
    }

    #[test]
    fn faer_round_trip_preserves_pattern_and_values() {
        let p = SparsePattern::from_entries(4, 3, &[(3, 0), (0, 1), (2, 1), (1, 2)]).unwrap();
        let v = [1.5, -2.0, 3.0, 4.25];
        let m = p.to_faer(&v).unwrap();
        assert_eq!(m.symbolic().nrows(), 4);
        let (q, w) = SparsePattern::from_faer(&m).unwrap();
        assert_eq!(p, q);
        assert_eq!(&w, &v);
    }
}
