//! NASTRAN OP4: hand-written ASCII fixtures, binary files built byte by byte from the format
//! definition, exact round trips over every encoding, storage and type, and malformed files.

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

fn dense_real(m: &Matrix) -> &Mat<f64> {
    m.as_real().expect("a real matrix")
}

fn same_bits(a: &Matrix, b: &Matrix) -> bool {
    let (ca, cb) = (a.to_complex(), b.to_complex());
    matches!(
        (a, b),
        (Matrix::Real(_), Matrix::Real(_)) | (Matrix::Complex(_), Matrix::Complex(_))
    ) && ca.nrows() == cb.nrows()
        && ca.ncols() == cb.ncols()
        && (0..ca.ncols()).all(|j| {
            (0..ca.nrows()).all(|i| {
                ca[(i, j)].re.to_bits() == cb[(i, j)].re.to_bits()
                    && ca[(i, j)].im.to_bits() == cb[(i, j)].im.to_bits()
            })
        })
}

#[test]
fn ascii_fixture_dense_three_matrices() {
    let all = read_op4_full(data("op4_ascii_dense.op4")).unwrap();
    assert_eq!(
        all.iter().map(|m| m.name.as_str()).collect::<Vec<_>>(),
        ["KAA", "MAB", "SGL"]
    );
    let kaa = all[0].data.to_dense();
    let expected = faer::mat![[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]];
    assert!(same_bits(&kaa, &Matrix::Real(expected)));
    assert_eq!(
        (all[0].form, all[0].mtype, all[0].storage),
        (6, Op4Type::RealDouble, Op4Storage::Dense)
    );
    // The chain's stiffness: det = 1 (Sylvester: the leading minors 2, 3, 1 are positive).
    let k = dense_real(&kaa);
    let det = k[(0, 0)] * (k[(1, 1)] * k[(2, 2)] - k[(1, 2)] * k[(2, 1)])
        - k[(0, 1)] * (k[(1, 0)] * k[(2, 2)] - k[(1, 2)] * k[(2, 0)]);
    assert_eq!(det, 1.0);
    let mab = all[1].data.to_dense();
    let mab = mab.as_complex().unwrap();
    assert_eq!((mab.nrows(), mab.ncols()), (2, 1));
    assert_eq!(mab[(0, 0)], c64::new(1.0, 2.0));
    assert_eq!(mab[(1, 0)], c64::new(0.5, -0.25));
    assert_eq!(all[1].mtype, Op4Type::ComplexDouble);
    // Single precision with Fortran `D` exponents.
    let sgl = read_op4_matrix(data("op4_ascii_dense.op4"), "sgl").unwrap();
    assert!(same_bits(
        &sgl,
        &Matrix::Real(faer::mat![[1.5, 0.0], [0.25, -3.0]])
    ));
}

