//! Where a matrix comes from: one type for every place that names a matrix file (a scenario's
//! plant and structure, the `cb` and `frf` commands), with the formats listed once.

use crate::error::{IoError, Result};
use crate::mat::MatValue;
use crate::matrix::{Matrix, SparseMatrix, Triplets};
use faer::sparse::SparseColMat;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A matrix file format rotorvib reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MatrixFormat {
    /// Matrix Market, one matrix per file.
    MatrixMarket,
    /// NASTRAN OUTPUT4, several named matrices per file.
    Op4,
    /// MATLAB Level 5 MAT-file, several named variables per file.
    Mat,
}

/// The description of one format: its file-name endings, whether a name must pick one matrix of
/// several, and how a reference to it is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MatrixFormatInfo {
    /// The format.
    pub format: MatrixFormat,
    /// What it is called.
    pub name: &'static str,
    /// File-name endings, lower case, with the dot.
    pub extensions: &'static [&'static str],
    /// Whether a file holds several matrices, so that a reference names one (`file:NAME`).
    pub named: bool,
    /// How a reference is written (`file.op4:NAME`).
    pub syntax: &'static str,
}

/// Every matrix format, in the order help texts list them.
pub const MATRIX_FORMATS: [MatrixFormatInfo; 3] = [
    MatrixFormatInfo {
        format: MatrixFormat::MatrixMarket,
        name: "Matrix Market",
        extensions: &[".mtx", ".mm"],
        named: false,
        syntax: "file.mtx",
    },
    MatrixFormatInfo {
        format: MatrixFormat::Op4,
        name: "NASTRAN OP4",
        extensions: &[".op4"],
        named: true,
        syntax: "file.op4:NAME",
    },
    MatrixFormatInfo {
        format: MatrixFormat::Mat,
        name: "MATLAB MAT-file",
        extensions: &[".mat"],
        named: true,
        syntax: "file.mat:NAME",
    },
];

impl MatrixFormat {
    /// Its entry in [`MATRIX_FORMATS`].
    pub fn info(self) -> &'static MatrixFormatInfo {
        MATRIX_FORMATS
            .iter()
            .find(|f| f.format == self)
            .expect("every format is listed")
    }

    /// The format a file name ends with, if any (case-insensitive).
    pub fn of_path(path: &str) -> Option<MatrixFormat> {
        let lower = path.to_ascii_lowercase();
        MATRIX_FORMATS
            .iter()
            .find(|f| f.extensions.iter().any(|e| lower.ends_with(e)))
            .map(|f| f.format)
    }
}

/// The accepted references, for help texts and error messages:
/// `file.mtx (Matrix Market), file.op4:NAME (NASTRAN OP4) or file.mat:NAME (MATLAB MAT-file)`.
pub fn matrix_source_help() -> String {
    let items: Vec<String> = MATRIX_FORMATS
        .iter()
        .map(|f| format!("{} ({})", f.syntax, f.name))
        .collect();
    match items.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => items.join(""),
    }
}

/// A reference to a matrix that cannot be used as written.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum MatrixSourceError {
    /// The file name has no known ending.
    #[error("'{spec}': unknown matrix format (expected {})", matrix_source_help())]
    UnknownFormat {
        /// The reference as written.
        spec: String,
    },
    /// A file of several matrices was named without the one to read.
    #[error("'{spec}': a {format} file holds several matrices: name one as '{spec}:NAME'")]
    NameNeeded {
        /// The reference as written.
        spec: String,
        /// The format's name.
        format: &'static str,
    },
}

/// A matrix reference: a file, its format and, for multi-matrix formats, the matrix's name.
///
/// ```
/// use rotorvib_io::{MatrixFormat, MatrixSource};
/// let s = MatrixSource::parse("model/k.op4:KAA").unwrap();
/// assert_eq!((s.format, s.name.as_deref()), (MatrixFormat::Op4, Some("KAA")));
/// assert!(MatrixSource::parse("k.op4").is_err());
/// assert!(MatrixSource::parse("k.txt").is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MatrixSource {
    /// The file, as written (relative paths are resolved by [`MatrixSource::resolve`]).
    pub path: PathBuf,
    /// Its format.
    pub format: MatrixFormat,
    /// The matrix in the file, for a format that holds several.
    pub name: Option<String>,
}

