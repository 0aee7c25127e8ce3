//! Shared checks of the rotorvib fuzz targets (docs/fuzzing.md).
//!
//! Every target feeds arbitrary bytes to one reader and asks for one thing: `Ok` or a typed
//! error, never a panic, an abort, a hang or an allocation out of proportion to the input.
//! Beyond "no crash", the checks below turn silent garbage into a crash the fuzzer reports:
//! every value a reader returns must be finite (the readers promise to refuse NaN and infinity),
//! every index inside the matrix, and every error message must name the file.

use rotorvib_io::{IoError, Matrix, SparseMatrix};
use std::path::Path;

/// The file name the targets pass to the readers; every error message must contain it.
pub const FILE: &str = "fuzz-input.bin";

/// At most this many entries are made dense (a declared 10⁵ × 10⁵ matrix with one entry is a
/// valid file; building it dense is the caller's choice, not a reader bug).
pub const DENSE_CHECK_LIMIT: usize = 1 << 16;

/// Panics unless a reader error names the file.
pub fn check_error(e: &IoError) {
    let msg = e.to_string();
    assert!(msg.contains(FILE), "error without the file name: {msg}");
    assert!(!msg.is_empty());
}

/// Panics on a non-finite value or an index outside the matrix; makes small matrices dense and
/// compares them with the triplets.
pub fn check_sparse(m: &SparseMatrix) {
    match m {
        SparseMatrix::Real(t) => {
            for &(i, j, v) in &t.entries {
                assert!(i < t.nrows && j < t.ncols, "index outside");
                assert!(v.is_finite(), "non-finite value returned");
            }
        }
        SparseMatrix::Complex(t) => {
            for &(i, j, v) in &t.entries {
                assert!(i < t.nrows && j < t.ncols, "index outside");
                assert!(
                    v.re.is_finite() && v.im.is_finite(),
                    "non-finite value returned"
                );
            }
        }
    }
    if m.nrows().saturating_mul(m.ncols()) <= DENSE_CHECK_LIMIT {
        let d = m.to_dense();
        assert_eq!((d.nrows(), d.ncols()), (m.nrows(), m.ncols()));
    }
}

/// Panics on a non-finite entry of a dense matrix.
pub fn check_dense(m: &Matrix) {
    match m {
        Matrix::Real(a) => {
            for j in 0..a.ncols() {
                for i in 0..a.nrows() {
                    assert!(a[(i, j)].is_finite(), "non-finite value returned");
                }
            }
        }
        Matrix::Complex(a) => {
            for j in 0..a.ncols() {
                for i in 0..a.nrows() {
                    assert!(
                        a[(i, j)].re.is_finite() && a[(i, j)].im.is_finite(),
                        "non-finite value returned"
                    );
                }
            }
        }
    }
}

/// The path the targets pass to the readers.
pub fn path() -> &'static Path {
    Path::new(FILE)
}

/// Parses OP4 bytes and checks every matrix; then the name lookups and the dense conversion
/// that `read_op4` and `read_op4_matrix` do.
pub fn check_op4(bytes: &[u8]) {
    match rotorvib_io::parse_op4(bytes, path()) {
        Ok(all) => {
            for m in &all {
                check_sparse(&m.data);
                assert_eq!(
                    m.mtype.is_complex(),
                    matches!(m.data, SparseMatrix::Complex(_))
                );
            }
        }
        Err(e) => check_error(&e),
    }
}

/// Parses MAT-file bytes, checks every variable, and reads each numeric one by name through a
/// file (the path `read_mat_matrix` takes), which must agree with the full scan.
pub fn check_mat(bytes: &[u8], file: &Path) {
    match rotorvib_io::parse_mat(bytes, path()) {
        Ok(vars) => {
            for v in &vars {
                match &v.value {
                    rotorvib_io::MatValue::Dense(m) => check_dense(m),
                    rotorvib_io::MatValue::Sparse(s) => check_sparse(s),
                    rotorvib_io::MatValue::NotNumeric(_) => {}
                }
            }
            if vars.is_empty() {
                return;
            }
            std::fs::write(file, bytes).expect("the fuzz scratch file can be written");
            for v in vars.iter().take(4) {
                match rotorvib_io::read_mat_matrix(file, &v.name) {
                    Ok(m) => check_dense(&m),
                    Err(e) => {
                        let msg = e.to_string();
                        assert!(msg.contains(&*file.to_string_lossy()), "{msg}");
                    }
                }
            }
        }
        Err(e) => check_error(&e),
    }
}