#[test]
fn ascii_fixture_sparse_and_bigmat_give_the_same_matrix() {
    let all = read_op4(data("op4_ascii_sparse.op4")).unwrap();
    let expected = Matrix::Real(faer::mat![
        [1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [0.0, 0.0, 9.0],
        [4.0, 0.0, 0.0]
    ]);
    assert_eq!(all.len(), 2);
    assert_eq!(all[0].0, "SPR");
    assert_eq!(all[1].0, "BIG");
    assert!(same_bits(&all[0].1, &expected));
    assert!(same_bits(&all[1].1, &expected));
    let full = read_op4_full(data("op4_ascii_sparse.op4")).unwrap();
    assert_eq!(full[0].storage, Op4Storage::Sparse);
    assert_eq!(full[1].storage, Op4Storage::Bigmat);
    assert_eq!(full[1].data.nnz(), 4);
}

/// Builds binary OP4 files from the format definition, independently of the writer.
struct Bytes {
    buf: Vec<u8>,
    big: bool,
    /// 4 or 8 bytes per integer.
    int: usize,
}

impl Bytes {
    fn new(big: bool, int: usize) -> Self {
        Self {
            buf: Vec::new(),
            big,
            int,
        }
    }
    fn i32_raw(&self, v: i32) -> [u8; 4] {
        if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    }
    fn int(&self, out: &mut Vec<u8>, v: i64) {
        if self.int == 4 {
            out.extend_from_slice(&self.i32_raw(v as i32));
        } else if self.big {
            out.extend_from_slice(&v.to_be_bytes());
        } else {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    fn f64(&self, out: &mut Vec<u8>, v: f64) {
        out.extend_from_slice(&if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        });
    }
    fn f32(&self, out: &mut Vec<u8>, v: f32) {
        out.extend_from_slice(&if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        });
    }
    /// One Fortran record: length marker, payload, length marker.
    fn record(&mut self, payload: &[u8]) {
        let m = self.i32_raw(payload.len() as i32);
        self.buf.extend_from_slice(&m);
        self.buf.extend_from_slice(payload);
        self.buf.extend_from_slice(&m);
    }
    fn header(&mut self, ncols: i64, nrows: i64, form: i64, mtype: i64, name: &str) {
        let mut p = Vec::new();
        for v in [ncols, nrows, form, mtype] {
            self.int(&mut p, v);
        }
        let width = 2 * self.int;
        p.extend_from_slice(format!("{name:<width$}").as_bytes());
        self.record(&p);
    }
}

#[test]
fn binary_dense_double_built_by_hand_both_byte_orders() {
    for big in [false, true] {
        let mut b = Bytes::new(big, 4);
        // 2×2 [[1, 3], [2, 0]] as type 2: column 1 rows 1–2, column 2 row 1.
        b.header(2, 2, 1, 2, "KXX");
        let mut p = Vec::new();
        b.int(&mut p, 1);
        b.int(&mut p, 1);
        b.int(&mut p, 4); // two doubles = four words
        b.f64(&mut p, 1.0);
        b.f64(&mut p, 2.0);
        b.record(&p);
        let mut p = Vec::new();
        b.int(&mut p, 2);
        b.int(&mut p, 1);
        b.int(&mut p, 2);
        b.f64(&mut p, 3.0);
        b.record(&p);
        let mut p = Vec::new();
        b.int(&mut p, 3);
        b.int(&mut p, 1);
        b.int(&mut p, 2);
        b.f64(&mut p, 1.0);
        b.record(&p);
        let all = parse_op4(&b.buf, Path::new("hand.op4")).unwrap();
        assert_eq!(all.len(), 1);
        assert_eq!(all[0].name, "KXX");
        assert!(
            same_bits(
                &all[0].data.to_dense(),
                &Matrix::Real(faer::mat![[1.0, 3.0], [2.0, 0.0]])
            ),
            "big endian: {big}"
        );
    }
}

#[test]
fn binary_sparse_single_and_bigmat_complex_built_by_hand() {
    // Non-bigmat sparse, type 1 (real single), big endian: 5×2, column 1 rows 2–3 = 0.5, -1.25,
    // row 5 = 8; column 2 empty (not stored).
    let mut b = Bytes::new(true, 4);
    b.header(2, 5, 2, 1, "SSP");
    let mut p = Vec::new();
    b.int(&mut p, 1);
    b.int(&mut p, 0);
    b.int(&mut p, 1 + 2 + 1 + 1); // two string headers, three single words
    b.int(&mut p, (2 + 1) * 65536 + 2);
    b.f32(&mut p, 0.5);
    b.f32(&mut p, -1.25);
    b.int(&mut p, (1 + 1) * 65536 + 5);
    b.f32(&mut p, 8.0);
    b.record(&p);
    let mut p = Vec::new();
    b.int(&mut p, 3);
    b.int(&mut p, 1);
    b.int(&mut p, 1);
    b.f32(&mut p, 1.0);
    b.record(&p);
    // Bigmat, type 4 (complex double), in the same file: 3×1, row 3 = 1 − 2j.
    b.header(1, -3, 2, 4, "ZBG");
    let mut p = Vec::new();
    b.int(&mut p, 1);
    b.int(&mut p, 0);
    b.int(&mut p, 2 + 4);
    b.int(&mut p, 4 + 1);
    b.int(&mut p, 3);
    b.f64(&mut p, 1.0);
    b.f64(&mut p, -2.0);
    b.record(&p);
    let mut p = Vec::new();
    b.int(&mut p, 2);
    b.int(&mut p, 1);
    b.int(&mut p, 2);
    b.f64(&mut p, 1.0);
    b.record(&p);
    let all = parse_op4(&b.buf, Path::new("hand.op4")).unwrap();
    assert_eq!(all[0].mtype, Op4Type::RealSingle);
    assert_eq!(all[0].storage, Op4Storage::Sparse);
    let s = all[0].data.to_dense();
    let s = dense_real(&s);
    assert_eq!(
        (s[(1, 0)], s[(2, 0)], s[(4, 0)], s[(0, 0)], s[(3, 1)]),
        (0.5, -1.25, 8.0, 0.0, 0.0)
    );
    assert_eq!(all[1].storage, Op4Storage::Bigmat);
    let z = all[1].data.to_dense();
    assert_eq!(z.as_complex().unwrap()[(2, 0)], c64::new(1.0, -2.0));
    assert_eq!(z.as_complex().unwrap()[(0, 0)], c64::new(0.0, 0.0));
}

#[test]
fn binary_with_64_bit_integers_built_by_hand() {
    // 8-byte integers and words (header record of 48 bytes): type 2 values take one word.
    let mut b = Bytes::new(false, 8);
    b.header(1, 2, 2, 2, "W64");
    let mut p = Vec::new();
    b.int(&mut p, 1);
    b.int(&mut p, 1);
    b.int(&mut p, 2);
    b.f64(&mut p, 0.1);
    b.f64(&mut p, -7.0);
    b.record(&p);
    let mut p = Vec::new();
    b.int(&mut p, 2);
    b.int(&mut p, 1);
    b.int(&mut p, 1);
    b.f64(&mut p, 1.0);
    b.record(&p);
    let all = parse_op4(&b.buf, Path::new("w64.op4")).unwrap();
    assert_eq!(all[0].name, "W64");
    assert!(same_bits(
        &all[0].data.to_dense(),
        &Matrix::Real(faer::mat![[0.1], [-7.0]])
    ));
}

fn random_sparse_dense(rng: &mut ChaCha8Rng, nrows: usize, ncols: usize, complex: bool) -> Matrix {
    // Runs of non-zeros with gaps, some empty columns, hard values.
    let val = |rng: &mut ChaCha8Rng| -> f64 {
        match rng.random_range(0..8) {
            0 => 5e-324,
            1 => -1.0e-300,
            2 => 1.0e300,
            3 => -0.0,
            _ => rng.random::<f64>() - 0.5,
        }
    };
    let keep = |rng: &mut ChaCha8Rng, j: usize| j % 4 != 3 && rng.random::<f64>() < 0.5;
    if complex {
        let mut m = Mat::<c64>::zeros(nrows, ncols);
        for j in 0..ncols {
            for i in 0..nrows {
                if keep(rng, j) {
                    m[(i, j)] = c64::new(val(rng), val(rng));
                }
            }
        }
        Matrix::Complex(m)
    } else {
        let mut m = Mat::<f64>::zeros(nrows, ncols);
        for j in 0..ncols {
            for i in 0..nrows {
                if keep(rng, j) {
                    m[(i, j)] = val(rng);
                }
            }
        }
        Matrix::Real(m)
    }
}

#[test]
fn round_trips_are_bit_exact_for_every_encoding_storage_and_type() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let a = random_sparse_dense(&mut rng, 9, 8, false);
    let z = random_sparse_dense(&mut rng, 7, 12, true);
    let sym = {
        let b = Mat::<f64>::from_fn(5, 5, |_, _| rng.random::<f64>());
        Matrix::Real(Mat::from_fn(5, 5, |i, j| b[(i.max(j), i.min(j))]))
    };
    let empty = Matrix::Real(Mat::zeros(3, 2));
    let encodings = [
        Op4Encoding::Ascii,
        Op4Encoding::Binary(Endian::Little),
        Op4Encoding::Binary(Endian::Big),
    ];
    let storages = [Op4Storage::Dense, Op4Storage::Sparse, Op4Storage::Bigmat];
    for encoding in encodings {
        for storage in storages {
            let p = dir.path().join("rt.op4");
            let opts = Op4WriteOptions {
                encoding,
                storage,
                precision: Op4Precision::Double,
            };
            write_op4(
                &p,
                &[("A", &a), ("Z", &z), ("SYM", &sym), ("EMPTY", &empty)],
                opts,
            )
            .unwrap();
            let back = read_op4_full(&p).unwrap();
            let names: Vec<&str> = back.iter().map(|m| m.name.as_str()).collect();
            assert_eq!(names, ["A", "Z", "SYM", "EMPTY"]);
            for (m, orig) in back.iter().zip([&a, &z, &sym, &empty]) {
                assert!(
                    same_bits(&m.data.to_dense(), orig),
                    "{encoding:?} {storage:?} {}",
                    m.name
                );
            }
            assert_eq!(back[0].storage, storage, "{encoding:?}");
            assert_eq!(back[0].form, 2);
            assert_eq!(back[2].form, 6, "a symmetric square matrix gets form 6");
            assert_eq!(back[1].mtype, Op4Type::ComplexDouble);
            // Sparse writing of the same matrices gives the same file.
            let q = dir.path().join("rt_sparse.op4");
            let (sa, sz) = (a.to_sparse(), z.to_sparse());
            write_op4_sparse(&q, &[("A", &sa), ("Z", &sz)], opts).unwrap();
            let back = read_op4(&q).unwrap();
            assert!(same_bits(&back[0].1, &a) && same_bits(&back[1].1, &z));
        }
    }
}

