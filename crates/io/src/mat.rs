//! MATLAB Level 5 MAT-files (`.mat`, MATLAB's `-v6` and `-v7` formats; scipy's `savemat`).
//!
//! A file is a 128-byte header followed by data elements. Each element starts with an 8-byte
//! tag (data type, byte count), or a 4-byte "small element" tag when it holds at most 4 bytes;
//! its data are padded to 8 bytes inside a matrix. A top-level element is an `miMATRIX` (one
//! variable: array flags, dimensions, name, then class-specific sub-elements) or an
//! `miCOMPRESSED` element whose zlib stream holds one `miMATRIX`.
//!
//! Numeric classes (double, single, the integer classes, logical) become [`Matrix`], sparse
//! ones [`SparseMatrix`]; char, struct, cell, object, function-handle and opaque variables are
//! listed with their kind, never dropped. Only 2-D numeric arrays are read: an N-D one is an
//! error that names it. v7.3 files are HDF5 and refused with advice; v4 files likewise.

use std::io::Read;
use std::path::Path;

use faer::{Mat, c64};

use crate::error::{IoError, Location, ParseErrorKind, Result};
use crate::matrix::{Matrix, SparseMatrix, Triplets, dense_checked};
use crate::op4::Endian;
use crate::text::{read_bytes, write_bytes};

// Data types (the spec's miXXX codes).
const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MI_UTF8: u32 = 16;

/// Header length in bytes.
const HEADER_LEN: usize = 128;

/// The MATLAB array class of a variable (the `mxXXX_CLASS` code of its array flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MatClass {
    /// `mxCELL_CLASS` (1).
    Cell,
    /// `mxSTRUCT_CLASS` (2).
    Struct,
    /// `mxOBJECT_CLASS` (3), an old-style class object.
    Object,
    /// `mxCHAR_CLASS` (4).
    Char,
    /// `mxSPARSE_CLASS` (5).
    Sparse,
    /// `mxDOUBLE_CLASS` (6).
    Double,
    /// `mxSINGLE_CLASS` (7).
    Single,
    /// `mxINT8_CLASS` (8).
    Int8,
    /// `mxUINT8_CLASS` (9), also the class of dense logical arrays.
    UInt8,
    /// `mxINT16_CLASS` (10).
    Int16,
    /// `mxUINT16_CLASS` (11).
    UInt16,
    /// `mxINT32_CLASS` (12).
    Int32,
    /// `mxUINT32_CLASS` (13).
    UInt32,
    /// `mxINT64_CLASS` (14).
    Int64,
    /// `mxUINT64_CLASS` (15).
    UInt64,
    /// `mxFUNCTION_CLASS` (16), a function handle.
    Function,
    /// `mxOPAQUE_CLASS` (17): MATLAB `string`, `table`, classdef objects.
    Opaque,
}

impl MatClass {
    fn from_code(code: u32) -> Option<Self> {
        use MatClass::*;
        Some(match code {
            1 => Cell,
            2 => Struct,
            3 => Object,
            4 => Char,
            5 => Sparse,
            6 => Double,
            7 => Single,
            8 => Int8,
            9 => UInt8,
            10 => Int16,
            11 => UInt16,
            12 => Int32,
            13 => UInt32,
            14 => Int64,
            15 => UInt64,
            16 => Function,
            17 => Opaque,
            _ => return None,
        })
    }

    /// MATLAB's name of the class (`double`, `int32`, `struct`...).
    pub fn matlab_name(self) -> &'static str {
        use MatClass::*;
        match self {
            Cell => "cell",
            Struct => "struct",
            Object => "object",
            Char => "char",
            Sparse => "sparse",
            Double => "double",
            Single => "single",
            Int8 => "int8",
            UInt8 => "uint8",
            Int16 => "int16",
            UInt16 => "uint16",
            Int32 => "int32",
            UInt32 => "uint32",
            Int64 => "int64",
            UInt64 => "uint64",
            Function => "function_handle",
            Opaque => "opaque",
        }
    }

    fn is_dense_numeric(self) -> bool {
        use MatClass::*;
        matches!(
            self,
            Double | Single | Int8 | UInt8 | Int16 | UInt16 | Int32 | UInt32 | Int64 | UInt64
        )
    }
}

/// What a variable that is not a numeric matrix is (listed by [`read_mat`], not converted).
#[derive(Debug, Clone, PartialEq)]
pub enum MatKind {
    /// A char array (text).
    Char,
    /// A struct array with these field names.
    Struct {
        /// The field names, in file order.
        fields: Vec<String>,
    },
    /// A cell array.
    Cell,
    /// An old-style class object with its class name and fields.
    Object {
        /// The class name.
        class_name: String,
        /// The field names, in file order.
        fields: Vec<String>,
    },
    /// A function handle.
    FunctionHandle,
    /// An opaque object (MATLAB `string`, `table`, classdef objects).
    Opaque,
    /// MATLAB's subsystem data (the element the header's subsystem offset points to, which
    /// holds the contents of opaque objects).
    Subsystem,
}

impl MatKind {
    fn describe(&self) -> String {
        match self {
            MatKind::Char => "a char array".into(),
            MatKind::Struct { fields } => format!("a struct with fields {}", fields.join(", ")),
            MatKind::Cell => "a cell array".into(),
            MatKind::Object { class_name, .. } => format!("an object of class `{class_name}`"),
            MatKind::FunctionHandle => "a function handle".into(),
            MatKind::Opaque => "an opaque object (string, table or classdef)".into(),
            MatKind::Subsystem => "MATLAB subsystem data".into(),
        }
    }

