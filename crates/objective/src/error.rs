//! The error type of the performance-index, weighting and comfort functions.

use thiserror::Error;

/// Everything that can be wrong with the input of an index, a weighting matrix or a comfort metric.
///
/// Messages start lower-case and name the offending entry: its position and, where the caller gave
/// labels (channel names, parameter names), its label.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ObjectiveError {
    /// A weighting matrix is not square.
    #[error("weighting matrix {matrix} must be square, got {rows} x {cols}")]
    NotSquare {
        /// Which matrix (`W` or `R`).
        matrix: &'static str,
        /// Number of rows.
        rows: usize,
        /// Number of columns.
        cols: usize,
    },
    /// The matrix is empty.
    #[error("weighting matrix {matrix} is empty: at least one sensor is needed")]
    Empty {
        /// Which matrix (`W` or `R`).
        matrix: &'static str,
    },
    /// An entry is NaN or infinite.
    #[error("entry {matrix}[{row},{col}] ({label}) is not finite: {value}")]
    NonFinite {
        /// Which matrix or vector.
        matrix: &'static str,
        /// Row index (0-based).
        row: usize,
        /// Column index (0-based).
        col: usize,
        /// Label of the row entry (channel or parameter name; the index if unlabelled).
        label: String,
        /// The offending value, as text (it may be complex).
        value: String,
    },
    /// A diagonal entry is negative.
    #[error(
        "diagonal entry {matrix}[{index},{index}] ({label}) is negative: {value}; a weighting must be positive semidefinite"
    )]
    NegativeDiagonal {
        /// Which matrix.
        matrix: &'static str,
        /// Index of the entry (0-based).
        index: usize,
        /// Label of the entry.
        label: String,
        /// The negative value.
        value: f64,
    },
    /// A diagonal entry of a Hermitian matrix has a non-zero imaginary part.
    #[error(
        "diagonal entry {matrix}[{index},{index}] ({label}) has imaginary part {imag}; a Hermitian matrix has a real diagonal"
    )]
    ComplexDiagonal {
        /// Which matrix.
        matrix: &'static str,
        /// Index of the entry (0-based).
        index: usize,
        /// Label of the entry.
        label: String,
        /// The imaginary part found.
        imag: f64,
    },
    /// `M[i,j]` differs from `conj(M[j,i])` by more than the tolerance.
    #[error(
        "weighting matrix {matrix} is not Hermitian: {matrix}[{row},{col}] ({row_label}/{col_label}) = {value} but conj({matrix}[{col},{row}]) = {mirror}"
    )]
    NotHermitian {
        /// Which matrix.
        matrix: &'static str,
        /// Row index (0-based).
        row: usize,
        /// Column index (0-based).
        col: usize,
        /// Label of the row.
        row_label: String,
        /// Label of the column.
        col_label: String,
        /// `M[row,col]`.
        value: num_complex::Complex64,
        /// `conj(M[col,row])`.
        mirror: num_complex::Complex64,
    },
    /// The matrix has a negative eigenvalue beyond round-off.
    #[error(
        "weighting matrix {matrix} is not positive semidefinite: eigenvalue {eigenvalue:e} (the largest is {largest:e}); its eigenvector is dominated by entry {dominant_index} ({dominant_label})"
    )]
    NegativeEigenvalue {
        /// Which matrix.
        matrix: &'static str,
        /// The most negative eigenvalue.
        eigenvalue: f64,
        /// The largest eigenvalue, for scale.
        largest: f64,
        /// Index of the largest component of the offending eigenvector.
        dominant_index: usize,
        /// Label of that component.
        dominant_label: String,
    },
    /// The eigenvalue solver did not converge.
    #[error("the eigenvalue check of {matrix} did not converge")]
    EigenFailed {
        /// Which matrix.
        matrix: &'static str,
    },
    /// A vector has the wrong length.
    #[error("{what} has length {found}, expected {expected}")]
    LengthMismatch {
        /// What was passed.
        what: String,
        /// Expected length.
        expected: usize,
        /// Length found.
        found: usize,
    },
    /// A load-case weight is negative or not finite.
    #[error("load case {case} weight {value} must be finite and non-negative")]
    InvalidCaseWeight {
        /// Index of the load case (0-based).
        case: usize,
        /// The weight given.
        value: f64,
    },
    /// No load case was given, or all weights are zero.
    #[error("at least one load case with a positive weight is needed")]
    NoLoadCase,
    /// The nominal objective J₀ is zero (or not finite), so PI = (J/J₀ − 1)·100 % is undefined.
    #[error(
        "the nominal objective J0 = {j0} is not positive: the nominal response is zero under W, so PI is undefined"
    )]
    ZeroReference {
        /// The value found.
        j0: f64,
    },
    /// A scalar argument (frequency, reference value, factor) is out of its domain.
    #[error("{name} = {value} is invalid: {reason}")]
    InvalidValue {
        /// Name of the argument.
        name: String,
        /// The value given.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
}