#[test]
fn single_precision_round_trips_to_f32() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let a = Mat::<f64>::from_fn(6, 4, |_, _| rng.random::<f64>() * 2e3 - 1e3);
    let z = Mat::<c64>::from_fn(3, 3, |_, _| {
        c64::new(rng.random::<f64>(), -rng.random::<f64>() * 1e-20)
    });
    for encoding in [Op4Encoding::Ascii, Op4Encoding::Binary(Endian::Big)] {
        for storage in [Op4Storage::Dense, Op4Storage::Sparse] {
            let p = dir.path().join("single.op4");
            let opts = Op4WriteOptions {
                encoding,
                storage,
                precision: Op4Precision::Single,
            };
            write_op4(
                &p,
                &[
                    ("A", &Matrix::Real(a.clone())),
                    ("Z", &Matrix::Complex(z.clone())),
                ],
                opts,
            )
            .unwrap();
            let back = read_op4_full(&p).unwrap();
            assert_eq!(back[0].mtype, Op4Type::RealSingle);
            assert_eq!(back[1].mtype, Op4Type::ComplexSingle);
            let ra = back[0].data.to_dense().into_real().unwrap();
            for j in 0..4 {
                for i in 0..6 {
                    assert_eq!(ra[(i, j)], a[(i, j)] as f32 as f64, "{encoding:?}");
                }
            }
            let rz = back[1].data.to_dense();
            let rz = rz.as_complex().unwrap();
            for j in 0..3 {
                for i in 0..3 {
                    assert_eq!(rz[(i, j)].re, z[(i, j)].re as f32 as f64);
                    assert_eq!(rz[(i, j)].im, z[(i, j)].im as f32 as f64);
                }
            }
        }
    }
}

