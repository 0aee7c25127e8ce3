//! NASTRAN OUTPUT4 (`.op4`) files: the matrices NASTRAN's `OUTPUT4` module writes and `INPUTT4`
//! reads, ASCII or binary, dense or sparse.
//!
//! # The format (as NASTRAN and pyyeti write it)
//!
//! A file holds one or more matrices, each a header, its non-zero columns in order, and an
//! end-of-matrix column record.
//!
//! **Header** — `NCOL, NROW, NF, NTYPE, NAME`: columns, rows (negative for the *bigmat* sparse
//! form), the NASTRAN form (1 square, 2 rectangular, 6 symmetric, ...), the type (1 real single,
//! 2 real double, 3 complex single, 4 complex double) and an 8-character name. In ASCII files the
//! header is one line of four `I8` fields, the name in `A8` and the Fortran format of the values,
//! e.g. `1P,3E23.16`.
//!
//! **Column** — `ICOL, IROW, NW` followed by data. With `IROW > 0` (dense form) the data are the
//! values of rows `IROW..` of column `ICOL`. With `IROW = 0` (sparse form) the data are *strings*
//! of consecutive non-zero rows, each with a header: `IS = (L+1)·65536 + ROW` in one word
//! (non-bigmat, rows < 65536), or the two words `L+1, ROW` (bigmat), `L` being the string's length
//! in words. A word is 4 bytes: a double takes two words, a complex value two reals.
//! A column with `ICOL = NCOL + 1` ends the matrix.
//!
//! Binary files are Fortran unformatted sequential files: each header and column is one record
//! framed by 4-byte length markers. The byte order is detected from the first marker (24 for
//! 4-byte integers, 48 for 8-byte integers and words). In ASCII files `NW` of a dense column
//! counts real numbers, while `NW` of a sparse column and `L` of a string count words, as NASTRAN
//! writes them; values are fixed-width fields, `perline` to a line, `D` exponents accepted.

use std::path::Path;

use faer::c64;

use crate::error::{IoError, Location, ParseErrorKind, Result};
use crate::matrix::{Matrix, SparseMatrix, Triplets, dense_checked};
use crate::text::{read_bytes, write_bytes};

mod ascii;
mod binary;

use ascii::AsciiReader;
pub(crate) use ascii::parse_fortran_real;
#[cfg(test)]
use ascii::parse_value_format;
use binary::BinReader;

/// Value type of an OP4 matrix (the header's `NTYPE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op4Type {
    /// 1: real, single precision.
    RealSingle,
    /// 2: real, double precision.
    RealDouble,
    /// 3: complex, single precision.
    ComplexSingle,
    /// 4: complex, double precision.
    ComplexDouble,
}

impl Op4Type {
    /// The NASTRAN code (1–4).
    pub fn code(self) -> i32 {
        match self {
            Op4Type::RealSingle => 1,
            Op4Type::RealDouble => 2,
            Op4Type::ComplexSingle => 3,
            Op4Type::ComplexDouble => 4,
        }
    }

    fn from_code(code: i64) -> Option<Self> {
        match code {
            1 => Some(Op4Type::RealSingle),
            2 => Some(Op4Type::RealDouble),
            3 => Some(Op4Type::ComplexSingle),
            4 => Some(Op4Type::ComplexDouble),
            _ => None,
        }
    }

    /// Whether values are complex.
    pub fn is_complex(self) -> bool {
        matches!(self, Op4Type::ComplexSingle | Op4Type::ComplexDouble)
    }

    /// Whether values are double precision.
    pub fn is_double(self) -> bool {
        matches!(self, Op4Type::RealDouble | Op4Type::ComplexDouble)
    }
}

/// How the columns of a matrix are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op4Storage {
    /// Each non-zero column from its first to its last non-zero row.
    Dense,
    /// Strings of consecutive non-zero rows with one-word headers `(L+1)·65536 + row`
    /// (only for fewer than 65536 rows: a writer switches to `Bigmat` above that, as NASTRAN does).
    Sparse,
    /// Strings with two-word headers `L+1, row`; the header's row count is negative.
    Bigmat,
}

/// Byte order of a binary file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endian {
    /// Least significant byte first (x86, ARM Linux).
    Little,
    /// Most significant byte first (older Unix workstations).
    Big,
}

