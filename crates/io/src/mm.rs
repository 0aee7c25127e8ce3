//! Matrix Market (`.mtx`) files: the NIST exchange format scipy, MATLAB and Julia read and write.
//!
//! A file is a banner `%%MatrixMarket matrix <format> <field> <symmetry>`, comment lines
//! starting with `%`, a size line (`m n` for `array`, `m n nnz` for `coordinate`) and the
//! entries: column-major values for `array`, `i j value` (1-based) for `coordinate`.
//! Symmetric, skew-symmetric and Hermitian files store the lower triangle only
//! (A = Aᵀ, A = −Aᵀ, A = Aᴴ); the readers expand it.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use faer::c64;

use crate::error::{IoError, Location, ParseErrorKind, Result};
use crate::matrix::{Matrix, SparseMatrix, Triplets, dense_checked};
use crate::text::{read_text, write_text};

/// Layout of the entries in a Matrix Market file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MmFormat {
    /// Every entry, column-major (dense).
    Array,
    /// `i j value` lines for the stored entries (sparse).
    Coordinate,
}

/// Number type of the entries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MmField {
    /// `f64` values.
    Real,
    /// Pairs `re im`.
    Complex,
    /// Integers, read into `f64` (exact up to 2⁵³).
    Integer,
    /// No value: every listed entry is 1 (coordinate only).
    Pattern,
}

/// Symmetry of the stored matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MmSymmetry {
    /// All entries stored.
    General,
    /// A = Aᵀ, lower triangle with the diagonal stored.
    Symmetric,
    /// A = −Aᵀ, strictly lower triangle stored (the diagonal is zero).
    SkewSymmetric,
    /// A = Aᴴ (complex only), lower triangle stored, real diagonal.
    Hermitian,
}

impl MmSymmetry {
    fn keyword(self) -> &'static str {
        match self {
            MmSymmetry::General => "general",
            MmSymmetry::Symmetric => "symmetric",
            MmSymmetry::SkewSymmetric => "skew-symmetric",
            MmSymmetry::Hermitian => "hermitian",
        }
    }
}

/// The banner and size line of a Matrix Market file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MmHeader {
    /// `array` or `coordinate`.
    pub format: MmFormat,
    /// Number type.
    pub field: MmField,
    /// Stored symmetry.
    pub symmetry: MmSymmetry,
    /// Rows.
    pub nrows: usize,
    /// Columns.
    pub ncols: usize,
    /// Number of entry lines the file declares (for `array`, implied by the size and symmetry).
    pub stored_entries: usize,
}

/// A parsed Matrix Market file: its header and its entries with the symmetry expanded.
#[derive(Debug, Clone, PartialEq)]
pub struct MatrixMarket {
    /// Banner and size.
    pub header: MmHeader,
    /// Entries, 0-based; for symmetric storage both triangles are present. Exact zeros of an
    /// `array` file (+0.0) are dropped; duplicated coordinate entries are kept, and mean a sum.
    pub data: SparseMatrix,
}

struct Lines<'a> {
    path: &'a Path,
    iter: std::iter::Enumerate<std::str::Lines<'a>>,
    last_line: usize,
}

impl<'a> Lines<'a> {
    /// The next line that is neither blank nor a `%` comment, with its 1-based number.
    fn next_data(&mut self) -> Option<(usize, &'a str)> {
        for (k, line) in self.iter.by_ref() {
            self.last_line = k + 1;
            let t = line.trim();
            if t.is_empty() || t.starts_with('%') {
                continue;
            }
            return Some((k + 1, t));
        }
        None
    }

    fn err(&self, line: usize, kind: ParseErrorKind) -> IoError {
        IoError::Parse {
            path: self.path.to_path_buf(),
            location: Location::Line(line),
            matrix: None,
            kind,
        }
    }
}

fn parse_index(
    field: &str,
    what: &'static str,
    max: usize,
) -> std::result::Result<usize, ParseErrorKind> {
    let v: i64 = field.parse().map_err(|_| ParseErrorKind::NotANumber {
        field: field.to_string(),
        what: "integer index",
    })?;
    if v < 1 || v as u64 > max as u64 {
        return Err(ParseErrorKind::IndexOutOfRange {
            what,
            index: v,
            max,
        });
    }
    Ok(v as usize - 1)
}