#[test]
fn many_rows_switch_to_bigmat_and_long_strings_are_split() {
    let dir = tempfile::tempdir().unwrap();
    // 70 000 rows cannot be described by (L+1)·65536 + row: the writer must use bigmat.
    let mut t = Triplets::<f64>::new(70_000, 2);
    t.entries
        .extend([(0, 0, 1.0), (69_999, 0, 2.0), (65_536, 1, 3.0)]);
    let big = SparseMatrix::Real(t);
    // A complex column of 20 000 consecutive values is 80 000 words, more than one
    // non-bigmat string can hold.
    let mut z = Triplets::<c64>::new(20_000, 1);
    for i in 0..20_000 {
        z.entries
            .push((i, 0, c64::new(i as f64 + 0.5, -(i as f64))));
    }
    let long = SparseMatrix::Complex(z);
    for encoding in [Op4Encoding::Ascii, Op4Encoding::Binary(Endian::Little)] {
        let p = dir.path().join("big.op4");
        let opts = Op4WriteOptions {
            encoding,
            storage: Op4Storage::Sparse,
            precision: Op4Precision::Double,
        };
        write_op4_sparse(&p, &[("BIG", &big), ("LONG", &long)], opts).unwrap();
        let back = read_op4_full(&p).unwrap();
        assert_eq!(back[0].storage, Op4Storage::Bigmat);
        assert_eq!(back[0].data.compressed(), big.compressed());
        assert_eq!(back[1].storage, Op4Storage::Sparse);
        assert_eq!(back[1].data.compressed(), long.compressed());
        assert_eq!(read_op4_matrix_sparse(&p, "long").unwrap().nnz(), 20_000);
    }
}