/// Precision of the values written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op4Precision {
    /// `f32` values (types 1 and 3): about 7 digits, not a lossless round trip.
    Single,
    /// `f64` values (types 2 and 4): a lossless round trip.
    Double,
}

/// Text or binary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op4Encoding {
    /// Formatted text: `1P,3E23.16` for doubles (17 significant digits, a lossless round trip),
    /// `1P,5E16.9` for singles.
    Ascii,
    /// Fortran unformatted records with 4-byte integers and markers, in the given byte order.
    Binary(Endian),
}

/// How [`write_op4`] writes its matrices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Op4WriteOptions {
    /// Text or binary (and byte order).
    pub encoding: Op4Encoding,
    /// Dense, sparse or bigmat columns.
    pub storage: Op4Storage,
    /// Single or double precision values.
    pub precision: Op4Precision,
}

/// One matrix of an OP4 file, with what its header says.
#[derive(Debug, Clone, PartialEq)]
pub struct Op4Matrix {
    /// The name, trimmed of blanks, as in the file (NASTRAN writes upper case).
    pub name: String,
    /// The NASTRAN form code (1 square, 2 rectangular, 3 diagonal, 4 lower, 5 upper, 6 symmetric,
    /// 8 identity, ...). Reported, not applied: the stored columns are the matrix.
    pub form: i32,
    /// Value type.
    pub mtype: Op4Type,
    /// Storage of the first stored column (`Dense` for a matrix without stored columns, unless
    /// its header marks it bigmat).
    pub storage: Op4Storage,
    /// The non-zero entries, column by column (+0.0 values in the file are not kept; −0.0 is).
    pub data: SparseMatrix,
}

// ---------------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------------

/// Reads every matrix of an OP4 file (ASCII or binary, detected from the first bytes), with its
/// header information and its entries as triplets.
///
/// # Errors
/// [`IoError::Read`] if the file cannot be read; [`IoError::Parse`] naming the file, the line
/// (ASCII) or record and byte offset (binary), and the matrix, for: an unknown type code, a
/// negative or zero-size header field that cannot be, a non-numeric or non-finite value, a column
/// index outside `1..=NCOL+1`, rows outside `1..=NROW`, string lengths that do not add up to the
/// column's word count, differing record markers and a truncated file.
pub fn read_op4_full(path: impl AsRef<Path>) -> Result<Vec<Op4Matrix>> {
    let path = path.as_ref();
    let bytes = read_bytes(path)?;
    parse_op4(&bytes, path)
}

/// Parses OP4 content held in memory; `path` is used in messages only.
///
/// # Errors
/// As [`read_op4_full`].
pub fn parse_op4(bytes: &[u8], path: &Path) -> Result<Vec<Op4Matrix>> {
    if bytes.is_empty() {
        return Err(IoError::Parse {
            path: path.to_path_buf(),
            location: Location::Line(1),
            matrix: None,
            kind: ParseErrorKind::Empty,
        });
    }
    if bytes.len() >= 4 {
        let m = [bytes[0], bytes[1], bytes[2], bytes[3]];
        for (endian, v) in [
            (Endian::Little, i32::from_le_bytes(m)),
            (Endian::Big, i32::from_be_bytes(m)),
        ] {
            if v == 24 || v == 48 {
                let word = if v == 24 { 4 } else { 8 };
                return BinReader {
                    path,
                    buf: bytes,
                    pos: 0,
                    record: 0,
                    endian,
                    word,
                }
                .read_all();
            }
        }
    }
    let text = String::from_utf8_lossy(bytes);
    AsciiReader {
        path,
        lines: text.lines().collect(),
        next: 0,
        name: None,
    }
    .read_all()
}

/// Reads every matrix of an OP4 file into dense matrices, in file order, with their names.
///
/// # Errors
/// As [`read_op4_full`], plus [`IoError::TooLargeForDense`] for a matrix beyond
/// [`crate::DENSE_LIMIT`] entries.
///
/// ```
/// use rotorvib_io::*;
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("km.op4");
/// let k = Matrix::Real(faer::mat![[2.0, -1.0], [-1.0, 2.0]]);
/// let opts = Op4WriteOptions { encoding: Op4Encoding::Ascii, storage: Op4Storage::Dense, precision: Op4Precision::Double };
/// write_op4(&p, &[("KAA", &k)], opts).unwrap();
/// let all = read_op4(&p).unwrap();
/// assert_eq!(all, vec![("KAA".to_string(), k)]);
/// ```
pub fn read_op4(path: impl AsRef<Path>) -> Result<Vec<(String, Matrix)>> {
    let path = path.as_ref();
    read_op4_full(path)?
        .into_iter()
        .map(|m| Ok((m.name.clone(), dense_checked(path, Some(&m.name), &m.data)?)))
        .collect()
}