/// The file a matrix reference names (`k.op4:NAME` → `k.op4`); a reference that does not parse
/// as one names itself.
pub fn matrix_file(spec: &str) -> PathBuf {
    MatrixSource::parse(spec).map_or_else(|_| PathBuf::from(spec), |m| m.path)
}

impl MatrixSource {
    /// Parses `file.mtx`, `file.op4:NAME` or `file.mat:NAME` (the format from the ending,
    /// case-insensitive).
    ///
    /// # Errors
    /// [`MatrixSourceError::UnknownFormat`] for another ending;
    /// [`MatrixSourceError::NameNeeded`] for a multi-matrix file without `:NAME`.
    pub fn parse(spec: &str) -> std::result::Result<Self, MatrixSourceError> {
        if let Some((path, name)) = spec.rsplit_once(':')
            && let Some(format) = MatrixFormat::of_path(path)
            && format.info().named
            && !name.is_empty()
            && !name.contains(['/', '\\'])
        {
            return Ok(MatrixSource {
                path: PathBuf::from(path),
                format,
                name: Some(name.to_string()),
            });
        }
        match MatrixFormat::of_path(spec) {
            Some(format) if format.info().named => Err(MatrixSourceError::NameNeeded {
                spec: spec.to_string(),
                format: format.info().name,
            }),
            Some(format) => Ok(MatrixSource {
                path: PathBuf::from(spec),
                format,
                name: None,
            }),
            None => Err(MatrixSourceError::UnknownFormat {
                spec: spec.to_string(),
            }),
        }
    }

    /// The same reference with its path taken relative to `base`.
    pub fn resolve(mut self, base: &Path) -> Self {
        self.path = base.join(&self.path);
        self
    }

    /// Reads the matrix, dense.
    ///
    /// # Errors
    /// The reader's [`IoError`], naming the file and the line, record or entry.
    pub fn read(&self) -> Result<Matrix> {
        match (self.format, self.name.as_deref()) {
            (MatrixFormat::MatrixMarket, _) => crate::read_matrix_market(&self.path),
            (MatrixFormat::Op4, Some(n)) => crate::read_op4_matrix(&self.path, n),
            (MatrixFormat::Mat, Some(n)) => crate::read_mat_matrix(&self.path, n),
            (_, None) => unreachable!("parse requires a name for a multi-matrix format"),
        }
    }

    /// Reads a real matrix as sparse compressed columns (Matrix Market, OP4 or MAT-file).
    ///
    /// # Errors
    /// The reader's [`IoError`]; [`IoError::NotReal`] for complex values.
    pub fn read_sparse_real(&self) -> Result<SparseColMat<usize, f64>> {
        match (self.format, self.name.as_deref()) {
            (MatrixFormat::Mat, Some(n)) => {
                let vars = crate::read_mat(&self.path)?;
                let available: Vec<String> = vars.iter().map(|v| v.name.clone()).collect();
                let Some(v) = vars.into_iter().find(|v| v.name == n) else {
                    return Err(IoError::MatrixNotFound {
                        path: self.path.clone(),
                        name: n.to_string(),
                        available,
                    });
                };
                let t = match v.value {
                    MatValue::Sparse(SparseMatrix::Real(t)) => t,
                    MatValue::Dense(Matrix::Real(m)) => Triplets {
                        nrows: m.nrows(),
                        ncols: m.ncols(),
                        entries: (0..m.ncols())
                            .flat_map(|j| (0..m.nrows()).map(move |i| (i, j)))
                            .filter(|&(i, j)| m[(i, j)] != 0.0)
                            .map(|(i, j)| (i, j, m[(i, j)]))
                            .collect(),
                    },
                    _ => {
                        return Err(IoError::NotReal {
                            path: self.path.clone(),
                            matrix: Some(n.to_string()),
                        });
                    }
                };
                Ok(crate::csc_from_triplets(t))
            }
            (_, name) => crate::read_sparse_real(&self.path, name),
        }
    }
}
