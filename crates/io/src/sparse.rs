//! Large real matrices (a finite-element K and M of 10⁵ DOF and more) read straight into faer's
//! compressed sparse column form, never dense.
//!
//! The Matrix Market and OP4 parsers are the ones of [`crate::read_matrix_market_sparse`] and
//! [`crate::read_op4_full`] (same checks, same messages naming file and line or record); this
//! module only compresses their triplets column by column with duplicated positions summed,
//! without an intermediate copy of the entries.

use crate::matrix::{SparseMatrix, Triplets};
use crate::{IoError, Result};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use std::path::Path;

/// Reads a real sparse matrix: the matrix `name` of an OP4 file when `op4_name` is given,
/// otherwise a Matrix Market file (coordinate or array; symmetric storage is expanded to both
/// triangles). Duplicated positions are summed; stored zeros are kept in the pattern.
///
/// # Errors
/// Every error of [`crate::read_matrix_market_sparse`] and [`crate::read_op4_matrix_sparse`]
/// (file, line or record, matrix), and [`IoError::NotReal`] when the file holds complex values.
///
/// ```
/// use faer::mat;
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("k.mtx");
/// let t = rotorvib_io::Triplets::from_dense(&mat![[2.0, -1.0], [-1.0, 2.0]]);
/// rotorvib_io::write_matrix_market_sparse(&p, &rotorvib_io::SparseMatrix::Real(t),
///     rotorvib_io::MmSymmetry::Symmetric).unwrap();
/// let k = rotorvib_io::read_sparse_real(&p, None).unwrap();
/// assert_eq!(k.compute_nnz(), 4);
/// assert_eq!(k.to_dense()[(1, 0)], -1.0);
/// ```
pub fn read_sparse_real(
    path: impl AsRef<Path>,
    op4_name: Option<&str>,
) -> Result<SparseColMat<usize, f64>> {
    let path = path.as_ref();
    let data = match op4_name {
        Some(name) => {
            let all = crate::read_op4_full(path)?;
            let names: Vec<String> = all.iter().map(|m| m.name.clone()).collect();
            match all.into_iter().find(|m| m.name.eq_ignore_ascii_case(name)) {
                Some(m) => m.data,
                None => {
                    return Err(IoError::MatrixNotFound {
                        path: path.to_path_buf(),
                        name: name.to_string(),
                        available: names,
                    });
                }
            }
        }
        None => crate::read_matrix_market_sparse(path)?,
    };
    match data {
        SparseMatrix::Real(t) => Ok(csc_from_triplets(t)),
        SparseMatrix::Complex(_) => Err(IoError::NotReal {
            path: path.to_path_buf(),
            matrix: op4_name.map(str::to_string),
        }),
    }
}