fn find<'a>(path: &Path, all: &'a [Op4Matrix], name: &str) -> Result<&'a Op4Matrix> {
    all.iter()
        .find(|m| m.name.eq_ignore_ascii_case(name.trim()))
        .ok_or_else(|| IoError::MatrixNotFound {
            path: path.to_path_buf(),
            name: name.to_string(),
            available: all.iter().map(|m| m.name.clone()).collect(),
        })
}

/// Reads one matrix of an OP4 file, found by name (case-insensitive, as NASTRAN names are upper
/// case and pyyeti lower-cases them); the first one if the name repeats.
///
/// # Errors
/// As [`read_op4_full`] (the whole file is validated), plus [`IoError::MatrixNotFound`] listing
/// the names present.
pub fn read_op4_matrix(path: impl AsRef<Path>, name: &str) -> Result<Matrix> {
    let path = path.as_ref();
    let all = read_op4_full(path)?;
    let m = find(path, &all, name)?;
    dense_checked(path, Some(&m.name), &m.data)
}

/// Reads one matrix of an OP4 file as sparse triplets (for large K and M).
///
/// # Errors
/// As [`read_op4_matrix`].
pub fn read_op4_matrix_sparse(path: impl AsRef<Path>, name: &str) -> Result<SparseMatrix> {
    let path = path.as_ref();
    let all = read_op4_full(path)?;
    Ok(find(path, &all, name)?.data.clone())
}

/// Collects values column by column into real or complex triplets.
enum Sink {
    Real(Triplets<f64>),
    Complex(Triplets<c64>),
}

impl Sink {
    fn new(mtype: Op4Type, nrows: usize, ncols: usize) -> Self {
        if mtype.is_complex() {
            Sink::Complex(Triplets::new(nrows, ncols))
        } else {
            Sink::Real(Triplets::new(nrows, ncols))
        }
    }

    /// Stores a run of values starting at 0-based `row0` of `col`; `vals` holds reals, or
    /// (re, im) pairs for complex types.
    fn push(&mut self, row0: usize, col: usize, vals: &[f64]) {
        match self {
            Sink::Real(t) => {
                for (k, &v) in vals.iter().enumerate() {
                    if v.to_bits() != 0 {
                        t.entries.push((row0 + k, col, v));
                    }
                }
            }
            Sink::Complex(t) => {
                for (k, p) in vals.chunks_exact(2).enumerate() {
                    if p[0].to_bits() != 0 || p[1].to_bits() != 0 {
                        t.entries.push((row0 + k, col, c64::new(p[0], p[1])));
                    }
                }
            }
        }
    }

    fn finish(self) -> SparseMatrix {
        match self {
            Sink::Real(t) => SparseMatrix::Real(t),
            Sink::Complex(t) => SparseMatrix::Complex(t),
        }
    }
}

/// The header fields common to both encodings, validated.
struct Header {
    ncols: usize,
    nrows: usize,
    bigmat_header: bool,
    form: i32,
    mtype: Op4Type,
}

fn check_header(
    ncols: i64,
    nrows: i64,
    form: i64,
    mtype: i64,
) -> std::result::Result<Header, ParseErrorKind> {
    if ncols < 0 {
        return Err(ParseErrorKind::OutOfRange {
            what: "column count",
            value: ncols,
            allowed: "≥ 0",
        });
    }
    let mtype_t = Op4Type::from_code(mtype).ok_or(ParseErrorKind::OutOfRange {
        what: "matrix type",
        value: mtype,
        allowed: "1 real single, 2 real double, 3 complex single, 4 complex double",
    })?;
    let form = i32::try_from(form).map_err(|_| ParseErrorKind::OutOfRange {
        what: "form",
        value: form,
        allowed: "a 32-bit integer",
    })?;
    Ok(Header {
        ncols: ncols as usize,
        nrows: nrows.unsigned_abs() as usize,
        bigmat_header: nrows < 0,
        form,
        mtype: mtype_t,
    })
}