fn parse_size(field: &str) -> std::result::Result<usize, ParseErrorKind> {
    field
        .parse::<usize>()
        .map_err(|_| ParseErrorKind::NotANumber {
            field: field.to_string(),
            what: "non-negative integer size",
        })
}

/// Parses a real number, accepting Fortran's `D` exponent; NaN and infinities are errors.
pub(crate) fn parse_real(field: &str) -> std::result::Result<f64, ParseErrorKind> {
    let v = match field.parse::<f64>() {
        Ok(v) => v,
        Err(_) => field.replace(['d', 'D'], "e").parse::<f64>().map_err(|_| {
            ParseErrorKind::NotANumber {
                field: field.to_string(),
                what: "real number",
            }
        })?,
    };
    if !v.is_finite() {
        return Err(ParseErrorKind::NonFinite {
            field: field.to_string(),
        });
    }
    Ok(v)
}

fn parse_integer_value(field: &str) -> std::result::Result<f64, ParseErrorKind> {
    field
        .parse::<i64>()
        .map(|v| v as f64)
        .map_err(|_| ParseErrorKind::NotANumber {
            field: field.to_string(),
            what: "integer",
        })
}

fn parse_banner(
    line: &str,
) -> std::result::Result<(MmFormat, MmField, MmSymmetry), ParseErrorKind> {
    let bad = || ParseErrorKind::BadBanner {
        found: line.chars().take(120).collect(),
    };
    let words: Vec<String> = line
        .split_whitespace()
        .map(str::to_ascii_lowercase)
        .collect();
    if words.len() != 5 || words[0] != "%%matrixmarket" {
        return Err(bad());
    }
    if words[1] != "matrix" {
        return Err(ParseErrorKind::Unsupported {
            what: "object (only `matrix` is supported)",
            value: words[1].clone(),
        });
    }
    let format = match words[2].as_str() {
        "array" => MmFormat::Array,
        "coordinate" => MmFormat::Coordinate,
        other => {
            return Err(ParseErrorKind::Unsupported {
                what: "format",
                value: other.to_string(),
            });
        }
    };
    let field = match words[3].as_str() {
        "real" | "double" => MmField::Real,
        "complex" => MmField::Complex,
        "integer" => MmField::Integer,
        "pattern" => MmField::Pattern,
        other => {
            return Err(ParseErrorKind::Unsupported {
                what: "field",
                value: other.to_string(),
            });
        }
    };
    let symmetry = match words[4].as_str() {
        "general" => MmSymmetry::General,
        "symmetric" => MmSymmetry::Symmetric,
        "skew-symmetric" => MmSymmetry::SkewSymmetric,
        "hermitian" => MmSymmetry::Hermitian,
        other => {
            return Err(ParseErrorKind::Unsupported {
                what: "symmetry",
                value: other.to_string(),
            });
        }
    };
    if field == MmField::Pattern && format == MmFormat::Array {
        return Err(ParseErrorKind::InvalidHeader {
            reason: "the `pattern` field is only defined for `coordinate` files".into(),
        });
    }
    if symmetry == MmSymmetry::Hermitian && field != MmField::Complex {
        return Err(ParseErrorKind::InvalidHeader {
            reason: "`hermitian` requires the `complex` field".into(),
        });
    }
    if symmetry == MmSymmetry::SkewSymmetric && field == MmField::Pattern {
        return Err(ParseErrorKind::InvalidHeader {
            reason: "a `pattern` file cannot be `skew-symmetric`".into(),
        });
    }
    Ok((format, field, symmetry))
}

