//! Matrix Market: hand-written fixtures against known values, exact round trips, and every
//! malformed-file kind with its line number.

use std::path::{Path, PathBuf};

use faer::{Mat, c64};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rotorvib_io::*;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn bits_eq_real(a: &Mat<f64>, b: &Mat<f64>) -> bool {
    a.nrows() == b.nrows()
        && a.ncols() == b.ncols()
        && (0..a.ncols())
            .all(|j| (0..a.nrows()).all(|i| a[(i, j)].to_bits() == b[(i, j)].to_bits()))
}

fn bits_eq_complex(a: &Mat<c64>, b: &Mat<c64>) -> bool {
    a.nrows() == b.nrows()
        && a.ncols() == b.ncols()
        && (0..a.ncols()).all(|j| {
            (0..a.nrows()).all(|i| {
                a[(i, j)].re.to_bits() == b[(i, j)].re.to_bits()
                    && a[(i, j)].im.to_bits() == b[(i, j)].im.to_bits()
            })
        })
}

/// Values that stress a decimal round trip: subnormals, extremes, −0, non-terminating binary fractions.
fn hard_value(rng: &mut ChaCha8Rng) -> f64 {
    match rng.random_range(0..10) {
        0 => 5e-324,
        1 => f64::MAX * if rng.random::<bool>() { 1.0 } else { -1.0 },
        2 => f64::MIN_POSITIVE,
        3 => -0.0,
        4 => 1.0 / 3.0,
        5 => rng.random::<f64>() * 1e-300,
        6 => rng.random::<f64>() * 1e300,
        _ => rng.random::<f64>() * 2.0 - 1.0,
    }
}

#[test]
fn fixture_symmetric_coordinate_is_the_three_mass_chain() {
    let k = read_matrix_market(data("mm_coordinate_symmetric.mtx"))
        .unwrap()
        .into_real()
        .unwrap();
    let expected = faer::mat![
        [2000.0, -1000.0, 0.0],
        [-1000.0, 2000.0, -1000.0],
        [0.0, -1000.0, 1000.0]
    ];
    assert!(bits_eq_real(&k, &expected));
    let full = read_matrix_market_full(data("mm_coordinate_symmetric.mtx")).unwrap();
    assert_eq!(full.header.format, MmFormat::Coordinate);
    assert_eq!(full.header.symmetry, MmSymmetry::Symmetric);
    assert_eq!(full.header.stored_entries, 5);
    // 5 stored entries, 2 of them off-diagonal and mirrored.
    assert_eq!(full.data.nnz(), 7);
    // The chain's stiffness annihilates nothing: K·[1,1,1] = [1000, 0, 0] (the ground spring).
    let ones = Mat::<f64>::from_fn(3, 1, |_, _| 1.0);
    let f = &k * &ones;
    assert_eq!((f[(0, 0)], f[(1, 0)], f[(2, 0)]), (1000.0, 0.0, 0.0));
}

#[test]
fn fixture_complex_array_is_column_major() {
    let m = read_matrix_market(data("mm_array_complex.mtx")).unwrap();
    let m = m.as_complex().unwrap();
    assert_eq!(m[(0, 0)], c64::new(1.0, 0.5));
    assert_eq!(m[(1, 0)], c64::new(-2.0, 0.0));
    assert_eq!(m[(0, 1)], c64::new(0.0, -1.0));
    assert_eq!(m[(1, 1)], c64::new(3.25, 1e-3));
}

#[test]
fn fixture_hermitian_expands_to_the_conjugate() {
    let m = read_matrix_market(data("mm_hermitian.mtx")).unwrap();
    let m = m.as_complex().unwrap();
    assert_eq!(m[(1, 0)], c64::new(1.0, 2.0));
    assert_eq!(m[(0, 1)], c64::new(1.0, -2.0));
    // A = Aᴴ.
    for i in 0..2 {
        for j in 0..2 {
            assert_eq!(m[(i, j)], m[(j, i)].conj());
        }
    }
}