/// Checks a column header's index; `Ok(true)` for the end-of-matrix column.
fn check_col(icol: i64, ncols: usize) -> std::result::Result<bool, ParseErrorKind> {
    if icol < 1 || icol as u64 > ncols as u64 + 1 {
        return Err(ParseErrorKind::IndexOutOfRange {
            what: "column",
            index: icol,
            max: ncols + 1,
        });
    }
    Ok(icol as u64 == ncols as u64 + 1)
}

/// Checks that a run of `nvals` values starting at 1-based `row` fits in `nrows`.
fn check_rows(row: i64, nvals: usize, nrows: usize) -> std::result::Result<usize, ParseErrorKind> {
    if row < 1 || row as u64 > nrows as u64 {
        return Err(ParseErrorKind::IndexOutOfRange {
            what: "row",
            index: row,
            max: nrows,
        });
    }
    let last = row as u64 - 1 + nvals as u64;
    if last > nrows as u64 {
        return Err(ParseErrorKind::IndexOutOfRange {
            what: "row",
            index: last as i64,
            max: nrows,
        });
    }
    Ok(row as usize - 1)
}

/// Number of real numbers in `words` words, checked.
fn words_to_reals(
    words: i64,
    wpr: usize,
    complex: bool,
) -> std::result::Result<usize, ParseErrorKind> {
    if words < 0 || !(words as u64).is_multiple_of(wpr as u64) {
        return Err(ParseErrorKind::Inconsistent {
            reason: format!("{words} words is not a whole number of values ({wpr} words per real)"),
        });
    }
    let n = words as usize / wpr;
    if complex && !n.is_multiple_of(2) {
        return Err(ParseErrorKind::Inconsistent {
            reason: format!("{n} reals cannot form complex (re, im) pairs"),
        });
    }
    Ok(n)
}

/// Columns must come in increasing order: a repeated or backward column would silently add.
fn check_col_order(icol: i64, last: &mut i64) -> std::result::Result<(), ParseErrorKind> {
    if icol <= *last {
        return Err(ParseErrorKind::Inconsistent {
            reason: format!("column {icol} comes after column {last}: columns must increase"),
        });
    }
    *last = icol;
    Ok(())
}

/// Strings of a column must come in increasing, non-overlapping row order.
fn check_string_order(
    row0: usize,
    next_row: &mut usize,
    nvals: usize,
) -> std::result::Result<(), ParseErrorKind> {
    if row0 < *next_row {
        return Err(ParseErrorKind::Inconsistent {
            reason: format!(
                "a string starting at row {} overlaps or precedes the previous one, which ended at row {}",
                row0 + 1,
                *next_row
            ),
        });
    }
    *next_row = row0 + nvals;
    Ok(())
}

fn storage_of(bigmat_header: bool, nrows: usize) -> Op4Storage {
    if bigmat_header || nrows >= 65536 {
        Op4Storage::Bigmat
    } else {
        Op4Storage::Sparse
    }
}

// ---------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------

/// A stored entry of a column being written: row, re, im.
type Entry = (usize, f64, f64);

/// A matrix prepared for writing: its non-zero entries column by column, sorted by row.
struct Columns {
    nrows: usize,
    ncols: usize,
    complex: bool,
    cols: Vec<Vec<(usize, f64, f64)>>,
    symmetric: bool,
}

impl Columns {
    fn from_dense(m: &Matrix) -> Self {
        let (nrows, ncols) = (m.nrows(), m.ncols());
        let mut cols = vec![Vec::new(); ncols];
        let get = |i: usize, j: usize| match m {
            Matrix::Real(a) => (a[(i, j)], 0.0),
            Matrix::Complex(a) => (a[(i, j)].re, a[(i, j)].im),
        };
        let mut symmetric = nrows == ncols;
        for j in 0..ncols {
            for i in 0..nrows {
                let (re, im) = get(i, j);
                if re.to_bits() != 0 || im.to_bits() != 0 {
                    cols[j].push((i, re, im));
                }
                if symmetric && i > j && get(i, j) != get(j, i) {
                    symmetric = false;
                }
            }
        }
        Self {
            nrows,
            ncols,
            complex: matches!(m, Matrix::Complex(_)),
            cols,
            symmetric,
        }
    }