    fn short(&self) -> &'static str {
        match self {
            MatKind::Char => "char",
            MatKind::Struct { .. } => "struct",
            MatKind::Cell => "cell",
            MatKind::Object { .. } => "object",
            MatKind::FunctionHandle => "function handle",
            MatKind::Opaque => "opaque",
            MatKind::Subsystem => "subsystem",
        }
    }
}

/// The content of a MAT-file variable.
#[derive(Debug, Clone, PartialEq)]
pub enum MatValue {
    /// A dense numeric or logical matrix (integers and singles converted to f64 exactly).
    Dense(Matrix),
    /// A sparse matrix (`mxSPARSE_CLASS`), its triplets in column order.
    Sparse(SparseMatrix),
    /// Not a numeric matrix: listed, not converted.
    NotNumeric(MatKind),
}

/// One variable of a MAT-file.
#[derive(Debug, Clone, PartialEq)]
pub struct MatVariable {
    /// The variable's name (empty for MATLAB's subsystem data).
    pub name: String,
    /// Its MATLAB class.
    pub class: MatClass,
    /// The logical flag of the array flags (a `logical` array; values are 0 or 1).
    pub logical: bool,
    /// Its dimensions as stored (two for every numeric variable).
    pub dims: Vec<usize>,
    /// Byte offset of its data element's tag in the file.
    pub offset: u64,
    /// The values, or what the variable is when it is not numeric.
    pub value: MatValue,
}

/// Reads every variable of a MATLAB Level 5 MAT-file, in file order.
///
/// Compressed (`-v7`, scipy `do_compression=True`) and uncompressed (`-v6`) elements, either
/// byte order. Numeric classes become [`MatValue::Dense`] (f64, or complex f64 when the
/// complex flag is set; integer values beyond ±2⁵³ that f64 cannot hold exactly are refused),
/// sparse ones [`MatValue::Sparse`]; every other variable is listed as
/// [`MatValue::NotNumeric`] with its kind. Nothing is dropped.
///
/// # Errors
///
/// [`IoError::Read`]; [`IoError::Parse`] naming the file, the header byte or the data element
/// and byte offset (inside the decompressed data for a compressed element) and, once read, the
/// variable: a v7.3 (HDF5) or v4 file ([`ParseErrorKind::MatV73`], [`ParseErrorKind::MatV4`]),
/// a bad version or endian indicator, a tag running past its container, a corrupt zlib stream,
/// an unknown data type or class, a data count that disagrees with the dimensions, an N-D
/// numeric array, invalid sparse indices, NaN or infinite values.
///
/// ```
/// use faer::mat;
/// use rotorvib_io::{Matrix, MatValue, read_mat, write_mat};
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("plant.mat");
/// let a = Matrix::Real(mat![[0.0, 1.0], [-4.0, -0.4]]);
/// write_mat(&p, &[("A", &a)]).unwrap();
/// let vars = read_mat(&p).unwrap();
/// assert_eq!(vars[0].name, "A");
/// assert_eq!(vars[0].value, MatValue::Dense(a));
/// ```
pub fn read_mat(path: impl AsRef<Path>) -> Result<Vec<MatVariable>> {
    let path = path.as_ref();
    let bytes = read_bytes(path)?;
    parse_mat(&bytes, path)
}

/// [`read_mat`] on bytes in memory; `path` is only used in error messages.
///
/// # Errors
///
/// As [`read_mat`].
pub fn parse_mat(bytes: &[u8], path: &Path) -> Result<Vec<MatVariable>> {
    Ok(scan(bytes, path, None)?
        .into_iter()
        .map(|f| MatVariable {
            name: f.name,
            class: f.class,
            logical: f.logical,
            dims: f.dims,
            offset: f.offset,
            value: f
                .value
                .expect("every variable is decoded when no name is asked for"),
        })
        .collect())
}

/// Reads one variable of a MAT-file as a dense matrix (a sparse one is made dense).
///
/// The name is matched exactly (MATLAB names are case-sensitive). Only that variable's values
/// are converted, so NaN in another variable does not matter; the others are still parsed
/// (their names are needed to find this one, and a corrupt file is an error).
///
/// # Errors
///
/// Those of [`read_mat`]; [`IoError::MatrixNotFound`] listing the variables present when the
/// name is missing; [`IoError::NotNumeric`] for a char, struct, cell or object variable;
/// [`IoError::Parse`] when the name appears twice; [`IoError::TooLargeForDense`] for a sparse
/// variable beyond [`crate::DENSE_LIMIT`] entries.
///
/// ```
/// use faer::mat;
/// use rotorvib_io::{Matrix, read_mat_matrix, write_mat};
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("plant.mat");
/// let b = Matrix::Real(mat![[0.0], [1.0]]);
/// write_mat(&p, &[("B", &b)]).unwrap();
/// assert_eq!(read_mat_matrix(&p, "B").unwrap(), b);
/// assert!(read_mat_matrix(&p, "C").unwrap_err().to_string().contains("the file holds: B"));
/// ```
pub fn read_mat_matrix(path: impl AsRef<Path>, name: &str) -> Result<Matrix> {
    let path = path.as_ref();
    let bytes = read_bytes(path)?;
    let all = scan(&bytes, path, Some(name))?;
    let mut found: Option<(usize, MatValue)> = None;
    for (k, v) in all.iter().enumerate() {
        if v.name != name {
            continue;
        }
        if let Some((first, _)) = &found {
            return Err(IoError::Parse {
                path: path.to_path_buf(),
                location: Location::Element {
                    index: k + 1,
                    offset: v.offset,
                },
                matrix: Some(name.to_string()),
                kind: ParseErrorKind::Inconsistent {
                    reason: format!(
                        "the variable is stored twice (data elements {} and {})",
                        first + 1,
                        k + 1
                    ),
                },
            });
        }
        let value = v.value.clone().expect("the asked variable is decoded");
        found = Some((k, value));
    }
    match found {
        None => Err(IoError::MatrixNotFound {
            path: path.to_path_buf(),
            name: name.to_string(),
            available: all
                .iter()
                .map(|v| match &v.value {
                    Some(MatValue::NotNumeric(kind)) => format!("{} ({})", v.name, kind.short()),
                    _ => v.name.clone(),
                })
                .collect(),
        }),
        Some((_, MatValue::Dense(m))) => Ok(m),
        Some((_, MatValue::Sparse(s))) => dense_checked(path, Some(name), &s),
        Some((_, MatValue::NotNumeric(kind))) => Err(IoError::NotNumeric {
            path: path.to_path_buf(),
            name: name.to_string(),
            kind: kind.describe(),
        }),
    }
}