#[test]
fn fixture_skew_integer_array() {
    let m = read_matrix_market(data("mm_skew_integer.mtx"))
        .unwrap()
        .into_real()
        .unwrap();
    let expected = faer::mat![[0.0, -1.0, -2.0], [1.0, 0.0, -3.0], [2.0, 3.0, 0.0]];
    assert!(bits_eq_real(&m, &expected));
}

#[test]
fn fixture_pattern_gives_ones() {
    let m = read_matrix_market(data("mm_pattern.mtx"))
        .unwrap()
        .into_real()
        .unwrap();
    let expected = faer::mat![[1.0, 0.0, 1.0], [0.0, 0.0, 1.0]];
    assert!(bits_eq_real(&m, &expected));
}

#[test]
fn duplicated_coordinate_entries_are_summed() {
    let m = read_matrix_market(data("mm_duplicates.mtx"))
        .unwrap()
        .into_real()
        .unwrap();
    assert_eq!(m[(0, 0)], 3.75);
    assert_eq!(m[(1, 1)], 4.0);
    let s = read_matrix_market_sparse(data("mm_duplicates.mtx")).unwrap();
    assert_eq!(s.nnz(), 3, "the sparse form keeps the file's entries");
    assert_eq!(s.compressed().nnz(), 2);
    let SparseMatrix::Real(t) = s else {
        panic!("real file")
    };
    assert_eq!(t.to_faer().to_dense()[(0, 0)], 3.75);
}

#[test]
fn dense_round_trips_are_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let p = dir.path().join("a.mtx");
    // Real, general, rectangular.
    let a = Mat::<f64>::from_fn(7, 4, |_, _| hard_value(&mut rng));
    write_matrix_market(&p, &Matrix::Real(a.clone()), MmSymmetry::General).unwrap();
    assert!(bits_eq_real(
        &read_matrix_market(&p).unwrap().into_real().unwrap(),
        &a
    ));
    // Real symmetric and skew-symmetric.
    let b = Mat::<f64>::from_fn(6, 6, |_, _| hard_value(&mut rng));
    let sym = Mat::<f64>::from_fn(6, 6, |i, j| if i >= j { b[(i, j)] } else { b[(j, i)] });
    write_matrix_market(&p, &Matrix::Real(sym.clone()), MmSymmetry::Symmetric).unwrap();
    assert!(bits_eq_real(
        &read_matrix_market(&p).unwrap().into_real().unwrap(),
        &sym
    ));
    let skew = Mat::<f64>::from_fn(6, 6, |i, j| match i.cmp(&j) {
        std::cmp::Ordering::Greater => b[(i, j)],
        std::cmp::Ordering::Less => -b[(j, i)],
        std::cmp::Ordering::Equal => 0.0,
    });
    write_matrix_market(&p, &Matrix::Real(skew.clone()), MmSymmetry::SkewSymmetric).unwrap();
    assert!(bits_eq_real(
        &read_matrix_market(&p).unwrap().into_real().unwrap(),
        &skew
    ));
    // Complex general and Hermitian.
    let c = Mat::<c64>::from_fn(5, 3, |_, _| {
        c64::new(hard_value(&mut rng), hard_value(&mut rng))
    });
    write_matrix_market(&p, &Matrix::Complex(c.clone()), MmSymmetry::General).unwrap();
    assert!(bits_eq_complex(
        read_matrix_market(&p).unwrap().as_complex().unwrap(),
        &c
    ));
    let d = Mat::<c64>::from_fn(4, 4, |_, _| {
        c64::new(hard_value(&mut rng), hard_value(&mut rng))
    });
    let herm = Mat::<c64>::from_fn(4, 4, |i, j| match i.cmp(&j) {
        std::cmp::Ordering::Greater => d[(i, j)],
        std::cmp::Ordering::Less => d[(j, i)].conj(),
        std::cmp::Ordering::Equal => c64::new(d[(i, i)].re, 0.0),
    });
    write_matrix_market(&p, &Matrix::Complex(herm.clone()), MmSymmetry::Hermitian).unwrap();
    assert!(bits_eq_complex(
        read_matrix_market(&p).unwrap().as_complex().unwrap(),
        &herm
    ));
}