    fn from_sparse(m: &SparseMatrix) -> std::result::Result<Self, String> {
        let c = m.compressed();
        let entries: Vec<(usize, usize, f64, f64)> = match &c {
            SparseMatrix::Real(t) => t.entries.iter().map(|&(i, j, v)| (i, j, v, 0.0)).collect(),
            SparseMatrix::Complex(t) => t
                .entries
                .iter()
                .map(|&(i, j, v)| (i, j, v.re, v.im))
                .collect(),
        };
        let (nrows, ncols) = (m.nrows(), m.ncols());
        let mut cols = vec![Vec::new(); ncols];
        let mut map = std::collections::HashMap::new();
        for &(i, j, re, im) in &entries {
            if i >= nrows || j >= ncols {
                return Err(format!(
                    "entry ({}, {}) lies outside the {nrows}×{ncols} matrix",
                    i + 1,
                    j + 1
                ));
            }
            if re.to_bits() != 0 || im.to_bits() != 0 {
                cols[j].push((i, re, im));
                map.insert((i, j), (re, im));
            }
        }
        let symmetric =
            nrows == ncols && map.iter().all(|(&(i, j), v)| map.get(&(j, i)) == Some(v));
        Ok(Self {
            nrows,
            ncols,
            complex: matches!(m, SparseMatrix::Complex(_)),
            cols,
            symmetric,
        })
    }

    fn check_finite(&self) -> std::result::Result<(), String> {
        for (j, col) in self.cols.iter().enumerate() {
            for &(i, re, im) in col {
                if !re.is_finite() || !im.is_finite() {
                    return Err(format!("entry ({}, {}) is not finite", i + 1, j + 1));
                }
            }
        }
        Ok(())
    }

    fn form(&self) -> i32 {
        if self.nrows == self.ncols {
            if self.symmetric { 6 } else { 1 }
        } else {
            2
        }
    }

    /// The reals of a column's `entries` over rows `r0..=r1` (zeros filled), interleaved re, im if complex.
    fn reals(&self, entries: &[Entry], r0: usize, r1: usize) -> Vec<f64> {
        let per = if self.complex { 2 } else { 1 };
        let mut v = vec![0.0; (r1 - r0 + 1) * per];
        for &(i, re, im) in entries {
            if i >= r0 && i <= r1 {
                v[(i - r0) * per] = re;
                if self.complex {
                    v[(i - r0) * per + 1] = im;
                }
            }
        }
        v
    }

    /// Runs of consecutive rows of a column: `(first_row, last_row, slice)`, each at most
    /// `max_vals` values long.
    fn runs(col: &[Entry], max_vals: usize) -> Vec<(usize, usize, &[Entry])> {
        let mut out = Vec::new();
        let mut start = 0;
        while start < col.len() {
            let mut end = start + 1;
            while end < col.len() && col[end].0 == col[end - 1].0 + 1 && end - start < max_vals {
                end += 1;
            }
            out.push((col[start].0, col[end - 1].0, &col[start..end]));
            start = end;
        }
        out
    }
}

fn check_name(name: &str) -> std::result::Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= 8
        && name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(format!(
            "matrix name `{name}` is not a NASTRAN name (1 to 8 ASCII letters, digits or `_`, starting with a letter)"
        ))
    }
}

/// Formats a real in Fortran `Ew.d` with `1P` scaling (one digit before the point) and `d`
/// digits after it, right-aligned in `w` characters. The exponent has two digits, or three
/// where needed; when a three-digit exponent and its `E` do not fit, the `E` is dropped, as
/// Fortran does (`-1.0000000000000000-300`).
pub(crate) fn fortran_e(v: f64, d: usize, w: usize) -> String {
    let s = format!("{v:.d$e}");
    let (mant, exp) = s.split_once('e').expect("`{:e}` output has an exponent");
    let exp: i32 = exp.parse().expect("`{:e}` exponent is an integer");
    let sign = if exp < 0 { '-' } else { '+' };
    let mut body = if exp.abs() < 100 {
        format!("{mant}E{sign}{:02}", exp.abs())
    } else {
        format!("{mant}E{sign}{:03}", exp.abs())
    };
    if body.len() > w && exp.abs() >= 100 {
        body = format!("{mant}{sign}{:03}", exp.abs());
    }
    format!("{body:>w$}")
}