/// Parses the text of a Matrix Market file; `path` is used in error messages only.
///
/// Accepted: the banner on line 1 (keywords case-insensitive), `%` comments and blank lines
/// anywhere after it, any whitespace between fields, Fortran `D` exponents. Rejected, with the
/// 1-based line: a bad or unsupported banner, a malformed size line, a line with the wrong number
/// of fields, a non-numeric field, NaN or infinity, an index outside the size, an entry above the
/// diagonal of a symmetric, skew-symmetric or Hermitian file, a diagonal entry of a skew-symmetric
/// file, a non-real diagonal of a Hermitian one, a file that ends early and data after the declared
/// entries. Duplicated coordinate entries are accepted and summed, as scipy does.
///
/// # Errors
/// [`IoError::Parse`] with the line and the [`ParseErrorKind`].
///
/// ```
/// use std::path::Path;
/// let text = "%%MatrixMarket matrix coordinate real symmetric\n2 2 2\n1 1 4.0\n2 1 -1.5\n";
/// let mm = rotorvib_io::parse_matrix_market(text, Path::new("k.mtx")).unwrap();
/// let k = mm.data.to_dense().into_real().unwrap();
/// assert_eq!((k[(0, 1)], k[(1, 0)], k[(1, 1)]), (-1.5, -1.5, 0.0));
/// ```
pub fn parse_matrix_market(text: &str, path: &Path) -> Result<MatrixMarket> {
    let mut lines = Lines {
        path,
        iter: text.lines().enumerate(),
        last_line: 0,
    };
    let (format, field, symmetry) = match lines.iter.next() {
        None => return Err(lines.err(1, ParseErrorKind::Empty)),
        Some((_, first)) => {
            lines.last_line = 1;
            parse_banner(first.trim()).map_err(|k| lines.err(1, k))?
        }
    };
    let Some((size_line, size_text)) = lines.next_data() else {
        return Err(lines.err(
            lines.last_line + 1,
            ParseErrorKind::Truncated {
                what: "size lines",
                expected: 1,
                found: 0,
            },
        ));
    };
    let sizes: Vec<&str> = size_text.split_whitespace().collect();
    let expected_sizes = match format {
        MmFormat::Array => 2,
        MmFormat::Coordinate => 3,
    };
    if sizes.len() != expected_sizes {
        return Err(lines.err(
            size_line,
            ParseErrorKind::FieldCount {
                what: if format == MmFormat::Array {
                    "size line `rows columns`"
                } else {
                    "size line `rows columns entries`"
                },
                expected: expected_sizes,
                found: sizes.len(),
            },
        ));
    }
    let nrows = parse_size(sizes[0]).map_err(|k| lines.err(size_line, k))?;
    let ncols = parse_size(sizes[1]).map_err(|k| lines.err(size_line, k))?;
    if symmetry != MmSymmetry::General && nrows != ncols {
        return Err(lines.err(
            size_line,
            ParseErrorKind::NotSquare {
                symmetry: symmetry.keyword(),
                nrows,
                ncols,
            },
        ));
    }
    let stored = match format {
        MmFormat::Coordinate => parse_size(sizes[2]).map_err(|k| lines.err(size_line, k))?,
        MmFormat::Array => match symmetry {
            MmSymmetry::General => nrows.checked_mul(ncols).ok_or_else(|| {
                lines.err(
                    size_line,
                    ParseErrorKind::InvalidHeader {
                        reason: format!("size {nrows}×{ncols} overflows"),
                    },
                )
            })?,
            MmSymmetry::Symmetric | MmSymmetry::Hermitian => {
                nrows.saturating_mul(nrows.saturating_add(1)) / 2
            }
            MmSymmetry::SkewSymmetric => nrows.saturating_mul(nrows.saturating_sub(1)) / 2,
        },
    };
    let header = MmHeader {
        format,
        field,
        symmetry,
        nrows,
        ncols,
        stored_entries: stored,
    };

    let nvalue = match field {
        MmField::Complex => 2,
        MmField::Pattern => 0,
        MmField::Real | MmField::Integer => 1,
    };
    let nidx = if format == MmFormat::Coordinate { 2 } else { 0 };
    let expected_fields = nidx + nvalue;
    let field_desc: &'static str = match (format, field) {
        (MmFormat::Array, MmField::Complex) => "`re im`",
        (MmFormat::Array, _) => "one value",
        (MmFormat::Coordinate, MmField::Complex) => "`row column re im`",
        (MmFormat::Coordinate, MmField::Pattern) => "`row column`",
        (MmFormat::Coordinate, _) => "`row column value`",
    };

    // (row, col, re, im, line)
    // Capacity bounded by the text: a corrupt size line must not reserve gigabytes.
    let mut raw: Vec<(usize, usize, f64, f64)> = Vec::with_capacity(stored.min(text.len() / 4 + 1));
    // Position of the next array entry, column-major over the stored triangle.
    let (mut ai, mut aj) = (
        if symmetry == MmSymmetry::SkewSymmetric {
            1
        } else {
            0
        },
        0usize,
    );
    for k in 0..stored {
        let Some((ln, t)) = lines.next_data() else {
            return Err(lines.err(
                lines.last_line + 1,
                ParseErrorKind::Truncated {
                    what: "entries",
                    expected: stored,
                    found: k,
                },
            ));
        };
        // At most four fields are used; no allocation per entry (an exported A of n = 2000
        // states is four million lines).
        let mut fields = [""; 4];
        let mut found = 0usize;
        for f in t.split_whitespace() {
            if let Some(slot) = fields.get_mut(found) {
                *slot = f;
            }
            found += 1;
        }
        if found != expected_fields {
            return Err(lines.err(
                ln,
                ParseErrorKind::FieldCount {
                    what: field_desc,
                    expected: expected_fields,
                    found,
                },
            ));
        }
        let (i, j) = if format == MmFormat::Coordinate {
            let i = parse_index(fields[0], "row", nrows).map_err(|e| lines.err(ln, e))?;
            let j = parse_index(fields[1], "column", ncols).map_err(|e| lines.err(ln, e))?;
            (i, j)
        } else {
            let pos = (ai, aj);
            ai += 1;
            if ai >= nrows {
                aj += 1;
                ai = match symmetry {
                    MmSymmetry::General => 0,
                    MmSymmetry::Symmetric | MmSymmetry::Hermitian => aj,
                    MmSymmetry::SkewSymmetric => aj + 1,
                };
            }
            pos
        };
        let vf = &fields[nidx..];
        let (re, im) = match field {
            MmField::Real => (parse_real(vf[0]).map_err(|e| lines.err(ln, e))?, 0.0),
            MmField::Integer => (
                parse_integer_value(vf[0]).map_err(|e| lines.err(ln, e))?,
                0.0,
            ),
            MmField::Complex => (
                parse_real(vf[0]).map_err(|e| lines.err(ln, e))?,
                parse_real(vf[1]).map_err(|e| lines.err(ln, e))?,
            ),
            MmField::Pattern => (1.0, 0.0),
        };
        if symmetry != MmSymmetry::General {
            if j > i {
                return Err(lines.err(
                    ln,
                    ParseErrorKind::UpperTriangle {
                        row: i + 1,
                        col: j + 1,
                        symmetry: symmetry.keyword(),
                    },
                ));
            }
            if i == j && symmetry == MmSymmetry::SkewSymmetric {
                return Err(lines.err(ln, ParseErrorKind::SkewDiagonal { row: i + 1 }));
            }
            if i == j && symmetry == MmSymmetry::Hermitian && im != 0.0 {
                return Err(lines.err(
                    ln,
                    ParseErrorKind::HermitianDiagonal {
                        row: i + 1,
                        imag: im,
                    },
                ));
            }
        }
        raw.push((i, j, re, im));
    }
    if let Some((ln, _)) = lines.next_data() {
        return Err(lines.err(ln, ParseErrorKind::ExtraData { expected: stored }));
    }

    let keep_zeros = format == MmFormat::Coordinate;
    let data = if field == MmField::Complex {
        let mut t = Triplets::<c64>::new(nrows, ncols);
        for (i, j, re, im) in raw {
            if !keep_zeros && re.to_bits() == 0 && im.to_bits() == 0 {
                continue;
            }
            let v = c64::new(re, im);
            t.entries.push((i, j, v));
            if i != j {
                match symmetry {
                    MmSymmetry::General => {}
                    MmSymmetry::Symmetric => t.entries.push((j, i, v)),
                    MmSymmetry::SkewSymmetric => t.entries.push((j, i, -v)),
                    MmSymmetry::Hermitian => t.entries.push((j, i, v.conj())),
                }
            }
        }
        SparseMatrix::Complex(t)
    } else {
        let mut t = Triplets::<f64>::new(nrows, ncols);
        t.entries.reserve(raw.len());
        for (i, j, v, _) in raw {
            if !keep_zeros && v.to_bits() == 0 {
                continue;
            }
            t.entries.push((i, j, v));
            if i != j {
                match symmetry {
                    MmSymmetry::General => {}
                    MmSymmetry::Symmetric | MmSymmetry::Hermitian => t.entries.push((j, i, v)),
                    MmSymmetry::SkewSymmetric => t.entries.push((j, i, -v)),
                }
            }
        }
        SparseMatrix::Real(t)
    };
    Ok(MatrixMarket { header, data })
}