/// Compresses triplets (0-based, validated indices) into a sorted CSC matrix, duplicated
/// positions summed, consuming the triplets so that only one copy of the entries is alive.
///
/// ```
/// let t = rotorvib_io::Triplets { nrows: 2, ncols: 2,
///     entries: vec![(1, 0, 1.0), (0, 0, 2.0), (1, 0, 3.0)] };
/// let s = rotorvib_io::csc_from_triplets(t);
/// assert_eq!(s.compute_nnz(), 2);
/// assert_eq!(s.to_dense()[(1, 0)], 4.0);
/// ```
pub fn csc_from_triplets(t: Triplets<f64>) -> SparseColMat<usize, f64> {
    let (nrows, ncols) = (t.nrows, t.ncols);
    let mut count = vec![0usize; ncols + 1];
    for &(_, j, _) in &t.entries {
        count[j + 1] += 1;
    }
    for j in 0..ncols {
        count[j + 1] += count[j];
    }
    let nnz = t.entries.len();
    let mut rows = vec![0usize; nnz];
    let mut vals = vec![0.0f64; nnz];
    let mut next = count.clone();
    for (i, j, v) in t.entries {
        let p = next[j];
        rows[p] = i;
        vals[p] = v;
        next[j] += 1;
    }
    // Sort each column by row and sum duplicates in place.
    let mut col_ptr = vec![0usize; ncols + 1];
    let mut w = 0usize;
    let mut perm: Vec<usize> = Vec::new();
    let mut tmp: Vec<(usize, f64)> = Vec::new();
    for j in 0..ncols {
        let (a, b) = (count[j], count[j + 1]);
        tmp.clear();
        perm.clear();
        tmp.extend((a..b).map(|p| (rows[p], vals[p])));
        tmp.sort_by_key(|e| e.0);
        for &(i, v) in &tmp {
            if w > col_ptr[j] && rows[w - 1] == i {
                vals[w - 1] += v;
            } else {
                rows[w] = i;
                vals[w] = v;
                w += 1;
            }
        }
        col_ptr[j + 1] = w;
    }
    rows.truncate(w);
    vals.truncate(w);
    // SAFETY-free construction: the pattern is sorted, in range and duplicate-free by
    // construction, which `new_checked` verifies.
    let symbolic = SymbolicSparseColMat::new_checked(nrows, ncols, col_ptr, None, rows);
    SparseColMat::new(symbolic, vals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicates_are_summed_and_columns_sorted() {
        let t = Triplets {
            nrows: 3,
            ncols: 2,
            entries: vec![(2, 1, 1.0), (0, 1, 5.0), (2, 1, -3.0), (1, 0, 4.0)],
        };
        let dense = t.to_dense();
        let s = csc_from_triplets(t);
        assert_eq!(s.compute_nnz(), 3);
        let d = s.to_dense();
        for i in 0..3 {
            for j in 0..2 {
                assert_eq!(d[(i, j)], dense[(i, j)]);
            }
        }
        assert_eq!(s.symbolic().row_idx_of_col_raw(1), &[0, 2]);
    }

    fn sample() -> Triplets<f64> {
        // A symmetric 70000 × 70000 tridiagonal matrix: above the 65536 rows of plain sparse OP4
        // strings, so the writer switches to bigmat.
        let n = 70_000;
        let mut t = Triplets::new(n, n);
        for i in 0..n {
            t.entries.push((i, i, 2.0 + i as f64 * 1e-3));
            if i + 1 < n {
                t.entries.push((i + 1, i, -1.0 - i as f64 * 1e-6));
                t.entries.push((i, i + 1, -1.0 - i as f64 * 1e-6));
            }
        }
        t
    }

    #[test]
    fn matrix_market_and_op4_read_to_the_same_csc() {
        let dir = tempfile::tempdir().unwrap();
        let t = sample();
        let sm = SparseMatrix::Real(t.clone());
        let mm = dir.path().join("k.mtx");
        crate::write_matrix_market_sparse(&mm, &sm, crate::MmSymmetry::Symmetric).unwrap();
        let op4 = dir.path().join("k.op4");
        crate::write_op4_sparse(
            &op4,
            &[("KAA", &sm)],
            crate::Op4WriteOptions {
                encoding: crate::Op4Encoding::Binary(crate::Endian::Little),
                storage: crate::Op4Storage::Sparse,
                precision: crate::Op4Precision::Double,
            },
        )
        .unwrap();
        let a = read_sparse_real(&mm, None).unwrap();
        let b = read_sparse_real(&op4, Some("KAA")).unwrap();
        let c = csc_from_triplets(t);
        for x in [&a, &b] {
            assert_eq!(x.nrows(), 70_000);
            assert_eq!(x.compute_nnz(), c.compute_nnz());
            assert_eq!(x.symbolic().col_ptr(), c.symbolic().col_ptr());
            assert_eq!(x.symbolic().row_idx(), c.symbolic().row_idx());
            assert_eq!(x.val(), c.val(), "values round-trip to the bit");
        }
        match read_sparse_real(&op4, Some("MAA")) {
            Err(IoError::MatrixNotFound { available, .. }) => assert_eq!(available, vec!["KAA"]),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_complex_matrix_is_not_read_as_real() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("z.mtx");
        std::fs::write(
            &p,
            "%%MatrixMarket matrix coordinate complex general\n2 2 1\n1 1 1.0 2.0\n",
        )
        .unwrap();
        let e = read_sparse_real(&p, None).unwrap_err();
        assert!(matches!(e, IoError::NotReal { .. }));
        assert!(e.to_string().contains("must be real"), "{e}");
    }
}