struct Layout {
    /// Real numbers per line, characters per real, digits after the point.
    perline: usize,
    numlen: usize,
    digits: usize,
    /// Words per real number.
    wpr: usize,
}

fn layout(p: Op4Precision) -> Layout {
    match p {
        Op4Precision::Double => Layout {
            perline: 3,
            numlen: 23,
            digits: 16,
            wpr: 2,
        },
        Op4Precision::Single => Layout {
            perline: 5,
            numlen: 16,
            digits: 9,
            wpr: 1,
        },
    }
}

fn push_values(out: &mut String, vals: &[f64], lay: &Layout, single: bool) {
    for line in vals.chunks(lay.perline) {
        for &v in line {
            let v = if single { v as f32 as f64 } else { v };
            out.push_str(&fortran_e(v, lay.digits, lay.numlen));
        }
        out.push('\n');
    }
}

/// Longest string of values a non-bigmat header can describe: `(L+1)·65536 + row` must fit in
/// a signed 32-bit word, so `L ≤ 32766` words.
fn max_string_vals(storage: Op4Storage, words_per_value: usize) -> usize {
    match storage {
        Op4Storage::Sparse => 32766 / words_per_value,
        _ => (i32::MAX as usize / 4) / words_per_value,
    }
}

fn effective_storage(s: Op4Storage, nrows: usize) -> Op4Storage {
    if s == Op4Storage::Sparse && nrows >= 65536 {
        Op4Storage::Bigmat
    } else {
        s
    }
}

fn type_code(complex: bool, p: Op4Precision) -> i32 {
    match (complex, p) {
        (false, Op4Precision::Single) => 1,
        (false, Op4Precision::Double) => 2,
        (true, Op4Precision::Single) => 3,
        (true, Op4Precision::Double) => 4,
    }
}

fn dim_i32(n: usize, what: &str) -> std::result::Result<i32, String> {
    i32::try_from(n)
        .map_err(|_| format!("{what} {n} exceeds what an OP4 file with 32-bit integers can hold"))
}

fn ascii_matrix(
    out: &mut String,
    name: &str,
    c: &Columns,
    opts: &Op4WriteOptions,
) -> std::result::Result<(), String> {
    let lay = layout(opts.precision);
    let single = opts.precision == Op4Precision::Single;
    let storage = effective_storage(opts.storage, c.nrows);
    let nrows = dim_i32(c.nrows, "row count")?;
    let ncols = dim_i32(c.ncols, "column count")?;
    let rows_field = if storage == Op4Storage::Bigmat {
        -nrows
    } else {
        nrows
    };
    out.push_str(&format!(
        "{:8}{:8}{:8}{:8}{:<8}1P,{}E{}.{}\n",
        ncols,
        rows_field,
        c.form(),
        type_code(c.complex, opts.precision),
        name,
        lay.perline,
        lay.numlen,
        lay.digits
    ));
    let per = if c.complex { 2 } else { 1 };
    for (j, col) in c.cols.iter().enumerate() {
        if col.is_empty() {
            continue;
        }
        match storage {
            Op4Storage::Dense => {
                let (r0, r1) = (col[0].0, col[col.len() - 1].0);
                let vals = c.reals(col, r0, r1);
                out.push_str(&format!("{:8}{:8}{:8}\n", j + 1, r0 + 1, vals.len()));
                push_values(out, &vals, &lay, single);
            }
            Op4Storage::Sparse | Op4Storage::Bigmat => {
                let runs = Columns::runs(col, max_string_vals(storage, per * lay.wpr));
                let hw = if storage == Op4Storage::Bigmat { 2 } else { 1 };
                let nw: usize = runs
                    .iter()
                    .map(|&(a, b, _)| hw + (b - a + 1) * per * lay.wpr)
                    .sum();
                let nw = dim_i32(nw, "column word count")?;
                out.push_str(&format!("{:8}{:8}{:8}\n", j + 1, 0, nw));
                for (a, b, s) in runs {
                    let l = (b - a + 1) * per * lay.wpr;
                    if storage == Op4Storage::Bigmat {
                        out.push_str(&format!("{:8}{:8}\n", l + 1, a + 1));
                    } else {
                        out.push_str(&format!("{:12}\n", ((l + 1) << 16) + a + 1));
                    }
                    push_values(out, &c.reals(s, a, b), &lay, single);
                }
            }
        }
    }
    out.push_str(&format!("{:8}{:8}{:8}\n", c.ncols + 1, 1, 1));
    push_values(out, &[std::f64::consts::SQRT_2], &lay, single);
    Ok(())
}