/// Reads a Matrix Market file (any format, field and symmetry) into a dense matrix.
///
/// `real`, `integer` and `pattern` files give [`Matrix::Real`], `complex` files
/// [`Matrix::Complex`]; symmetric storage is expanded; duplicated coordinate entries are summed.
/// See [`parse_matrix_market`] for what is accepted and rejected.
///
/// # Errors
/// [`IoError::Read`] if the file cannot be read, [`IoError::Parse`] (file and 1-based line)
/// if it is malformed, [`IoError::TooLargeForDense`] beyond [`crate::DENSE_LIMIT`] entries.
pub fn read_matrix_market(path: impl AsRef<Path>) -> Result<Matrix> {
    let path = path.as_ref();
    dense_checked(path, None, &read_matrix_market_full(path)?.data)
}

/// Reads a Matrix Market file into sparse triplets (for large stiffness and mass matrices that
/// should never be made dense). Symmetric storage is expanded; duplicates are kept (they mean a
/// sum; [`SparseMatrix::compressed`] adds them).
///
/// # Errors
/// As [`read_matrix_market`].
pub fn read_matrix_market_sparse(path: impl AsRef<Path>) -> Result<SparseMatrix> {
    Ok(read_matrix_market_full(path)?.data)
}

/// Reads a Matrix Market file with its header.
///
/// # Errors
/// As [`read_matrix_market`].
pub fn read_matrix_market_full(path: impl AsRef<Path>) -> Result<MatrixMarket> {
    let path = path.as_ref();
    let text = read_text(path)?;
    parse_matrix_market(&text, path)
}