#[test]
fn sparse_round_trips_are_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.mtx");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut t = Triplets::<f64>::new(50, 40);
    for _ in 0..200 {
        t.entries.push((
            rng.random_range(0..50),
            rng.random_range(0..40),
            hard_value(&mut rng),
        ));
    }
    let s = SparseMatrix::Real(t);
    write_matrix_market_sparse(&p, &s, MmSymmetry::General).unwrap();
    // General storage keeps the entries as given, order and duplicates included.
    assert_eq!(read_matrix_market_sparse(&p).unwrap(), s);
    // Symmetric storage of K + Kᵀ: the dense matrices agree bit for bit.
    let mut k = Triplets::<f64>::new(30, 30);
    for _ in 0..80 {
        let (i, j, v) = (
            rng.random_range(0..30),
            rng.random_range(0..30),
            rng.random::<f64>() - 0.5,
        );
        k.entries.push((i, j, v));
        if i != j {
            k.entries.push((j, i, v));
        }
    }
    let ks = SparseMatrix::Real(k.clone());
    write_matrix_market_sparse(&p, &ks, MmSymmetry::Symmetric).unwrap();
    let back = read_matrix_market(&p).unwrap().into_real().unwrap();
    assert!(bits_eq_real(&back, &k.to_dense()));
    let header = read_matrix_market_full(&p).unwrap().header;
    assert_eq!(header.symmetry, MmSymmetry::Symmetric);
    // Complex coordinate.
    let mut z = Triplets::<c64>::new(8, 9);
    for _ in 0..30 {
        z.entries.push((
            rng.random_range(0..8),
            rng.random_range(0..9),
            c64::new(hard_value(&mut rng), hard_value(&mut rng)),
        ));
    }
    let zs = SparseMatrix::Complex(z);
    write_matrix_market_sparse(&p, &zs, MmSymmetry::General).unwrap();
    assert_eq!(read_matrix_market_sparse(&p).unwrap(), zs);
}

#[test]
fn writer_refuses_a_false_symmetry_and_non_finite_values() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.mtx");
    let a = faer::mat![[1.0, 2.0], [3.0, 4.0]];
    let e = write_matrix_market(&p, &Matrix::Real(a), MmSymmetry::Symmetric).unwrap_err();
    assert!(matches!(e, IoError::InvalidInput { .. }), "{e}");
    assert!(e.to_string().contains("entry (1, 2) = 2"), "{e}");
    let n = faer::mat![[f64::NAN]];
    let e = write_matrix_market(&p, &Matrix::Real(n), MmSymmetry::General).unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");
    let r = faer::mat![[1.0]];
    assert!(write_matrix_market(&p, &Matrix::Real(r), MmSymmetry::Hermitian).is_err());
    assert!(!p.exists(), "a refused write leaves no file");
}

/// Parses `text` as if it were the file `bad.mtx` and returns the error's line and message.
fn fail(text: &str) -> (usize, String, ParseErrorKind) {
    let e = parse_matrix_market(text, Path::new("dir/bad.mtx")).unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("dir/bad.mtx: line "), "{msg}");
    (e.line().unwrap(), msg, e.parse_kind().unwrap().clone())
}