struct BinWriter {
    buf: Vec<u8>,
    endian: Endian,
}

impl BinWriter {
    fn i32(&mut self, v: i32) {
        self.buf.extend_from_slice(&match self.endian {
            Endian::Little => v.to_le_bytes(),
            Endian::Big => v.to_be_bytes(),
        });
    }
    fn real(&mut self, v: f64, single: bool) {
        if single {
            let v = v as f32;
            self.buf.extend_from_slice(&match self.endian {
                Endian::Little => v.to_le_bytes(),
                Endian::Big => v.to_be_bytes(),
            });
        } else {
            self.buf.extend_from_slice(&match self.endian {
                Endian::Little => v.to_le_bytes(),
                Endian::Big => v.to_be_bytes(),
            });
        }
    }
}

fn binary_matrix(
    w: &mut BinWriter,
    name: &str,
    c: &Columns,
    opts: &Op4WriteOptions,
) -> std::result::Result<(), String> {
    let single = opts.precision == Op4Precision::Single;
    let wpr = layout(opts.precision).wpr;
    let storage = effective_storage(opts.storage, c.nrows);
    let nrows = dim_i32(c.nrows, "row count")?;
    let ncols = dim_i32(c.ncols, "column count")?;
    w.i32(24);
    w.i32(ncols);
    w.i32(if storage == Op4Storage::Bigmat {
        -nrows
    } else {
        nrows
    });
    w.i32(c.form());
    w.i32(type_code(c.complex, opts.precision));
    w.buf.extend_from_slice(format!("{name:<8}").as_bytes());
    w.i32(24);
    let per = if c.complex { 2 } else { 1 };
    for (j, col) in c.cols.iter().enumerate() {
        if col.is_empty() {
            continue;
        }
        match storage {
            Op4Storage::Dense => {
                let (r0, r1) = (col[0].0, col[col.len() - 1].0);
                let vals = c.reals(col, r0, r1);
                let nw = dim_i32(vals.len() * wpr, "column word count")?;
                let reclen = dim_i32(12 + 4 * vals.len() * wpr, "record length")?;
                w.i32(reclen);
                w.i32(j as i32 + 1);
                w.i32(r0 as i32 + 1);
                w.i32(nw);
                for v in vals {
                    w.real(v, single);
                }
                w.i32(reclen);
            }
            Op4Storage::Sparse | Op4Storage::Bigmat => {
                let runs = Columns::runs(col, max_string_vals(storage, per * wpr));
                let hw = if storage == Op4Storage::Bigmat { 2 } else { 1 };
                let nw: usize = runs
                    .iter()
                    .map(|&(a, b, _)| hw + (b - a + 1) * per * wpr)
                    .sum();
                let reclen = dim_i32(12 + 4 * nw, "record length")?;
                w.i32(reclen);
                w.i32(j as i32 + 1);
                w.i32(0);
                w.i32(nw as i32);
                for (a, b, s) in runs {
                    let l = (b - a + 1) * per * wpr;
                    if storage == Op4Storage::Bigmat {
                        w.i32(l as i32 + 1);
                        w.i32(a as i32 + 1);
                    } else {
                        w.i32((((l + 1) << 16) + a + 1) as i32);
                    }
                    for v in c.reals(s, a, b) {
                        w.real(v, single);
                    }
                }
                w.i32(reclen);
            }
        }
    }
    let reclen = 12 + 4 * wpr as i32;
    w.i32(reclen);
    w.i32(ncols + 1);
    w.i32(1);
    w.i32(wpr as i32);
    w.real(std::f64::consts::SQRT_2, single);
    w.i32(reclen);
    Ok(())
}

