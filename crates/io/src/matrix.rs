//! The in-memory forms the readers return: dense real or complex matrices, and sparse triplets.

use faer::{Mat, c64};

/// The most bytes a reader may hold for one file's data: 2³⁰ (1 GiB). A file longer than this is
/// not read, a size a file declares (a MAT-file's compressed element) is checked against it
/// before anything is allocated, and [`DENSE_LIMIT`] derives from it.
pub const MEMORY_BUDGET: usize = 1 << 30;

/// The largest number of entries (rows × columns) the dense readers build: 2²⁵ (33 554 432,
/// e.g. 5792 × 5792), i.e. 256 MiB of `f64` or 512 MiB of complex values, half of
/// [`MEMORY_BUDGET`]. Larger matrices (a NASTRAN K of a full airframe) must be read with the
/// sparse readers, and a size line of a few bytes cannot make a dense reader exhaust memory.
pub const DENSE_LIMIT: usize = MEMORY_BUDGET / 32;

/// A sparse matrix made dense, refused beyond [`DENSE_LIMIT`] entries.
pub(crate) fn dense_checked(
    path: &std::path::Path,
    matrix: Option<&str>,
    m: &SparseMatrix,
) -> crate::Result<Matrix> {
    let (nrows, ncols) = (m.nrows(), m.ncols());
    match nrows.checked_mul(ncols) {
        Some(n) if n <= DENSE_LIMIT => Ok(m.to_dense()),
        _ => Err(crate::IoError::TooLargeForDense {
            path: path.to_path_buf(),
            matrix: matrix.map(str::to_string),
            nrows,
            ncols,
            limit: DENSE_LIMIT,
        }),
    }
}

/// A dense matrix read from a file: real when the file stores reals (or integers, or a pattern),
/// complex when it stores complex values.
#[derive(Debug, Clone, PartialEq)]
pub enum Matrix {
    /// Real entries.
    Real(Mat<f64>),
    /// Complex entries.
    Complex(Mat<c64>),
}

impl Matrix {
    /// Number of rows.
    pub fn nrows(&self) -> usize {
        match self {
            Matrix::Real(m) => m.nrows(),
            Matrix::Complex(m) => m.nrows(),
        }
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        match self {
            Matrix::Real(m) => m.ncols(),
            Matrix::Complex(m) => m.ncols(),
        }
    }

    /// The real matrix, or `None` when the file stored complex values.
    pub fn as_real(&self) -> Option<&Mat<f64>> {
        match self {
            Matrix::Real(m) => Some(m),
            Matrix::Complex(_) => None,
        }
    }

    /// The complex matrix, or `None` when the file stored real values.
    pub fn as_complex(&self) -> Option<&Mat<c64>> {
        match self {
            Matrix::Complex(m) => Some(m),
            Matrix::Real(_) => None,
        }
    }

    /// The matrix as complex (a real matrix gets zero imaginary parts).
    pub fn to_complex(&self) -> Mat<c64> {
        match self {
            Matrix::Real(m) => Mat::from_fn(m.nrows(), m.ncols(), |i, j| c64::new(m[(i, j)], 0.0)),
            Matrix::Complex(m) => m.clone(),
        }
    }

    /// Consumes the matrix and returns it when real.
    pub fn into_real(self) -> Option<Mat<f64>> {
        match self {
            Matrix::Real(m) => Some(m),
            Matrix::Complex(_) => None,
        }
    }

    /// The non-zero entries as triplets, column by column (zeros are dropped).
    pub fn to_sparse(&self) -> SparseMatrix {
        match self {
            Matrix::Real(m) => SparseMatrix::Real(Triplets::from_dense(m)),
            Matrix::Complex(m) => SparseMatrix::Complex(Triplets::from_dense(m)),
        }
    }
}

/// A scalar the readers store: `f64` or [`c64`].
pub trait Scalar: Copy + PartialEq + std::ops::AddAssign + std::fmt::Debug + 'static {
    /// The additive identity.
    fn zero() -> Self;
    /// Whether the value is +0 bit for bit: the only value a sparse form leaves out
    /// (−0.0 is kept, so that dense → sparse → dense is exact to the bit).
    fn is_zero(&self) -> bool;
}

impl Scalar for f64 {
    fn zero() -> Self {
        0.0
    }
    fn is_zero(&self) -> bool {
        self.to_bits() == 0
    }
}

impl Scalar for c64 {
    fn zero() -> Self {
        c64::new(0.0, 0.0)
    }
    fn is_zero(&self) -> bool {
        self.re.to_bits() == 0 && self.im.to_bits() == 0
    }
}