#[test]
fn missing_name_lists_the_matrices_present() {
    let e = read_op4_matrix(data("op4_ascii_dense.op4"), "KGG").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, IoError::MatrixNotFound { .. }));
    assert!(
        msg.contains("KGG") && msg.contains("KAA, MAB, SGL") && msg.contains("op4_ascii_dense.op4"),
        "{msg}"
    );
}

#[test]
fn writer_rejects_bad_names_and_values() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("w.op4");
    let m = Matrix::Real(faer::mat![[1.0]]);
    let opts = Op4WriteOptions {
        encoding: Op4Encoding::Ascii,
        storage: Op4Storage::Dense,
        precision: Op4Precision::Double,
    };
    for bad in ["", "TOOLONGNAME", "1K", "K A"] {
        let e = write_op4(&p, &[(bad, &m)], opts).unwrap_err();
        assert!(matches!(e, IoError::InvalidInput { .. }), "{bad}: {e}");
    }
    let nan = Matrix::Real(faer::mat![[f64::INFINITY]]);
    let e = write_op4(&p, &[("K", &nan)], opts).unwrap_err();
    assert!(
        e.to_string()
            .contains("matrix `K`: entry (1, 1) is not finite"),
        "{e}"
    );
    assert!(!p.exists());
}

/// Parses `text` as the ASCII file `bad.op4`; returns the line and the message.
fn ascii_fail(text: &str) -> (usize, String) {
    let e = parse_op4(text.as_bytes(), Path::new("bad.op4")).unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("bad.op4: line "), "{msg}");
    (e.line().unwrap(), msg)
}

const HEAD: &str = "       2       2       1       2KAA     1P,3E23.16\n";