fn write_columns(path: &Path, items: &[(&str, Columns)], opts: Op4WriteOptions) -> Result<()> {
    let invalid = |name: &str, reason: String| IoError::InvalidInput {
        path: path.to_path_buf(),
        reason: format!("matrix `{name}`: {reason}"),
    };
    for (name, c) in items {
        check_name(name).map_err(|r| invalid(name, r))?;
        c.check_finite().map_err(|r| invalid(name, r))?;
    }
    let bytes = match opts.encoding {
        Op4Encoding::Ascii => {
            let mut out = String::new();
            for (name, c) in items {
                ascii_matrix(&mut out, name, c, &opts).map_err(|r| invalid(name, r))?;
            }
            out.into_bytes()
        }
        Op4Encoding::Binary(endian) => {
            let mut w = BinWriter {
                buf: Vec::new(),
                endian,
            };
            for (name, c) in items {
                binary_matrix(&mut w, name, c, &opts).map_err(|r| invalid(name, r))?;
            }
            w.buf
        }
    };
    write_bytes(path, &bytes)
}

/// Writes dense matrices to an OP4 file, in order, each under its name.
///
/// The form code is derived: 6 for a square matrix equal to its transpose, 1 for other square
/// matrices, 2 for rectangular ones. Columns without non-zero entries are not stored (as NASTRAN
/// does); a dense column runs from its first to its last non-zero row. Sparse strings are split
/// where a non-bigmat header could not describe them, and `Sparse` becomes `Bigmat` for 65536
/// rows or more. Double precision values round-trip bit for bit in both encodings.
///
/// # Errors
/// [`IoError::InvalidInput`] for a name that is not a NASTRAN name (1–8 letters, digits or `_`,
/// starting with a letter), a non-finite entry or a dimension beyond 32-bit integers;
/// [`IoError::Write`] if the file cannot be written.
pub fn write_op4(
    path: impl AsRef<Path>,
    matrices: &[(&str, &Matrix)],
    opts: Op4WriteOptions,
) -> Result<()> {
    let items: Vec<(&str, Columns)> = matrices
        .iter()
        .map(|&(n, m)| (n, Columns::from_dense(m)))
        .collect();
    write_columns(path.as_ref(), &items, opts)
}

/// Writes sparse matrices to an OP4 file (duplicated triplets are summed first; exact zeros are
/// not stored). See [`write_op4`].
///
/// # Errors
/// As [`write_op4`], plus [`IoError::InvalidInput`] for a triplet outside the matrix.
pub fn write_op4_sparse(
    path: impl AsRef<Path>,
    matrices: &[(&str, &SparseMatrix)],
    opts: Op4WriteOptions,
) -> Result<()> {
    let path = path.as_ref();
    let mut items = Vec::with_capacity(matrices.len());
    for &(n, m) in matrices {
        let c = Columns::from_sparse(m).map_err(|r| IoError::InvalidInput {
            path: path.to_path_buf(),
            reason: format!("matrix `{n}`: {r}"),
        })?;
        items.push((n, c));
    }
    write_columns(path, &items, opts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fortran_e_matches_fortran_layout() {
        assert_eq!(fortran_e(1.0, 16, 23), " 1.0000000000000000E+00");
        assert_eq!(fortran_e(-0.5, 16, 23), "-5.0000000000000000E-01");
        assert_eq!(fortran_e(1.0e-300, 16, 23), "1.0000000000000000E-300");
        assert_eq!(fortran_e(-1.0e-300, 16, 23), "-1.0000000000000000-300");
        assert_eq!(fortran_e(-1.0e-300, 12, 20), "-1.000000000000E-300");
        assert_eq!(fortran_e(1.5, 9, 16), " 1.500000000E+00");
        for v in [
            1.0e-300,
            -1.0e-300,
            -2.5e250,
            0.1,
            std::f64::consts::PI,
            f64::MIN_POSITIVE,
            5e-324,
        ] {
            assert_eq!(
                parse_fortran_real(&fortran_e(v, 16, 23)).unwrap().to_bits(),
                v.to_bits()
            );
        }
    }

    #[test]
    fn value_format_parses() {
        assert_eq!(parse_value_format("1P,3E23.16").unwrap(), Some((3, 23)));
        assert_eq!(parse_value_format(" 5E16.9 ").unwrap(), Some((5, 16)));
        assert_eq!(parse_value_format("1P,3D25.17").unwrap(), Some((3, 25)));
        assert_eq!(parse_value_format("").unwrap(), None);
        assert!(parse_value_format("junk").is_err());
        // Field widths whose positions would overflow are refused, not parsed.
        assert!(parse_value_format("1P,2E9223372036854775808").is_err());
        assert!(parse_value_format("1P,101E23.16").is_err());
    }
}
