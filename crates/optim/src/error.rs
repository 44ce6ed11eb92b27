//! Typed errors of the crate.

use thiserror::Error;

/// An invalid sparsity pattern or a value vector that does not fit a pattern.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PatternError {
    /// `col_ptr` must have `ncols + 1` entries.
    #[error("col_ptr has {got} entries, expected ncols + 1 = {expected}")]
    ColPtrLength {
        /// `ncols + 1`.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// `col_ptr` must start at 0, be non-decreasing and end at `row_idx.len()`.
    #[error(
        "col_ptr is not a valid prefix sum at column {col} (must start at 0, be non-decreasing and end at nnz = {nnz})"
    )]
    ColPtrInvalid {
        /// First column where the invariant breaks.
        col: usize,
        /// Length of `row_idx`.
        nnz: usize,
    },
    /// A row index is `>= nrows`.
    #[error("row index {row} in column {col} is out of bounds (nrows = {nrows})")]
    RowOutOfBounds {
        /// Column of the entry.
        col: usize,
        /// Offending row index.
        row: usize,
        /// Number of rows.
        nrows: usize,
    },
    /// A column index is `>= ncols` (when building from entries).
    #[error("column index {col} is out of bounds (ncols = {ncols})")]
    ColOutOfBounds {
        /// Offending column index.
        col: usize,
        /// Number of columns.
        ncols: usize,
    },
    /// Row indices within a column must be strictly increasing (sorted, no duplicates).
    #[error("row indices of column {col} are not strictly increasing at row {row}")]
    UnsortedOrDuplicate {
        /// Column of the entry.
        col: usize,
        /// Row index that is not larger than its predecessor.
        row: usize,
    },
    /// Row indices are stored as `u32`.
    #[error("{nrows} rows do not fit the u32 row indices")]
    TooManyRows {
        /// Requested number of rows.
        nrows: usize,
    },
    /// A vector has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    LengthMismatch {
        /// Which vector.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
}

/// Failure of a projection or of Sinkhorn scaling.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ProjectionError {
    /// The pattern or an input vector is malformed.
    #[error(transparent)]
    Pattern(#[from] PatternError),
    /// A column of the pattern has no entry, so its constraint cannot be met.
    #[error("column {col} of the support pattern is empty: its constraint cannot be satisfied")]
    EmptyColumn {
        /// Column index (0-based).
        col: usize,
    },
    /// A row of the pattern has no entry, so its constraint cannot be met.
    #[error("row {row} of the support pattern is empty: its constraint cannot be satisfied")]
    EmptyRow {
        /// Row index (0-based).
        row: usize,
    },
    /// A weight is negative, non-finite or (where positivity is required) zero.
    #[error("{what}[{index}] = {value} is not a valid weight ({requirement})")]
    InvalidWeight {
        /// Which weight vector.
        what: &'static str,
        /// Index of the weight.
        index: usize,
        /// Its value.
        value: f64,
        /// What was required.
        requirement: &'static str,
    },
    /// Every weight on the support of a column is zero.
    #[error("all weights on the support of column {col} are zero: Σ w_i u_i = 1 is impossible")]
    ZeroWeights {
        /// Column index.
        col: usize,
    },
    /// An input value is NaN or infinite.
    #[error("{what}[{index}] is not finite")]
    NonFinite {
        /// Which vector.
        what: &'static str,
        /// Index of the value.
        index: usize,
    },
    /// The row and column constraints are inconsistent: Σ s_m ≠ Σ s_n.
    #[error(
        "total target mass Σ s_m = {target_mass} differs from total source mass Σ s_n = {source_mass}"
    )]
    MassMismatch {
        /// Σ_i s_m\[i\].
        target_mass: f64,
        /// Σ_j s_n\[j\].
        source_mass: f64,
    },
    /// A connected component of the support (as a bipartite row/column graph) carries different
    /// target and source mass, so no coupling on the support can exist.
    #[error(
        "support component containing row {row} has target mass {target_mass} but source mass {source_mass}"
    )]
    ComponentMassMismatch {
        /// Smallest row index of the component.
        row: usize,
        /// Σ s_m over the rows of the component.
        target_mass: f64,
        /// Σ s_n over the columns of the component.
        source_mass: f64,
    },
    /// The constraint violation stalled: the support admits no feasible coupling (a Hall-type
    /// obstruction), so the dual is unbounded.
    #[error(
        "projection stalled at constraint violation {violation:e} after {iterations} iterations: the support admits no feasible coupling"
    )]
    Infeasible {
        /// Max constraint violation when stopping.
        violation: f64,
        /// Outer iterations performed.
        iterations: usize,
    },
    /// The iteration limit was hit while the violation was still decreasing.
    #[error("no convergence after {iterations} iterations (constraint violation {violation:e})")]
    NotConverged {
        /// Max constraint violation when stopping.
        violation: f64,
        /// Iterations performed.
        iterations: usize,
    },
}

/// Failure of [`crate::fista`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OptimError {
    /// The projection failed.
    #[error("projection failed: {0}")]
    Projection(#[from] ProjectionError),
    /// The objective returned a NaN/infinite energy or gradient.
    #[error("objective returned a non-finite energy or gradient at iteration {iter}")]
    NonFiniteObjective {
        /// FISTA iteration (0 = the starting point).
        iter: usize,
    },
    /// An option is out of range.
    #[error("invalid option {name}: {reason}")]
    InvalidOptions {
        /// Option name.
        name: &'static str,
        /// Why.
        reason: &'static str,
    },
}
