//! The crate's error type: every failure names the file and the place in it.

use std::fmt;
use std::path::PathBuf;

/// Where in a file a problem was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// A 1-based line number of a text file.
    Line(usize),
    /// A binary file's Fortran record (1-based) and the byte offset where that record starts.
    Record {
        /// 1-based index of the record in the file.
        index: usize,
        /// Byte offset of the record's leading length marker.
        offset: u64,
    },
    /// A byte offset in a binary file outside any record (a MAT-file's header).
    Byte(u64),
    /// A MAT-file's top-level data element (1-based) and the file offset of the offending bytes.
    Element {
        /// 1-based index of the top-level data element (variable) in the file.
        index: usize,
        /// The file offset of the offending bytes.
        offset: u64,
    },
    /// A MAT-file's compressed top-level data element and the place inside its decompressed
    /// data (the field sizes keep [`IoError`] small).
    CompressedElement {
        /// 1-based index of the top-level data element (variable) in the file (saturated at
        /// `u32::MAX`).
        index: u32,
        /// The file offset of the element's tag.
        offset: u64,
        /// The offset of the offending bytes inside the element's decompressed data.
        decompressed: u64,
    },
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(line) => write!(f, "line {line}"),
            Location::Record { index, offset } => write!(f, "record {index} (byte {offset})"),
            Location::Byte(offset) => write!(f, "byte {offset}"),
            Location::Element { index, offset } => {
                write!(f, "data element {index}, byte {offset}")
            }
            Location::CompressedElement {
                index,
                offset,
                decompressed: inner,
            } => write!(
                f,
                "data element {index} (compressed, tag at byte {offset}), byte {inner} of its decompressed data"
            ),
        }
    }
}