#[test]
fn malformed_files_name_file_and_line() {
    use ParseErrorKind as K;
    const CO: &str = "%%MatrixMarket matrix coordinate real general\n";
    const SY: &str = "%%MatrixMarket matrix coordinate real symmetric\n";

    let (l, m, k) = fail("%%MatrixMarket matrix coordinate real\n2 2 0\n");
    assert_eq!(l, 1);
    assert!(matches!(k, K::BadBanner { .. }), "{m}");
    let (l, _, k) = fail("%MatrixMarket matrix coordinate real general\n2 2 0\n");
    assert!(l == 1 && matches!(k, K::BadBanner { .. }));
    let (l, m, _) = fail("%%MatrixMarket matrix coordinate quaternion general\n2 2 0\n");
    assert!(
        l == 1 && m.contains("unsupported field `quaternion`"),
        "{m}"
    );
    let (l, m, _) = fail("%%MatrixMarket matrix array pattern general\n2 2\n");
    assert!(l == 1 && m.contains("pattern"), "{m}");
    let (l, _, k) = fail("");
    assert!(l == 1 && k == K::Empty);

    // Size line: wrong count, non-numeric, non-square symmetric; comments shift the line.
    let (l, _, k) = fail(&format!("{CO}% c\n% c\n3 3\n"));
    assert!(
        l == 4
            && matches!(
                k,
                K::FieldCount {
                    expected: 3,
                    found: 2,
                    ..
                }
            ),
        "{k:?}"
    );
    let (l, _, k) = fail(&format!("{CO}3 x 1\n1 1 1\n"));
    assert!(l == 2 && matches!(k, K::NotANumber { .. }));
    let (l, _, k) = fail(&format!("{CO}-3 3 1\n1 1 1\n"));
    assert!(l == 2 && matches!(k, K::NotANumber { .. }));
    let (l, _, k) = fail(&format!("{SY}3 2 0\n"));
    assert!(l == 2 && matches!(k, K::NotSquare { .. }));
    let (l, _, k) = fail(CO);
    assert!(l == 2 && matches!(k, K::Truncated { .. }));

    // Entries.
    let (l, m, k) = fail(&format!("{CO}3 3 2\n1 1 1.0\n4 1 2.0\n"));
    assert!(
        l == 4
            && matches!(
                k,
                K::IndexOutOfRange {
                    what: "row",
                    index: 4,
                    max: 3
                }
            ),
        "{m}"
    );
    let (l, _, k) = fail(&format!("{CO}3 3 2\n1 1 1.0\n1 0 2.0\n"));
    assert!(
        l == 4
            && matches!(
                k,
                K::IndexOutOfRange {
                    what: "column",
                    index: 0,
                    ..
                }
            )
    );
    let (l, _, k) = fail(&format!("{CO}3 3 1\n1 1 abc\n"));
    assert!(l == 3 && matches!(k, K::NotANumber { .. }));
    let (l, _, k) = fail(&format!("{CO}3 3 1\n1.5 1 2\n"));
    assert!(l == 3 && matches!(k, K::NotANumber { .. }));
    let (l, m, k) = fail(&format!("{CO}3 3 2\n1 1 1\n2 2 NaN\n"));
    assert!(l == 4 && matches!(k, K::NonFinite { .. }), "{m}");
    let (l, _, k) = fail(&format!("{CO}3 3 1\n\n1 1 -inf\n"));
    assert!(l == 4 && matches!(k, K::NonFinite { .. }));
    let (l, _, k) = fail(&format!("{CO}3 3 1\n1 1\n"));
    assert!(
        l == 3
            && matches!(
                k,
                K::FieldCount {
                    expected: 3,
                    found: 2,
                    ..
                }
            )
    );
    let (l, _, k) = fail("%%MatrixMarket matrix coordinate complex general\n1 1 1\n1 1 2.0\n");
    assert!(
        l == 3
            && matches!(
                k,
                K::FieldCount {
                    expected: 4,
                    found: 3,
                    ..
                }
            )
    );
    let (l, _, k) = fail("%%MatrixMarket matrix coordinate integer general\n1 1 1\n1 1 2.5\n");
    assert!(
        l == 3
            && matches!(
                k,
                K::NotANumber {
                    what: "integer",
                    ..
                }
            )
    );

    // Truncated and extra entries.
    let (l, m, k) = fail(&format!("{CO}3 3 3\n1 1 1\n2 2 2\n"));
    assert!(
        l == 5
            && matches!(
                k,
                K::Truncated {
                    expected: 3,
                    found: 2,
                    ..
                }
            ),
        "{m}"
    );
    let (l, _, k) = fail(&format!("{CO}3 3 1\n1 1 1\n% fine\n2 2 2\n"));
    assert!(l == 5 && matches!(k, K::ExtraData { expected: 1 }));
    let (l, _, k) = fail("%%MatrixMarket matrix array real general\n2 2\n1\n2\n3\n");
    assert!(
        l == 6
            && matches!(
                k,
                K::Truncated {
                    expected: 4,
                    found: 3,
                    ..
                }
            )
    );
    let (l, _, k) = fail("%%MatrixMarket matrix array real symmetric\n2 2\n1\n2\n3\n4\n");
    assert!(l == 6 && matches!(k, K::ExtraData { expected: 3 }));
    let (l, _, k) = fail("%%MatrixMarket matrix array real general\n1 2\n1 2\n");
    assert!(
        l == 3
            && matches!(
                k,
                K::FieldCount {
                    expected: 1,
                    found: 2,
                    ..
                }
            )
    );

    // Symmetry violations.
    let (l, m, k) = fail(&format!("{SY}3 3 2\n1 1 1\n1 2 5\n"));
    assert!(
        l == 4 && matches!(k, K::UpperTriangle { row: 1, col: 2, .. }),
        "{m}"
    );
    let (l, _, k) = fail("%%MatrixMarket matrix coordinate real skew-symmetric\n2 2 1\n1 1 1\n");
    assert!(l == 3 && matches!(k, K::SkewDiagonal { row: 1 }));
    let (l, _, k) = fail("%%MatrixMarket matrix coordinate complex hermitian\n2 2 1\n2 2 1 0.5\n");
    assert!(l == 3 && matches!(k, K::HermitianDiagonal { row: 2, .. }));
    let (l, _, _) = fail("%%MatrixMarket matrix coordinate real hermitian\n2 2 0\n");
    assert_eq!(l, 1);
}