/// A sparse matrix as (row, column, value) triplets, 0-based.
///
/// Entries keep the file's order. Duplicated positions are allowed in this form and
/// mean a sum (as in scipy's `coo_matrix` and faer's `try_new_from_triplets`):
/// [`Triplets::to_dense`] adds them.
#[derive(Debug, Clone, PartialEq)]
pub struct Triplets<T> {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// `(row, column, value)`, 0-based.
    pub entries: Vec<(usize, usize, T)>,
}

impl<T: Scalar> Triplets<T> {
    /// An empty `nrows × ncols` matrix.
    pub fn new(nrows: usize, ncols: usize) -> Self {
        Self {
            nrows,
            ncols,
            entries: Vec::new(),
        }
    }

    /// The non-zero entries of a dense matrix, column by column (see [`Scalar::is_zero`]).
    ///
    /// ```
    /// use faer::mat;
    /// let t = rotorvib_io::Triplets::from_dense(&mat![[1.0, 0.0], [0.0, 2.0]]);
    /// assert_eq!(t.entries, vec![(0, 0, 1.0), (1, 1, 2.0)]);
    /// ```
    pub fn from_dense(m: &Mat<T>) -> Self {
        let mut entries = Vec::new();
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                let v = m[(i, j)];
                if !v.is_zero() {
                    entries.push((i, j, v));
                }
            }
        }
        Self {
            nrows: m.nrows(),
            ncols: m.ncols(),
            entries,
        }
    }

    /// The dense matrix, duplicated positions summed.
    pub fn to_dense(&self) -> Mat<T> {
        let mut m = Mat::from_fn(self.nrows, self.ncols, |_, _| T::zero());
        for &(i, j, v) in &self.entries {
            // Assign rather than add to a +0 so that a stored −0.0 stays −0.0 (0 + −0 = +0).
            if m[(i, j)].is_zero() {
                m[(i, j)] = v;
            } else {
                m[(i, j)] += v;
            }
        }
        m
    }

    /// The entries sorted by column, then row, with duplicated positions summed and exact
    /// zeros kept (a stored zero is information in a sparsity pattern).
    pub fn compressed(&self) -> Self {
        let mut entries = self.entries.clone();
        entries.sort_by_key(|&(i, j, _)| (j, i));
        let mut out: Vec<(usize, usize, T)> = Vec::with_capacity(entries.len());
        for (i, j, v) in entries {
            match out.last_mut() {
                Some(last) if last.0 == i && last.1 == j => last.2 += v,
                _ => out.push((i, j, v)),
            }
        }
        Self {
            nrows: self.nrows,
            ncols: self.ncols,
            entries: out,
        }
    }
}

impl Triplets<f64> {
    /// The matrix as faer's compressed sparse column type (duplicates summed).
    ///
    /// ```
    /// let t = rotorvib_io::Triplets { nrows: 2, ncols: 2, entries: vec![(0, 0, 1.0), (0, 0, 2.0)] };
    /// let s = t.to_faer();
    /// assert_eq!(s.to_dense()[(0, 0)], 3.0);
    /// ```
    pub fn to_faer(&self) -> faer::sparse::SparseColMat<usize, f64> {
        let trip: Vec<faer::sparse::Triplet<usize, usize, f64>> = self
            .entries
            .iter()
            .map(|&(i, j, v)| faer::sparse::Triplet::new(i, j, v))
            .collect();
        // Indices are checked on construction by every reader, so creation cannot fail
        // except on an index overflow of usize, which no file can produce.
        faer::sparse::SparseColMat::try_new_from_triplets(self.nrows, self.ncols, &trip)
            .expect("triplet indices are validated by the readers")
    }
}

/// A sparse matrix read from a file, real or complex.
#[derive(Debug, Clone, PartialEq)]
pub enum SparseMatrix {
    /// Real entries.
    Real(Triplets<f64>),
    /// Complex entries.
    Complex(Triplets<c64>),
}

impl SparseMatrix {
    /// Number of rows.
    pub fn nrows(&self) -> usize {
        match self {
            SparseMatrix::Real(t) => t.nrows,
            SparseMatrix::Complex(t) => t.nrows,
        }
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        match self {
            SparseMatrix::Real(t) => t.ncols,
            SparseMatrix::Complex(t) => t.ncols,
        }
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        match self {
            SparseMatrix::Real(t) => t.entries.len(),
            SparseMatrix::Complex(t) => t.entries.len(),
        }
    }

    /// The dense matrix, duplicated positions summed.
    pub fn to_dense(&self) -> Matrix {
        match self {
            SparseMatrix::Real(t) => Matrix::Real(t.to_dense()),
            SparseMatrix::Complex(t) => Matrix::Complex(t.to_dense()),
        }
    }

    /// The same matrix sorted by column then row, duplicates summed.
    pub fn compressed(&self) -> Self {
        match self {
            SparseMatrix::Real(t) => SparseMatrix::Real(t.compressed()),
            SparseMatrix::Complex(t) => SparseMatrix::Complex(t.compressed()),
        }
    }
}