#[test]
fn malformed_ascii_files_name_file_line_and_matrix() {
    // Unknown type code on the header line.
    let (l, m) = ascii_fail(
        "       2       2       1       7KAA     1P,3E23.16\n       3       1       1\n 1.0E+00\n",
    );
    assert!(l == 1 && m.contains("matrix type 7"), "{m}");
    // Non-numeric header field.
    let (l, m) = ascii_fail("       2      xx       1       2KAA     1P,3E23.16\n");
    assert!(l == 1 && m.contains("`xx`"), "{m}");
    // Non-numeric value on line 3, named with its matrix.
    let (l, m) = ascii_fail(&format!(
        "{HEAD}       1       1       1\n 1.00000000000000ZZE+00\n       3       1       1\n 1.0E+00\n"
    ));
    assert!(l == 3 && m.contains("matrix `KAA`"), "{m}");
    // NaN value.
    let (l, m) = ascii_fail(&format!(
        "{HEAD}       1       1       1\n                    NaN\n       3       1       1\n 1.0E+00\n"
    ));
    assert!(l == 3 && m.contains("non-finite"), "{m}");
    // Too few values on a line.
    let (l, m) = ascii_fail(&format!(
        "{HEAD}       1       1       2\n 1.0000000000000000E+00\n       3       1       1\n 1.0E+00\n"
    ));
    assert!(l == 3 && m.contains("expected 2 fields"), "{m}");
    // Column index beyond NCOL + 1.
    let (l, m) = ascii_fail(&format!(
        "{HEAD}       5       1       1\n 1.0000000000000000E+00\n"
    ));
    assert!(l == 2 && m.contains("column index 5 outside 1..=3"), "{m}");
    // Rows beyond NROW: 2 values from row 2 of a 2-row matrix.
    let (l, m) = ascii_fail(&format!(
        "{HEAD}       1       2       2\n 1.0000000000000000E+00 2.0000000000000000E+00\n       3       1       1\n 1.0E+00\n"
    ));
    assert!(l == 2 && m.contains("row index 3 outside 1..=2"), "{m}");
    // Truncated: no end-of-matrix column.
    let (l, m) = ascii_fail(&format!(
        "{HEAD}       1       1       1\n 1.0000000000000000E+00\n"
    ));
    assert!(l == 4 && m.contains("file ends"), "{m}");
    // A sparse string longer than its column.
    let (l, m) = ascii_fail(&format!(
        "{HEAD}       1       0       3\n      327681\n 1.0E+00 2.0E+00\n"
    ));
    assert!(l == 3 && m.contains("runs past"), "{m}");
    // An odd number of words for double precision values.
    let (l, m) = ascii_fail(&format!(
        "{HEAD}       1       0       4\n      262145\n 1.0E+00\n"
    ));
    assert!(l == 3 && m.contains("whole number of values"), "{m}");
    // Second matrix's error names the second matrix.
    let good = std::fs::read_to_string(data("op4_ascii_sparse.op4")).unwrap();
    let broken = good.replace("      196611\n", "      196615\n");
    let (l, m) = ascii_fail(&broken);
    assert!(
        l == 8 && m.contains("matrix `SPR`") && m.contains("row index 7"),
        "{m}"
    );
}

/// Parses binary bytes as `bad.op4`; returns the message.
fn binary_fail(bytes: &[u8]) -> String {
    let e = parse_op4(bytes, Path::new("bad.op4")).unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("bad.op4: record "), "{msg}");
    msg
}

fn small_binary(big: bool) -> Vec<u8> {
    let mut b = Bytes::new(big, 4);
    b.header(1, 2, 2, 2, "KBB");
    let mut p = Vec::new();
    b.int(&mut p, 1);
    b.int(&mut p, 1);
    b.int(&mut p, 4);
    b.f64(&mut p, 1.0);
    b.f64(&mut p, 2.0);
    b.record(&p);
    let mut p = Vec::new();
    b.int(&mut p, 2);
    b.int(&mut p, 1);
    b.int(&mut p, 2);
    b.f64(&mut p, 1.0);
    b.record(&p);
    b.buf
}