/// What is wrong with a file's content (the place is in [`IoError::Parse`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParseErrorKind {
    /// The file has no content at all.
    #[error("the file is empty")]
    Empty,
    /// The Matrix Market banner line is missing or malformed.
    #[error(
        "bad banner `{found}`: expected `%%MatrixMarket matrix <array|coordinate> \
         <real|complex|integer|pattern> <general|symmetric|skew-symmetric|hermitian>`"
    )]
    BadBanner {
        /// The offending line (possibly shortened).
        found: String,
    },
    /// A keyword or header value this reader does not know.
    #[error("unsupported {what} `{value}`")]
    Unsupported {
        /// What the value stands for (`format`, `field`, `matrix type`...).
        what: &'static str,
        /// The value found.
        value: String,
    },
    /// Header keywords that contradict each other.
    #[error("invalid header: {reason}")]
    InvalidHeader {
        /// Why the combination is invalid.
        reason: String,
    },
    /// A line holds the wrong number of fields.
    #[error("expected {expected} fields ({what}), found {found}")]
    FieldCount {
        /// What the line should hold.
        what: &'static str,
        /// The number of fields expected.
        expected: usize,
        /// The number of fields found.
        found: usize,
    },
    /// A field that should be a number is not one.
    #[error("`{field}` is not a valid {what}")]
    NotANumber {
        /// The offending field.
        field: String,
        /// What was expected (`integer`, `real number`...).
        what: &'static str,
    },
    /// A NaN or infinite value, which no matrix of a structural model may hold.
    #[error("non-finite value `{field}` (NaN and infinities are not allowed)")]
    NonFinite {
        /// The offending field.
        field: String,
    },
    /// A row or column index outside the declared size.
    #[error("{what} index {index} outside 1..={max}")]
    IndexOutOfRange {
        /// `row` or `column`.
        what: &'static str,
        /// The 1-based index found.
        index: i64,
        /// The largest index allowed.
        max: usize,
    },
    /// The file ended before all declared data was read.
    #[error("file ends after {found} of {expected} {what}")]
    Truncated {
        /// What was being read (`entries`, `bytes`...).
        what: &'static str,
        /// How many were declared.
        expected: usize,
        /// How many were present.
        found: usize,
    },
    /// Data after the declared number of entries.
    #[error("extra data after the {expected} declared entries")]
    ExtraData {
        /// The number of entries the size line declared.
        expected: usize,
    },
    /// An entry above the diagonal of a file that stores only the lower triangle.
    #[error(
        "entry ({row}, {col}) lies above the diagonal: a {symmetry} file stores the lower triangle only"
    )]
    UpperTriangle {
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
        /// The file's symmetry keyword.
        symmetry: &'static str,
    },
    /// A diagonal entry in a skew-symmetric file (its diagonal is zero by definition).
    #[error(
        "diagonal entry ({row}, {row}) in a skew-symmetric file (the diagonal must be zero and is not stored)"
    )]
    SkewDiagonal {
        /// 1-based row and column.
        row: usize,
    },
    /// A Hermitian matrix's diagonal entry with a non-zero imaginary part.
    #[error("diagonal entry ({row}, {row}) of a hermitian matrix has imaginary part {imag:e}")]
    HermitianDiagonal {
        /// 1-based row and column.
        row: usize,
        /// The imaginary part found.
        imag: f64,
    },
    /// A symmetric storage declared for a non-square matrix.
    #[error("a {symmetry} matrix must be square, the size is {nrows}×{ncols}")]
    NotSquare {
        /// The file's symmetry keyword.
        symmetry: &'static str,
        /// Declared rows.
        nrows: usize,
        /// Declared columns.
        ncols: usize,
    },
    /// A key that must be unique appears twice.
    #[error("duplicate {what} (first given on line {first_line})")]
    Duplicate {
        /// The duplicated key, e.g. `grid 101 component 3`.
        what: String,
        /// The line of its first occurrence.
        first_line: usize,
    },
    /// A value outside its allowed set.
    #[error("{what} {value} is out of range ({allowed})")]
    OutOfRange {
        /// The quantity (`component`, `matrix type`...).
        what: &'static str,
        /// The value found.
        value: i64,
        /// The values allowed.
        allowed: &'static str,
    },
    /// A binary record whose leading and trailing length markers differ.
    #[error("record length markers differ: {leading} bytes before, {trailing} bytes after")]
    RecordMarkerMismatch {
        /// The leading marker.
        leading: i64,
        /// The trailing marker.
        trailing: i64,
    },
    /// A structural inconsistency of an OP4 column (string lengths, word counts...) or of a
    /// MAT-file data element.
    #[error("{reason}")]
    Inconsistent {
        /// What does not add up.
        reason: String,
    },
    /// A MATLAB v7.3 MAT-file, which is an HDF5 file and not read by this crate.
    #[error(
        "this is a MATLAB v7.3 MAT-file (HDF5), which is not supported: save it with \
         `save(file, '-v7')` in MATLAB or with `scipy.io.savemat` in Python"
    )]
    MatV73,
    /// A MATLAB v4 MAT-file (no Level 5 header).
    #[error(
        "this is not a Level 5 MAT-file (its first 4 bytes hold a zero, as a MATLAB v4 file does): \
         save it with `save(file, '-v7')` in MATLAB or with `scipy.io.savemat` in Python"
    )]
    MatV4,
    /// A text file that starts with a UTF-8 byte-order mark.
    #[error(
        "the file starts with a UTF-8 byte-order mark (bytes EF BB BF at byte 0): save it as \
         UTF-8 without a byte-order mark"
    )]
    ByteOrderMark,
    /// A text file in UTF-16 (it starts with a UTF-16 byte-order mark).
    #[error(
        "the file is UTF-16 (it starts with the byte-order mark FF FE or FE FF): save it as UTF-8"
    )]
    Utf16,
    /// A byte that is not part of valid UTF-8.
    #[error("byte {byte} (0x{value:02X}) is not valid UTF-8: save the file as UTF-8")]
    NotUtf8 {
        /// The byte offset in the file (0-based).
        byte: u64,
        /// The byte found there.
        value: u8,
    },
    /// A size declared by a file that the memory budget does not allow.
    #[error("{what} would take {bytes} bytes, more than the memory budget of {budget} bytes")]
    OverBudget {
        /// What the declared size is for (`decompressed data`, ...).
        what: &'static str,
        /// The bytes the declared size needs.
        bytes: u64,
        /// The budget, [`crate::MEMORY_BUDGET`].
        budget: u64,
    },
    /// A zlib stream (a MAT-file's miCOMPRESSED element) that does not decompress.
    #[error("corrupt compressed data: {reason}")]
    BadCompressed {
        /// The decompressor's message.
        reason: String,
    },
}