#[test]
fn crlf_and_fortran_exponents_are_accepted() {
    let text = "%%MatrixMarket matrix coordinate real general\r\n2 2 1\r\n2 1 1.5D+02\r\n";
    let m = parse_matrix_market(text, Path::new("x.mtx"))
        .unwrap()
        .data
        .to_dense()
        .into_real()
        .unwrap();
    assert_eq!(m[(1, 0)], 150.0);
}

#[test]
fn missing_file_names_the_path() {
    let e = read_matrix_market("/nonexistent/dir/K.mtx").unwrap_err();
    assert!(matches!(e, IoError::Read { .. }));
    assert!(e.to_string().contains("/nonexistent/dir/K.mtx"), "{e}");
}

#[test]
fn huge_declared_sizes_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("huge.mtx");
    // A 10⁶ × 10⁶ coordinate matrix is fine sparse and refused dense.
    std::fs::write(
        &p,
        "%%MatrixMarket matrix coordinate real general\n1000000 1000000 1\n1000000 1 2.5\n",
    )
    .unwrap();
    let s = read_matrix_market_sparse(&p).unwrap();
    assert_eq!((s.nrows(), s.nnz()), (1_000_000, 1));
    let e = read_matrix_market(&p).unwrap_err();
    assert!(
        matches!(
            e,
            IoError::TooLargeForDense {
                nrows: 1_000_000,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("use the sparse reader"), "{e}");
    // An absurd entry count is a truncation error, not an allocation failure.
    let (l, _, k) =
        fail("%%MatrixMarket matrix coordinate real general\n3 3 1000000000000000\n1 1 1\n");
    assert!(l == 4 && matches!(k, ParseErrorKind::Truncated { found: 1, .. }));
}