#[test]
fn malformed_binary_files_name_file_record_and_matrix() {
    let good = small_binary(false);
    assert_eq!(parse_op4(&good, Path::new("ok.op4")).unwrap().len(), 1);
    // Truncated in the middle of record 2.
    let m = binary_fail(&good[..good.len() - 30]);
    assert!(
        m.contains("record 2 (byte 32)") && m.contains("matrix `KBB`") && m.contains("file ends"),
        "{m}"
    );
    // Trailing marker of record 2 changed.
    let mut bad = good.clone();
    let at = 32 + 4 + 28;
    bad[at..at + 4].copy_from_slice(&29i32.to_le_bytes());
    let m = binary_fail(&bad);
    assert!(
        m.contains("record 2") && m.contains("markers differ"),
        "{m}"
    );
    // Column index 9 in a 1-column matrix.
    let mut bad = good.clone();
    bad[36..40].copy_from_slice(&9i32.to_le_bytes());
    let m = binary_fail(&bad);
    assert!(
        m.contains("record 2") && m.contains("column index 9"),
        "{m}"
    );
    // A NaN value, big endian.
    let mut bad = small_binary(true);
    bad[48..56].copy_from_slice(&f64::NAN.to_be_bytes());
    let m = binary_fail(&bad);
    assert!(m.contains("record 2") && m.contains("non-finite"), "{m}");
    // Word count that disagrees with the record length.
    let mut bad = good.clone();
    bad[44..48].copy_from_slice(&6i32.to_le_bytes());
    let m = binary_fail(&bad);
    assert!(m.contains("declares 6 words"), "{m}");
    // Missing end-of-matrix record.
    let m = binary_fail(&good[..good.len() - 28]);
    assert!(m.contains("record 3") && m.contains("end-of-matrix"), "{m}");
    // Type code 9 in the header record.
    let mut bad = good.clone();
    bad[16..20].copy_from_slice(&9i32.to_le_bytes());
    let m = binary_fail(&bad);
    assert!(
        m.contains("record 1 (byte 0)") && m.contains("matrix type 9"),
        "{m}"
    );
}

#[test]
fn empty_file_is_an_error() {
    let e = parse_op4(b"", Path::new("e.op4")).unwrap_err();
    assert!(e.to_string().contains("e.op4") && e.to_string().contains("empty"));
    let e = parse_op4(b"\n\n", Path::new("e.op4")).unwrap_err();
    assert!(e.to_string().contains("empty"));
}

#[test]
fn repeated_columns_and_overlapping_strings_are_rejected() {
    // Column 1 twice (ASCII): the second one is on line 4.
    let (l, m) = ascii_fail(&format!(
        "{HEAD}       1       1       1\n 1.0000000000000000E+00\n       1       2       1\n 1.0000000000000000E+00\n       3       1       1\n 1.0E+00\n"
    ));
    assert!(l == 4 && m.contains("columns must increase"), "{m}");
    // Two strings of one sparse column that overlap: rows 1–2, then row 2 again.
    let v = |x: &str| format!("{x:>23}");
    let (l, m) = ascii_fail(&format!(
        "{HEAD}       1       0       8\n      327681\n{}{}\n      196610\n{}\n       3       1       1\n{}\n",
        v("1.0E+00"),
        v("2.0E+00"),
        v("3.0E+00"),
        v("1.0E+00")
    ));
    assert!(l == 5 && m.contains("overlaps"), "{m}");
    // Binary: column 1 after column 1.
    let mut b = Bytes::new(false, 4);
    b.header(2, 1, 2, 2, "REP");
    for _ in 0..2 {
        let mut p = Vec::new();
        b.int(&mut p, 1);
        b.int(&mut p, 1);
        b.int(&mut p, 2);
        b.f64(&mut p, 1.0);
        b.record(&p);
    }
    let m = binary_fail(&b.buf);
    assert!(
        m.contains("record 3") && m.contains("matrix `REP`") && m.contains("columns must increase"),
        "{m}"
    );
}