/// Every error of `rotorvib-io`.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file could not be opened or read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The file could not be created or written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The file's content is malformed.
    #[error("{}", fmt_parse(path, location, matrix.as_deref(), kind))]
    Parse {
        /// The file.
        path: PathBuf,
        /// The line or record.
        location: Location,
        /// The matrix being read, for files that hold several (OP4).
        matrix: Option<String>,
        /// What is wrong.
        kind: ParseErrorKind,
    },
    /// [`crate::read_op4_matrix`] was asked for a name the file does not hold.
    #[error("{}: no matrix named `{name}` (the file holds: {})", path.display(), available.join(", "))]
    MatrixNotFound {
        /// The file.
        path: PathBuf,
        /// The name asked for.
        name: String,
        /// The names present, in file order.
        available: Vec<String>,
    },
    /// A dense read of a matrix larger than [`crate::DENSE_LIMIT`] entries (use the sparse reader).
    #[error(
        "{}: matrix{} is {nrows}×{ncols}, too large to read densely (limit {limit} entries): use the sparse reader",
        path.display(),
        matrix.as_deref().map(|m| format!(" `{m}`")).unwrap_or_default()
    )]
    TooLargeForDense {
        /// The file.
        path: PathBuf,
        /// The matrix, for multi-matrix files.
        matrix: Option<String>,
        /// Rows.
        nrows: usize,
        /// Columns.
        ncols: usize,
        /// The limit, [`crate::DENSE_LIMIT`].
        limit: usize,
    },
    /// [`crate::read_mat_matrix`] was asked for a variable that is not a numeric matrix.
    #[error("{}: variable `{name}` is {kind}, not a numeric matrix", path.display())]
    NotNumeric {
        /// The file.
        path: PathBuf,
        /// The variable.
        name: String,
        /// What it is instead (`a char array`, `a struct with fields a, b`...).
        kind: String,
    },
    /// Data handed to a writer cannot be written as asked.
    #[error("cannot write {}: {reason}", path.display())]
    InvalidInput {
        /// The file that was to be written.
        path: PathBuf,
        /// Why not (e.g. `matrix KAA: entry (2, 1) = 3 differs from (1, 2) = 4 but symmetric storage was asked`).
        reason: String,
    },
    /// A real matrix was asked for ([`crate::read_sparse_real`]) and the file holds complex values.
    #[error("{}{}: the matrix must be real, the file holds complex values", path.display(), matrix.as_ref().map(|m| format!(", matrix `{m}`")).unwrap_or_default())]
    NotReal {
        /// The file.
        path: PathBuf,
        /// The matrix of a multi-matrix file.
        matrix: Option<String>,
    },
}

fn fmt_parse(
    path: &std::path::Path,
    location: &Location,
    matrix: Option<&str>,
    kind: &ParseErrorKind,
) -> String {
    // A MAT-file holds variables rather than matrices.
    let what = match location {
        Location::Element { .. } | Location::CompressedElement { .. } => "variable",
        _ => "matrix",
    };
    match matrix {
        Some(name) => format!("{}: {location}, {what} `{name}`: {kind}", path.display()),
        None => format!("{}: {location}: {kind}", path.display()),
    }
}

impl IoError {
    /// The 1-based line of a text-file parse error, if this is one (used by callers that
    /// re-anchor errors, and by the tests).
    pub fn line(&self) -> Option<usize> {
        match self {
            IoError::Parse {
                location: Location::Line(line),
                ..
            } => Some(*line),
            _ => None,
        }
    }

    /// The kind of a parse error, if this is one.
    pub fn parse_kind(&self) -> Option<&ParseErrorKind> {
        match self {
            IoError::Parse { kind, .. } => Some(kind),
            _ => None,
        }
    }
}

/// Result alias of the crate.
pub type Result<T, E = IoError> = std::result::Result<T, E>;
