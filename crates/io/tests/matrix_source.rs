//! One matrix reference type for every format: a matrix written in each format and read back
//! through `MatrixSource` is the same matrix, dense and sparse.

use faer::Mat;
use rotorvib_io::{
    MATRIX_FORMATS, Matrix, MatrixFormat, MatrixSource, MatrixSourceError, MmSymmetry, Op4Encoding,
    Op4Precision, Op4Storage, Op4WriteOptions, matrix_source_help, write_mat, write_matrix_market,
    write_op4,
};

fn sample() -> Mat<f64> {
    // A 3 × 3 stiffness-like matrix with zeros, so the sparse reader has structure to keep.
    Mat::from_fn(3, 3, |i, j| match (i as i64 - j as i64).abs() {
        0 => 2.0 + i as f64,
        1 => -1.0,
        _ => 0.0,
    })
}

#[test]
fn every_format_reads_back_the_matrix_written() {
    let dir = tempfile::tempdir().unwrap();
    let k = sample();
    let m = Matrix::Real(k.clone());
    write_matrix_market(dir.path().join("k.mtx"), &m, MmSymmetry::General).unwrap();
    let opts = Op4WriteOptions {
        encoding: Op4Encoding::Ascii,
        storage: Op4Storage::Sparse,
        precision: Op4Precision::Double,
    };
    write_op4(dir.path().join("k.op4"), &[("KAA", &m)], opts).unwrap();
    write_mat(dir.path().join("k.mat"), &[("kaa", &m)]).unwrap();
    for spec in ["k.mtx", "k.op4:KAA", "k.mat:kaa"] {
        let s = MatrixSource::parse(spec).unwrap().resolve(dir.path());
        let Matrix::Real(dense) = s.read().unwrap() else {
            panic!("{spec}: not real")
        };
        let sparse = s.read_sparse_real().unwrap().to_dense();
        for i in 0..3 {
            for j in 0..3 {
                assert_eq!(dense[(i, j)], k[(i, j)], "{spec} dense ({i}, {j})");
                assert_eq!(sparse[(i, j)], k[(i, j)], "{spec} sparse ({i}, {j})");
            }
        }
    }
}

#[test]
fn references_name_their_format_or_say_what_is_missing() {
    assert_eq!(
        MatrixSource::parse("a/B.MTX").unwrap().format,
        MatrixFormat::MatrixMarket
    );
    assert_eq!(
        MatrixSource::parse("k.op4"),
        Err(MatrixSourceError::NameNeeded {
            spec: "k.op4".into(),
            format: "NASTRAN OP4"
        })
    );
    let e = MatrixSource::parse("k.csv").unwrap_err().to_string();
    assert!(
        e.contains("k.csv") && e.contains(&matrix_source_help()),
        "{e}"
    );
    // The help text names every format of the registry.
    for f in &MATRIX_FORMATS {
        assert!(matrix_source_help().contains(f.syntax), "{}", f.name);
    }
}