/// Writes dense real or complex matrices as an uncompressed Level 5 MAT-file (little-endian,
/// class double), which MATLAB's `load` and scipy's `loadmat` read. Values are stored as
/// IEEE doubles, so they read back to the same bits.
///
/// # Errors
///
/// [`IoError::InvalidInput`] for a name that is not a MATLAB identifier (a letter, then
/// letters, digits or `_`, at most 63 characters), a name given twice, a non-finite entry
/// (naming the matrix and the 1-based entry), a dimension beyond `i32::MAX` or a variable of
/// more than 4 GiB; [`IoError::Write`].
///
/// ```
/// use faer::mat;
/// use rotorvib_io::{Matrix, write_mat};
/// let dir = tempfile::tempdir().unwrap();
/// let d = Matrix::Real(mat![[f64::NAN]]);
/// assert!(write_mat(dir.path().join("x.mat"), &[("D", &d)]).is_err());
/// ```
pub fn write_mat(path: impl AsRef<Path>, vars: &[(&str, &Matrix)]) -> Result<()> {
    let path = path.as_ref();
    let invalid = |reason: String| IoError::InvalidInput {
        path: path.to_path_buf(),
        reason,
    };
    let mut out = Vec::new();
    let mut text = b"MATLAB 5.0 MAT-file, Platform: rotorvib-io, written by rotorvib-io".to_vec();
    text.resize(116, b' ');
    out.extend_from_slice(&text);
    out.extend_from_slice(&[0u8; 8]);
    out.extend_from_slice(&0x0100u16.to_le_bytes());
    out.extend_from_slice(b"IM");
    for (k, (name, m)) in vars.iter().enumerate() {
        let ok_name = !name.is_empty()
            && name.len() <= 63
            && name.as_bytes()[0].is_ascii_alphabetic()
            && name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_');
        if !ok_name {
            return Err(invalid(format!(
                "variable name `{name}` is not a MATLAB identifier (a letter, then letters, digits or `_`, at most 63 characters)"
            )));
        }
        if vars[..k].iter().any(|(n, _)| n == name) {
            return Err(invalid(format!("variable `{name}` is given twice")));
        }
        let (nrows, ncols) = (m.nrows(), m.ncols());
        if nrows > i32::MAX as usize || ncols > i32::MAX as usize {
            return Err(invalid(format!(
                "variable `{name}` is {nrows}×{ncols}: MAT-file dimensions are 32-bit integers"
            )));
        }
        let c = m.to_complex();
        let complex = matches!(m, Matrix::Complex(_));
        for j in 0..ncols {
            for i in 0..nrows {
                let v = c[(i, j)];
                if !(v.re.is_finite() && v.im.is_finite()) {
                    return Err(invalid(format!(
                        "variable `{name}`: entry ({}, {}) = {v} is not finite",
                        i + 1,
                        j + 1
                    )));
                }
            }
        }
        let count = nrows * ncols;
        let name_len = if name.len() <= 4 {
            8
        } else {
            8 + pad8(name.len())
        };
        let parts: u128 = if complex { 2 } else { 1 };
        let body = 16 + 16 + name_len as u128 + parts * (8 + 8 * count as u128);
        if body > u32::MAX as u128 {
            return Err(invalid(format!(
                "variable `{name}` needs {body} bytes: a MAT-file element holds at most 4 GiB"
            )));
        }
        push_tag(&mut out, MI_MATRIX, body as usize);
        push_tag(&mut out, MI_UINT32, 8);
        let flags = 6u32 | if complex { 0x08 << 8 } else { 0 };
        out.extend_from_slice(&flags.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        push_tag(&mut out, MI_INT32, 8);
        out.extend_from_slice(&(nrows as i32).to_le_bytes());
        out.extend_from_slice(&(ncols as i32).to_le_bytes());
        if name.len() <= 4 {
            let small = ((name.len() as u32) << 16) | MI_INT8;
            out.extend_from_slice(&small.to_le_bytes());
            let mut b = name.as_bytes().to_vec();
            b.resize(4, 0);
            out.extend_from_slice(&b);
        } else {
            push_tag(&mut out, MI_INT8, name.len());
            out.extend_from_slice(name.as_bytes());
            out.resize(out.len() + pad8(name.len()) - name.len(), 0);
        }
        for part in 0..parts {
            push_tag(&mut out, MI_DOUBLE, 8 * count);
            for j in 0..ncols {
                for i in 0..nrows {
                    let v = if part == 0 {
                        c[(i, j)].re
                    } else {
                        c[(i, j)].im
                    };
                    out.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
    }
    write_bytes(path, &out)
}

fn push_tag(out: &mut Vec<u8>, ty: u32, nbytes: usize) {
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&(nbytes as u32).to_le_bytes());
}

fn pad8(n: usize) -> usize {
    n.div_ceil(8) * 8
}

// ----- reading -----

/// The buffer a data element is read from: the file itself, or the decompressed data of an
/// `miCOMPRESSED` element.
struct Src<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    endian: Endian,
    /// 1-based top-level element.
    index: usize,
    /// File offset of the top-level element's tag.
    elem_offset: u64,
    /// Whether `bytes` is decompressed data (offsets are then inside it).
    compressed: bool,
}

/// A variable as scanned: `value` is `None` for a numeric variable that was not decoded.
struct Found {
    name: String,
    class: MatClass,
    logical: bool,
    dims: Vec<usize>,
    offset: u64,
    value: Option<MatValue>,
}

/// A sub-element: its data type and data bytes (a range of the buffer).
struct Tagged {
    ty: u32,
    start: usize,
    end: usize,
    /// Where the next element's tag starts (after the padding).
    next: usize,
}

impl<'a> Src<'a> {
    fn loc(&self, pos: usize) -> Location {
        if self.compressed {
            Location::CompressedElement {
                index: u32::try_from(self.index).unwrap_or(u32::MAX),
                offset: self.elem_offset,
                decompressed: pos as u64,
            }
        } else {
            Location::Element {
                index: self.index,
                offset: pos as u64,
            }
        }
    }

    fn err(&self, pos: usize, name: Option<&str>, kind: ParseErrorKind) -> IoError {
        IoError::Parse {
            path: self.path.to_path_buf(),
            location: self.loc(pos),
            matrix: name.map(str::to_string),
            kind,
        }
    }

    fn bad(&self, pos: usize, name: Option<&str>, reason: String) -> IoError {
        self.err(pos, name, ParseErrorKind::Inconsistent { reason })
    }

    fn u32_at(&self, pos: usize) -> u32 {
        let b = &self.bytes[pos..pos + 4];
        let a = [b[0], b[1], b[2], b[3]];
        match self.endian {
            Endian::Little => u32::from_le_bytes(a),
            Endian::Big => u32::from_be_bytes(a),
        }
    }

    /// The tag at `pos`, whose data must end by `end`.
    fn tag(&self, pos: usize, end: usize, name: Option<&str>) -> Result<Tagged> {
        if end < pos + 4 {
            return Err(self.err(
                pos,
                name,
                ParseErrorKind::Truncated {
                    what: "bytes of a data element tag",
                    expected: 8,
                    found: end.saturating_sub(pos),
                },
            ));
        }
        let w0 = self.u32_at(pos);
        if w0 >> 16 != 0 {
            // Small data element: byte count in the upper half, data in the next 4 bytes.
            let n = (w0 >> 16) as usize;
            if n > 4 {
                return Err(self.bad(
                    pos,
                    name,
                    format!("small data element declares {n} bytes (at most 4 fit)"),
                ));
            }
            if end < pos + 8 {
                return Err(self.err(
                    pos,
                    name,
                    ParseErrorKind::Truncated {
                        what: "bytes of a small data element",
                        expected: 8,
                        found: end - pos,
                    },
                ));
            }
            return Ok(Tagged {
                ty: w0 & 0xffff,
                start: pos + 4,
                end: pos + 4 + n,
                next: pos + 8,
            });
        }
        if end < pos + 8 {
            return Err(self.err(
                pos,
                name,
                ParseErrorKind::Truncated {
                    what: "bytes of a data element tag",
                    expected: 8,
                    found: end - pos,
                },
            ));
        }
        let n = self.u32_at(pos + 4) as usize;
        let avail = end - (pos + 8);
        if n > avail {
            return Err(self.bad(
                pos,
                name,
                format!(
                    "data element tag declares {n} bytes but only {avail} remain in its container"
                ),
            ));
        }
        Ok(Tagged {
            ty: w0,
            start: pos + 8,
            end: pos + 8 + n,
            next: (pos + 8 + pad8(n)).min(end),
        })
    }

    /// A sub-element that must have type `ty`.
    fn expect(
        &self,
        pos: usize,
        end: usize,
        ty: &[u32],
        what: &str,
        name: Option<&str>,
    ) -> Result<Tagged> {
        let t = self.tag(pos, end, name)?;
        if !ty.contains(&t.ty) {
            return Err(self.bad(
                pos,
                name,
                format!("{what} has data type {} ({})", t.ty, type_name(t.ty)),
            ));
        }
        Ok(t)
    }

    /// The values of an miINT32 element (or an miUINT32 one standing in for it).
    fn int32s(&self, t: &Tagged, what: &str, name: Option<&str>) -> Result<Vec<i64>> {
        let n = t.end - t.start;
        if !n.is_multiple_of(4) {
            return Err(self.bad(
                t.start,
                name,
                format!("{what}: {n} bytes is not a whole number of int32 values"),
            ));
        }
        let unsigned = t.ty == MI_UINT32;
        Ok((0..n / 4)
            .map(|k| {
                let w = self.u32_at(t.start + 4 * k);
                if unsigned { w as i64 } else { w as i32 as i64 }
            })
            .collect())
    }

    /// The numeric values of a sub-element of any numeric data type, as f64; `nrows` names a
    /// non-finite value by its dense entry (`None`: by its position among stored values).
    fn values(&self, t: &Tagged, name: Option<&str>, nrows: Option<usize>) -> Result<Vec<f64>> {
        let data = &self.bytes[t.start..t.end];
        let width = match t.ty {
            MI_INT8 | MI_UINT8 => 1,
            MI_INT16 | MI_UINT16 => 2,
            MI_INT32 | MI_UINT32 | MI_SINGLE => 4,
            MI_DOUBLE | MI_INT64 | MI_UINT64 => 8,
            ty => {
                return Err(self.bad(
                    t.start,
                    name,
                    format!(
                        "numeric data has data type {ty} ({}), not a numeric type",
                        type_name(ty)
                    ),
                ));
            }
        };
        if !data.len().is_multiple_of(width) {
            return Err(self.bad(
                t.start,
                name,
                format!(
                    "{} bytes of {} data is not a whole number of values",
                    data.len(),
                    type_name(t.ty)
                ),
            ));
        }
        let big = self.endian == Endian::Big;
        let mut out = Vec::with_capacity(data.len() / width);
        for (k, c) in data.chunks_exact(width).enumerate() {
            let mut b = [0u8; 8];
            b[..width].copy_from_slice(c);
            if big {
                b[..width].reverse();
            }
            let v = match t.ty {
                MI_INT8 => b[0] as i8 as f64,
                MI_UINT8 => b[0] as f64,
                MI_INT16 => i16::from_le_bytes([b[0], b[1]]) as f64,
                MI_UINT16 => u16::from_le_bytes([b[0], b[1]]) as f64,
                MI_INT32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                MI_UINT32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                MI_SINGLE => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                MI_DOUBLE => f64::from_le_bytes(b),
                MI_INT64 => {
                    let i = i64::from_le_bytes(b);
                    let f = i as f64;
                    // `f as i64` saturates, so 2⁶³ (the f64 of i64::MAX) is caught too.
                    if f as i128 != i as i128 {
                        return Err(self.bad(
                            t.start + k * width,
                            name,
                            format!("int64 value {i} is not exactly representable as f64"),
                        ));
                    }
                    f
                }
                _ => {
                    let u = u64::from_le_bytes(b);
                    let f = u as f64;
                    if f as u128 != u as u128 || f >= 18_446_744_073_709_551_616.0 {
                        return Err(self.bad(
                            t.start + k * width,
                            name,
                            format!("uint64 value {u} is not exactly representable as f64"),
                        ));
                    }
                    f
                }
            };
            if !v.is_finite() {
                return Err(self.err(
                    t.start + k * width,
                    name,
                    ParseErrorKind::NonFinite {
                        field: match nrows {
                            Some(n) if n > 0 => {
                                format!("{v} at entry ({}, {})", k % n + 1, k / n + 1)
                            }
                            _ => format!("{v} at stored value {}", k + 1),
                        },
                    },
                ));
            }
            out.push(v);
        }
        Ok(out)
    }

    fn string(&self, t: &Tagged) -> String {
        let b = &self.bytes[t.start..t.end];
        let b = match b.iter().position(|&c| c == 0) {
            Some(z) => &b[..z],
            None => b,
        };
        String::from_utf8_lossy(b).into_owned()
    }

    /// Field names: a field-name-length element (int32) then the names, each that long.
    fn field_names(&self, pos: usize, end: usize, name: &str) -> Result<(Vec<String>, usize)> {
        let lt = self.expect(
            pos,
            end,
            &[MI_INT32, MI_UINT32],
            "the field name length",
            Some(name),
        )?;
        let l = self.int32s(&lt, "the field name length", Some(name))?;
        if l.len() != 1 || l[0] <= 0 {
            return Err(self.bad(
                pos,
                Some(name),
                format!("field name length {l:?} is not one positive integer"),
            ));
        }
        let l = l[0] as usize;
        let nt = self.expect(
            lt.next,
            end,
            &[MI_INT8, MI_UINT8, MI_UTF8],
            "the field names",
            Some(name),
        )?;
        let raw = &self.bytes[nt.start..nt.end];
        if !raw.len().is_multiple_of(l) {
            return Err(self.bad(
                nt.start,
                Some(name),
                format!(
                    "{} bytes of field names are not a whole number of {l}-byte names",
                    raw.len()
                ),
            ));
        }
        let fields = raw
            .chunks_exact(l)
            .map(|c| {
                let c = match c.iter().position(|&b| b == 0) {
                    Some(z) => &c[..z],
                    None => c,
                };
                String::from_utf8_lossy(c).into_owned()
            })
            .collect();
        Ok((fields, nt.next))
    }

    /// One `miMATRIX` element's contents, `start..end`. Values are decoded only when
    /// `decode` is true (otherwise `None` for numeric classes).
    fn matrix(
        &self,
        start: usize,
        end: usize,
        offset: u64,
        subsystem: bool,
        decode: &dyn Fn(&str) -> bool,
    ) -> Result<Found> {
        let ft = self.expect(start, end, &[MI_UINT32], "the array flags", None)?;
        if ft.end - ft.start != 8 {
            return Err(self.bad(
                start,
                None,
                format!("the array flags take {} bytes, not 8", ft.end - ft.start),
            ));
        }
        let w0 = self.u32_at(ft.start);
        let complex = w0 & (0x08 << 8) != 0;
        let logical = w0 & (0x02 << 8) != 0;
        let code = w0 & 0xff;
        let Some(class) = MatClass::from_code(code) else {
            return Err(self.err(
                ft.start,
                None,
                ParseErrorKind::OutOfRange {
                    what: "array class",
                    value: code as i64,
                    allowed: "1 to 17",
                },
            ));
        };
        let mut pos = ft.next;
        let mut dims = Vec::new();
        // Opaque arrays (MATLAB strings, tables, classdef objects) carry no dimensions: their
        // name follows the flags. Function handles are accepted in either layout too.
        let no_dims = matches!(class, MatClass::Opaque | MatClass::Function)
            && self.tag(pos, end, None)?.ty == MI_INT8;
        if !no_dims {
            // Some writers store int32 fields as miUINT32 (scipy accepts it, checking signs).
            let dt = self.expect(pos, end, &[MI_INT32, MI_UINT32], "the dimensions", None)?;
            let d = self.int32s(&dt, "the dimensions", None)?;
            pos = dt.next;
            dims = d.iter().map(|&v| v.max(0) as usize).collect();
            if let Some(&bad) = d.iter().find(|&&v| !(0..=i32::MAX as i64).contains(&v)) {
                return Err(self.bad(
                    dt.start,
                    None,
                    format!("dimension {bad} is outside 0..=2147483647"),
                ));
            }
            if d.len() < 2 {
                return Err(self.bad(
                    dt.start,
                    None,
                    format!("{} dimensions (at least 2 are stored)", d.len()),
                ));
            }
        }
        let nt = self.expect(pos, end, &[MI_INT8, MI_UINT8, MI_UTF8], "the name", None)?;
        let name = self.string(&nt);
        let nm = Some(name.as_str());
        pos = nt.next;
        let found = |value: Option<MatValue>| Found {
            name: name.clone(),
            class,
            logical,
            dims: dims.clone(),
            offset,
            value,
        };
        let not_numeric = |kind: MatKind| Ok(found(Some(MatValue::NotNumeric(kind))));
        if subsystem {
            return not_numeric(MatKind::Subsystem);
        }
        let numeric = class.is_dense_numeric() || class == MatClass::Sparse;
        // Only the variables asked for are converted (and checked for shape and values).
        if numeric && !decode(&name) {
            return Ok(found(None));
        }
        if numeric && dims.len() != 2 {
            let shape: Vec<String> = dims.iter().map(usize::to_string).collect();
            return Err(self.bad(
                nt.start,
                nm,
                format!(
                    "a {}-D array ({}): only 2-D matrices are read",
                    dims.len(),
                    shape.join("×")
                ),
            ));
        }
        match class {
            MatClass::Char => return not_numeric(MatKind::Char),
            MatClass::Cell => return not_numeric(MatKind::Cell),
            MatClass::Function => return not_numeric(MatKind::FunctionHandle),
            MatClass::Opaque => return not_numeric(MatKind::Opaque),
            MatClass::Struct => {
                let count = dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
                let fields = if pos >= end && count == Some(0) {
                    Vec::new()
                } else {
                    self.field_names(pos, end, &name)?.0
                };
                return not_numeric(MatKind::Struct { fields });
            }
            MatClass::Object => {
                let ct = self.expect(
                    pos,
                    end,
                    &[MI_INT8, MI_UINT8, MI_UTF8],
                    "the class name",
                    nm,
                )?;
                let class_name = self.string(&ct);
                let (fields, _) = self.field_names(ct.next, end, &name)?;
                return not_numeric(MatKind::Object { class_name, fields });
            }
            _ => {}
        }
        let (nrows, ncols) = (dims[0], dims[1]);
        let value = if class == MatClass::Sparse {
            self.sparse(pos, end, nm, (nrows, ncols), complex, logical)?
        } else {
            let Some(count) = nrows.checked_mul(ncols) else {
                return Err(self.bad(nt.start, nm, format!("{nrows}×{ncols} overflows")));
            };
            let rt = self.tag(pos, end, nm)?;
            let re = self.values(&rt, nm, Some(nrows))?;
            if re.len() != count {
                return Err(self.bad(
                    rt.start,
                    nm,
                    format!(
                        "the real part holds {} values, the dimensions {nrows}×{ncols} need {count}",
                        re.len()
                    ),
                ));
            }
            if complex {
                let it = self.tag(rt.next, end, nm)?;
                let im = self.values(&it, nm, Some(nrows))?;
                if im.len() != count {
                    return Err(self.bad(
                        it.start,
                        nm,
                        format!(
                            "the imaginary part holds {} values, the dimensions {nrows}×{ncols} need {count}",
                            im.len()
                        ),
                    ));
                }
                MatValue::Dense(Matrix::Complex(Mat::from_fn(nrows, ncols, |i, j| {
                    c64::new(re[i + j * nrows], im[i + j * nrows])
                })))
            } else {
                MatValue::Dense(Matrix::Real(Mat::from_fn(nrows, ncols, |i, j| {
                    re[i + j * nrows]
                })))
            }
        };
        Ok(found(Some(value)))
    }

    fn sparse(
        &self,
        pos: usize,
        end: usize,
        nm: Option<&str>,
        (nrows, ncols): (usize, usize),
        complex: bool,
        logical: bool,
    ) -> Result<MatValue> {
        let irt = self.expect(pos, end, &[MI_INT32, MI_UINT32], "the row indices (ir)", nm)?;
        let ir = self.int32s(&irt, "the row indices (ir)", nm)?;
        let jct = self.expect(
            irt.next,
            end,
            &[MI_INT32, MI_UINT32],
            "the column starts (jc)",
            nm,
        )?;
        let jc = self.int32s(&jct, "the column starts (jc)", nm)?;
        if jc.len() != ncols + 1 {
            return Err(self.bad(
                jct.start,
                nm,
                format!(
                    "jc holds {} column starts, {} columns need {}",
                    jc.len(),
                    ncols,
                    ncols + 1
                ),
            ));
        }
        if jc[0] != 0 {
            return Err(self.bad(jct.start, nm, format!("jc starts at {}, not 0", jc[0])));
        }
        for j in 0..ncols {
            if jc[j + 1] < jc[j] {
                return Err(self.bad(
                    jct.start + 4 * (j + 1),
                    nm,
                    format!(
                        "jc decreases from {} to {} at column {}",
                        jc[j],
                        jc[j + 1],
                        j + 1
                    ),
                ));
            }
        }
        let nnz = jc[ncols] as usize;
        if nnz > ir.len() {
            return Err(self.bad(
                irt.start,
                nm,
                format!(
                    "jc counts {nnz} entries but ir holds {} row indices",
                    ir.len()
                ),
            ));
        }
        // ir may hold more than jc's count: MATLAB writes nzmax (its allocation, the second
        // word of the array flags) row indices, scipy the entry count.
        for (k, &r) in ir[..nnz].iter().enumerate() {
            if r < 0 || r as usize >= nrows {
                return Err(self.err(
                    irt.start + 4 * k,
                    nm,
                    ParseErrorKind::IndexOutOfRange {
                        what: "row",
                        index: r + 1,
                        max: nrows,
                    },
                ));
            }
        }
        let mut prt = self.tag(jct.next, end, nm)?;
        // MATLAB writes some logical sparse arrays with their one-byte values under an
        // miDOUBLE tag (scipy issue 3539): read them as the bytes they are.
        if logical && prt.ty == MI_DOUBLE && prt.end - prt.start == nnz && !nnz.is_multiple_of(8) {
            prt.ty = MI_UINT8;
        }
        let pr = self.values(&prt, nm, None)?;
        if pr.len() < nnz {
            return Err(self.bad(
                prt.start,
                nm,
                format!("pr holds {} values, jc counts {nnz} entries", pr.len()),
            ));
        }
        let cols =
            || (0..ncols).flat_map(|j| (jc[j] as usize..jc[j + 1] as usize).map(move |k| (k, j)));
        if complex {
            let pit = self.tag(prt.next, end, nm)?;
            let pi = self.values(&pit, nm, None)?;
            if pi.len() < nnz {
                return Err(self.bad(
                    pit.start,
                    nm,
                    format!("pi holds {} values, jc counts {nnz} entries", pi.len()),
                ));
            }
            Ok(MatValue::Sparse(SparseMatrix::Complex(Triplets {
                nrows,
                ncols,
                entries: cols()
                    .map(|(k, j)| (ir[k] as usize, j, c64::new(pr[k], pi[k])))
                    .collect(),
            })))
        } else {
            Ok(MatValue::Sparse(SparseMatrix::Real(Triplets {
                nrows,
                ncols,
                entries: cols().map(|(k, j)| (ir[k] as usize, j, pr[k])).collect(),
            })))
        }
    }
}

fn type_name(ty: u32) -> &'static str {
    match ty {
        MI_INT8 => "miINT8",
        MI_UINT8 => "miUINT8",
        MI_INT16 => "miINT16",
        MI_UINT16 => "miUINT16",
        MI_INT32 => "miINT32",
        MI_UINT32 => "miUINT32",
        MI_SINGLE => "miSINGLE",
        MI_DOUBLE => "miDOUBLE",
        MI_INT64 => "miINT64",
        MI_UINT64 => "miUINT64",
        MI_MATRIX => "miMATRIX",
        MI_COMPRESSED => "miCOMPRESSED",
        MI_UTF8 => "miUTF8",
        17 => "miUTF16",
        18 => "miUTF32",
        _ => "unknown",
    }
}

/// Every variable of the file; values are decoded for all of them when `want` is `None`,
/// otherwise only for the variables named `want` (the others get `None` when numeric).
fn scan(bytes: &[u8], path: &Path, want: Option<&str>) -> Result<Vec<Found>> {
    let header_err = |offset: usize, kind: ParseErrorKind| IoError::Parse {
        path: path.to_path_buf(),
        location: Location::Byte(offset as u64),
        matrix: None,
        kind,
    };
    if bytes.is_empty() {
        return Err(header_err(0, ParseErrorKind::Empty));
    }
    if bytes.len() >= 4 && bytes[..4].contains(&0) {
        return Err(header_err(0, ParseErrorKind::MatV4));
    }
    if bytes.starts_with(b"MATLAB 7.3") || bytes.get(512..520) == Some(b"\x89HDF\r\n\x1a\n") {
        return Err(header_err(0, ParseErrorKind::MatV73));
    }
    if bytes.len() < HEADER_LEN {
        return Err(header_err(
            bytes.len(),
            ParseErrorKind::Truncated {
                what: "header bytes",
                expected: HEADER_LEN,
                found: bytes.len(),
            },
        ));
    }
    let endian = match &bytes[126..128] {
        b"IM" => Endian::Little,
        b"MI" => Endian::Big,
        other => {
            return Err(header_err(
                126,
                ParseErrorKind::InvalidHeader {
                    reason: format!(
                        "endian indicator `{}` is neither `IM` (little-endian) nor `MI` (big-endian)",
                        other.escape_ascii()
                    ),
                },
            ));
        }
    };
    let version = match endian {
        Endian::Little => u16::from_le_bytes([bytes[124], bytes[125]]),
        Endian::Big => u16::from_be_bytes([bytes[124], bytes[125]]),
    };
    if version == 0x0200 {
        return Err(header_err(124, ParseErrorKind::MatV73));
    }
    if version != 0x0100 {
        return Err(header_err(
            124,
            ParseErrorKind::Unsupported {
                what: "MAT-file version",
                value: format!("0x{version:04x} (Level 5 files have 0x0100)"),
            },
        ));
    }
    let sub = &bytes[116..124];
    let subsystem = if sub.iter().all(|&b| b == 0) || sub.iter().all(|&b| b == b' ') {
        None
    } else {
        let a: [u8; 8] = sub.try_into().expect("8 bytes");
        Some(match endian {
            Endian::Little => u64::from_le_bytes(a),
            Endian::Big => u64::from_be_bytes(a),
        })
    };
    let decode = |name: &str| want.is_none_or(|w| w == name);
    let mut out = Vec::new();
    let mut pos = HEADER_LEN;
    let mut index = 0;
    while pos < bytes.len() {
        index += 1;
        let file = Src {
            path,
            bytes,
            endian,
            index,
            elem_offset: pos as u64,
            compressed: false,
        };
        if bytes.len() - pos < 8 && bytes[pos..].iter().all(|&b| b == 0) {
            // Zero padding after the last element.
            break;
        }
        let t = file.tag(pos, bytes.len(), None)?;
        let is_sub = subsystem == Some(pos as u64);
        match t.ty {
            MI_MATRIX => {
                out.push(file.matrix(t.start, t.end, pos as u64, is_sub, &decode)?);
            }
            MI_COMPRESSED => {
                let data = inflate(&file, pos, &bytes[t.start..t.end])?;
                let inner = Src {
                    bytes: &data,
                    compressed: true,
                    ..file
                };
                let it = inner.tag(0, data.len(), None)?;
                if it.ty != MI_MATRIX {
                    return Err(inner.bad(
                        0,
                        None,
                        format!(
                            "a compressed element holds data type {} ({}), expected miMATRIX",
                            it.ty,
                            type_name(it.ty)
                        ),
                    ));
                }
                if it.end != data.len() {
                    return Err(inner.bad(
                        it.end,
                        None,
                        format!(
                            "{} bytes follow the compressed miMATRIX element",
                            data.len() - it.end
                        ),
                    ));
                }
                out.push(inner.matrix(it.start, it.end, pos as u64, is_sub, &decode)?);
            }
            ty => {
                return Err(file.bad(
                    pos,
                    None,
                    format!(
                        "top-level data element of type {ty} ({}): expected miMATRIX or miCOMPRESSED",
                        type_name(ty)
                    ),
                ));
            }
        }
        // Top-level elements are not padded (scipy and MATLAB count any padding in nbytes).
        pos = t.end;
    }
    Ok(out)
}

/// The decompressed data of an `miCOMPRESSED` element at `pos`: one tag and its data.
fn inflate(file: &Src<'_>, pos: usize, compressed: &[u8]) -> Result<Vec<u8>> {
    let fail = |e: std::io::Error| {
        file.err(
            pos,
            None,
            ParseErrorKind::BadCompressed {
                reason: e.to_string(),
            },
        )
    };
    let mut d = flate2::read::ZlibDecoder::new(compressed);
    let mut tag = [0u8; 8];
    d.read_exact(&mut tag).map_err(fail)?;
    let word = |b: &[u8]| {
        let a = [b[0], b[1], b[2], b[3]];
        match file.endian {
            Endian::Little => u32::from_le_bytes(a),
            Endian::Big => u32::from_be_bytes(a),
        }
    };
    // A small element holds no more than its 8-byte tag (and is then not an miMATRIX).
    let n = if word(&tag[..4]) >> 16 != 0 {
        0
    } else {
        word(&tag[4..]) as usize
    };
    if 8 + n as u64 > crate::MEMORY_BUDGET as u64 {
        return Err(file.err(
            pos,
            None,
            ParseErrorKind::OverBudget {
                what: "the decompressed element",
                bytes: 8 + n as u64,
                budget: crate::MEMORY_BUDGET as u64,
            },
        ));
    }
    let mut data = tag.to_vec();
    // The capacity grows with the data actually decompressed, not with a declared size.
    (&mut d)
        .take(n as u64 + 1)
        .read_to_end(&mut data)
        .map_err(fail)?;
    if data.len() < 8 + n {
        return Err(file.err(
            pos,
            None,
            ParseErrorKind::Truncated {
                what: "decompressed bytes",
                expected: 8 + n,
                found: data.len(),
            },
        ));
    }
    if data.len() > 8 + n {
        return Err(file.bad(
            pos,
            None,
            format!(
                "the compressed stream holds more than the {} bytes its element declares",
                8 + n
            ),
        ));
    }
    Ok(data)
}