/// Formats an `f64` with the shortest representation that reads back to the same bits.
fn fmt_f64(out: &mut String, v: f64) {
    // `{:e}` without a precision is Rust's shortest round-trip representation.
    let _ = write!(out, "{v:e}");
}

fn invalid(path: &Path, reason: String) -> IoError {
    IoError::InvalidInput {
        path: path.to_path_buf(),
        reason,
    }
}

fn check_finite_c(path: &Path, i: usize, j: usize, re: f64, im: f64) -> Result<()> {
    if re.is_finite() && im.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            path,
            format!("entry ({}, {}) is not finite", i + 1, j + 1),
        ))
    }
}

/// Whether `a` (at (i, j)) relates to `b` (at (j, i)) as the symmetry demands.
fn mirror_ok(sym: MmSymmetry, a: c64, b: c64) -> bool {
    match sym {
        MmSymmetry::General => true,
        MmSymmetry::Symmetric => a == b,
        MmSymmetry::SkewSymmetric => a == -b,
        MmSymmetry::Hermitian => a == b.conj(),
    }
}

fn check_symmetry_field(
    path: &Path,
    sym: MmSymmetry,
    complex: bool,
    nrows: usize,
    ncols: usize,
) -> Result<()> {
    if sym == MmSymmetry::Hermitian && !complex {
        return Err(invalid(
            path,
            "hermitian storage needs a complex matrix (write a real one as symmetric)".into(),
        ));
    }
    if sym != MmSymmetry::General && nrows != ncols {
        return Err(invalid(
            path,
            format!(
                "{} storage needs a square matrix, this one is {nrows}×{ncols}",
                sym.keyword()
            ),
        ));
    }
    Ok(())
}

