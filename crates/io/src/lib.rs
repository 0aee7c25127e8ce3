//! Matrix and data files for rotorvib.
//!
//! A rotorcraft model arrives from other tools as files: state-space matrices A, B, C, D and
//! stiffness and mass matrices K, M exported by NASTRAN, and results leave as tables and
//! frequency-response files that modal-test software reads. This crate is the only library
//! crate that touches files; everything above it sees faer matrices and typed errors.
//!
//! # Formats
//!
//! - **Matrix Market** (`.mtx`): [`read_matrix_market`] (dense [`Matrix`]),
//!   [`read_matrix_market_sparse`] ([`SparseMatrix`] triplets), [`write_matrix_market`] (`array`),
//!   [`write_matrix_market_sparse`] (`coordinate`). Real, complex, integer and pattern fields;
//!   general, symmetric (A = Aᵀ), skew-symmetric (A = −Aᵀ) and Hermitian (A = Aᴴ) storage.
//! - **NASTRAN OUTPUT4** (`.op4`): [`read_op4`], [`read_op4_matrix`], [`read_op4_full`],
//!   [`write_op4`], [`write_op4_sparse`]. ASCII and binary (either byte order), dense, sparse and
//!   bigmat columns, types 1–4 (real/complex, single/double), several named matrices per file.
//! - **MATLAB Level 5 MAT-files** (`.mat`, `-v6`/`-v7`, scipy `savemat`): [`read_mat`] (every
//!   variable: dense [`Matrix`], sparse [`SparseMatrix`], or the kind of a non-numeric one),
//!   [`read_mat_matrix`] (one variable, dense), [`write_mat`] (uncompressed, double). Compressed
//!   and uncompressed elements, either byte order, all numeric classes, complex, logical, sparse.
//! - **Matrix references** ([`MatrixSource`]): `file.mtx`, `file.op4:NAME` or `file.mat:NAME`, the
//!   format taken from the ending by the one list [`MATRIX_FORMATS`]; every command and scenario
//!   key that names a matrix file parses it with [`MatrixSource::parse`], and its help text is
//!   [`matrix_source_help`].
//! - **DOF maps** (`grid,component` CSV): [`read_dof_map`].
//! - **UFF dataset 58** (function at nodal DOF) for complex FRFs: [`write_uff58`]; and CSV
//!   tables: [`write_csv`].
//!
//! # Exactness
//!
//! Double precision values are written so that reading them back gives the same bits:
//! Matrix Market uses Rust's shortest round-trip decimal, OP4 ASCII uses `1P,3E23.16`
//! (17 significant digits), binary files store the IEEE bytes.
//!
//! # Errors
//!
//! Every reader error names the file and the place: the 1-based line of a text file, or the
//! record and byte offset of a binary one (for a MAT-file the data element and byte, inside
//! the decompressed data of a compressed element), and the matrix or variable of a multi-matrix file
//! ([`IoError::Parse`] with a [`ParseErrorKind`]). NaN and infinite values are rejected on
//! reading and writing: no matrix of a structural or state-space model may hold them.
//!
//! # When not to use it
//!
//! The readers load a whole file into memory, and only a regular file (a device such as
//! `/dev/zero` or a named pipe is refused before any byte is read) of at most
//! [`MEMORY_BUDGET`] bytes; a size a file declares is checked against its length and that
//! budget before anything is allocated. Text files must be UTF-8 without a byte-order mark
//! (an error names the line and byte otherwise). For matrices too large for that, or for MATLAB
//! v7.3 (HDF5) `.mat` files, use another tool to convert them first. The dense readers
//! ([`read_matrix_market`], [`read_op4`]) build an n × m matrix: use the sparse ones for large
//! NASTRAN K and M.
#![deny(missing_docs)]

mod dofmap;
mod error;
mod mat;
mod matrix;
mod mm;
mod npy;
mod op4;
mod source;
mod sparse;
mod table;
mod text;
mod uff;

pub use dofmap::{parse_dof_map, read_dof_map};
pub use error::{IoError, Location, ParseErrorKind, Result};
pub use faer::c64;
pub use mat::{
    MatClass, MatKind, MatValue, MatVariable, parse_mat, read_mat, read_mat_matrix, write_mat,
};
pub use matrix::{DENSE_LIMIT, MEMORY_BUDGET, Matrix, Scalar, SparseMatrix, Triplets};
pub use mm::{
    MatrixMarket, MmField, MmFormat, MmHeader, MmSymmetry, format_matrix_market,
    format_matrix_market_sparse, parse_matrix_market, read_matrix_market, read_matrix_market_full,
    read_matrix_market_sparse, write_matrix_market, write_matrix_market_sparse,
};
pub use npy::{NpyArray, read_npy, write_npy_complex, write_npy_real};
pub use op4::{
    Endian, Op4Encoding, Op4Matrix, Op4Precision, Op4Storage, Op4Type, Op4WriteOptions, parse_op4,
    read_op4, read_op4_full, read_op4_matrix, read_op4_matrix_sparse, write_op4, write_op4_sparse,
};
pub use source::{
    MATRIX_FORMATS, MatrixFormat, MatrixFormatInfo, MatrixSource, MatrixSourceError, matrix_file,
    matrix_source_help,
};
pub use sparse::{csc_from_triplets, read_sparse_real};
pub use table::{CsvCell, CsvCellText, CsvRows, CsvTable, CsvWriter, write_csv};
pub use text::{read_bytes, read_text, text_from_bytes};
pub use uff::{
    FunctionType, Uff58Axis, Uff58Record, UffDirection, format_uff58, parse_uff58, read_uff58,
    write_uff58,
};