/// Formats a dense matrix as a Matrix Market `array` file (the text [`write_matrix_market`] writes).
///
/// # Errors
/// As [`write_matrix_market`], except that no file is touched (`path` names it in messages).
pub fn format_matrix_market(m: &Matrix, symmetry: MmSymmetry, path: &Path) -> Result<String> {
    let (nrows, ncols) = (m.nrows(), m.ncols());
    let complex = matches!(m, Matrix::Complex(_));
    check_symmetry_field(path, symmetry, complex, nrows, ncols)?;
    let get = |i: usize, j: usize| -> c64 {
        match m {
            Matrix::Real(a) => c64::new(a[(i, j)], 0.0),
            Matrix::Complex(a) => a[(i, j)],
        }
    };
    let mut out = String::with_capacity(32 * nrows * ncols + 128);
    let _ = writeln!(
        out,
        "%%MatrixMarket matrix array {} {}",
        if complex { "complex" } else { "real" },
        symmetry.keyword()
    );
    out.push_str("% written by rotorvib-io\n");
    let _ = writeln!(out, "{nrows} {ncols}");
    for j in 0..ncols {
        let i0 = match symmetry {
            MmSymmetry::General => 0,
            MmSymmetry::Symmetric | MmSymmetry::Hermitian => j,
            MmSymmetry::SkewSymmetric => j + 1,
        };
        if symmetry != MmSymmetry::General {
            for i in 0..i0.min(nrows) {
                if !mirror_ok(symmetry, get(i, j), get(j, i)) {
                    return Err(invalid(
                        path,
                        format!(
                            "{} storage asked but entry ({}, {}) = {} does not match entry ({}, {}) = {}",
                            symmetry.keyword(),
                            i + 1,
                            j + 1,
                            get(i, j),
                            j + 1,
                            i + 1,
                            get(j, i)
                        ),
                    ));
                }
            }
            let d = get(j, j);
            let diag_bad = match symmetry {
                MmSymmetry::SkewSymmetric => d != c64::new(0.0, 0.0),
                MmSymmetry::Hermitian => d.im != 0.0,
                _ => false,
            };
            if diag_bad {
                return Err(invalid(
                    path,
                    format!(
                        "{} storage asked but diagonal entry ({}, {}) = {d}",
                        symmetry.keyword(),
                        j + 1,
                        j + 1
                    ),
                ));
            }
        }
        for i in i0..nrows {
            let v = get(i, j);
            check_finite_c(path, i, j, v.re, v.im)?;
            fmt_f64(&mut out, v.re);
            if complex {
                out.push(' ');
                fmt_f64(&mut out, v.im);
            }
            out.push('\n');
        }
    }
    Ok(out)
}

/// Writes a dense matrix as a Matrix Market `array` file with full `f64` precision (the shortest
/// decimal that reads back to the same bits), so that a write-then-read round trip is exact.
///
/// With a `symmetry` other than `General` only the lower triangle is written, after checking
/// that the matrix has that symmetry exactly (bit for bit).
///
/// # Errors
/// [`IoError::InvalidInput`] for a non-finite entry, a matrix that lacks the asked symmetry, a
/// non-square matrix with symmetric storage or Hermitian storage of a real matrix;
/// [`IoError::Write`] if the file cannot be written.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("m.mtx");
/// let m = faer::mat![[2.0, 0.1], [0.1, 3.0]];
/// rotorvib_io::write_matrix_market(&p, &rotorvib_io::Matrix::Real(m.clone()), rotorvib_io::MmSymmetry::Symmetric).unwrap();
/// assert_eq!(rotorvib_io::read_matrix_market(&p).unwrap(), rotorvib_io::Matrix::Real(m));
/// ```
pub fn write_matrix_market(path: impl AsRef<Path>, m: &Matrix, symmetry: MmSymmetry) -> Result<()> {
    let path = path.as_ref();
    let text = format_matrix_market(m, symmetry, path)?;
    write_text(path, &text)
}

/// Formats sparse triplets as a Matrix Market `coordinate` file (the text
/// [`write_matrix_market_sparse`] writes).
///
/// # Errors
/// As [`write_matrix_market_sparse`], except that no file is touched.
pub fn format_matrix_market_sparse(
    m: &SparseMatrix,
    symmetry: MmSymmetry,
    path: &Path,
) -> Result<String> {
    let (nrows, ncols) = (m.nrows(), m.ncols());
    let complex = matches!(m, SparseMatrix::Complex(_));
    check_symmetry_field(path, symmetry, complex, nrows, ncols)?;
    let entries: Vec<(usize, usize, c64)> = match m {
        SparseMatrix::Real(t) => t
            .entries
            .iter()
            .map(|&(i, j, v)| (i, j, c64::new(v, 0.0)))
            .collect(),
        SparseMatrix::Complex(t) => t.entries.clone(),
    };
    for &(i, j, v) in &entries {
        if i >= nrows || j >= ncols {
            return Err(invalid(
                path,
                format!(
                    "entry ({}, {}) lies outside the {nrows}×{ncols} matrix",
                    i + 1,
                    j + 1
                ),
            ));
        }
        check_finite_c(path, i, j, v.re, v.im)?;
    }
    let written: Vec<(usize, usize, c64)> = if symmetry == MmSymmetry::General {
        entries
    } else {
        // Sum duplicates first: symmetry is a property of the summed matrix.
        let mut sum: HashMap<(usize, usize), c64> = HashMap::with_capacity(entries.len());
        for &(i, j, v) in &entries {
            *sum.entry((i, j)).or_insert(c64::new(0.0, 0.0)) += v;
        }
        let zero = c64::new(0.0, 0.0);
        let mut lower = Vec::new();
        let mut keys: Vec<(usize, usize)> = sum.keys().copied().collect();
        keys.sort_by_key(|&(i, j)| (j, i));
        for (i, j) in keys {
            let v = sum[&(i, j)];
            let mirror = sum.get(&(j, i)).copied().unwrap_or(zero);
            if i != j && !mirror_ok(symmetry, v, mirror) {
                return Err(invalid(
                    path,
                    format!(
                        "{} storage asked but entry ({}, {}) = {v} does not match entry ({}, {}) = {mirror}",
                        symmetry.keyword(),
                        i + 1,
                        j + 1,
                        j + 1,
                        i + 1
                    ),
                ));
            }
            if i == j {
                let bad = match symmetry {
                    MmSymmetry::SkewSymmetric => v != zero,
                    MmSymmetry::Hermitian => v.im != 0.0,
                    _ => false,
                };
                if bad {
                    return Err(invalid(
                        path,
                        format!(
                            "{} storage asked but diagonal entry ({}, {}) = {v}",
                            symmetry.keyword(),
                            i + 1,
                            i + 1
                        ),
                    ));
                }
                if symmetry == MmSymmetry::SkewSymmetric {
                    continue;
                }
            }
            if i >= j {
                lower.push((i, j, v));
            }
        }
        lower
    };
    let mut out = String::with_capacity(48 * written.len() + 128);
    let _ = writeln!(
        out,
        "%%MatrixMarket matrix coordinate {} {}",
        if complex { "complex" } else { "real" },
        symmetry.keyword()
    );
    out.push_str("% written by rotorvib-io\n");
    let _ = writeln!(out, "{nrows} {ncols} {}", written.len());
    for (i, j, v) in written {
        let _ = write!(out, "{} {} ", i + 1, j + 1);
        fmt_f64(&mut out, v.re);
        if complex {
            out.push(' ');
            fmt_f64(&mut out, v.im);
        }
        out.push('\n');
    }
    Ok(out)
}

/// Writes sparse triplets as a Matrix Market `coordinate` file with full `f64` precision.
///
/// With `General` the entries are written as given (order and duplicates kept). With symmetric
/// storage, duplicates are summed, the summed matrix is checked to have the symmetry exactly and
/// its lower triangle is written sorted by column, then row.
///
/// # Errors
/// [`IoError::InvalidInput`] for an index outside the size, a non-finite entry, a matrix that
/// lacks the asked symmetry, a non-square matrix with symmetric storage or Hermitian storage of a
/// real matrix; [`IoError::Write`] if the file cannot be written.
pub fn write_matrix_market_sparse(
    path: impl AsRef<Path>,
    m: &SparseMatrix,
    symmetry: MmSymmetry,
) -> Result<()> {
    let path: PathBuf = path.as_ref().to_path_buf();
    let text = format_matrix_market_sparse(m, symmetry, &path)?;
    write_text(&path, &text)
}
