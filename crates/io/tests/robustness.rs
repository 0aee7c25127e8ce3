//! User input never panics: thousands of corrupted and truncated files must each give `Ok` or a
//! typed error (seeded, so a failure is reproducible).

use std::path::Path;

use faer::{Mat, c64};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rotorvib_io::*;

fn corrupt(rng: &mut ChaCha8Rng, good: &[u8]) -> Vec<u8> {
    let mut b = good.to_vec();
    match rng.random_range(0..4) {
        0 => b.truncate(rng.random_range(0..good.len())),
        1 => {
            for _ in 0..rng.random_range(1..4) {
                let i = rng.random_range(0..b.len());
                b[i] = rng.random();
            }
        }
        2 => {
            // Digits and signs, which keep ASCII files looking plausible.
            let i = rng.random_range(0..b.len());
            b[i] = b"0123456789-+ .E\n"[rng.random_range(0..16)];
        }
        _ => {
            let i = rng.random_range(0..b.len());
            b.remove(i);
        }
    }
    b
}

#[test]
fn corrupted_op4_files_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let a = Matrix::Real(Mat::from_fn(5, 4, |i, j| {
        if (i + j) % 3 == 0 {
            0.0
        } else {
            (i * 4 + j) as f64 - 7.5
        }
    }));
    let z = Matrix::Complex(Mat::from_fn(3, 3, |i, j| c64::new(i as f64, -(j as f64))));
    let mut files = Vec::new();
    for encoding in [
        Op4Encoding::Ascii,
        Op4Encoding::Binary(Endian::Little),
        Op4Encoding::Binary(Endian::Big),
    ] {
        for storage in [Op4Storage::Dense, Op4Storage::Sparse, Op4Storage::Bigmat] {
            for precision in [Op4Precision::Double, Op4Precision::Single] {
                let p = dir.path().join("g.op4");
                write_op4(
                    &p,
                    &[("A", &a), ("Z", &z)],
                    Op4WriteOptions {
                        encoding,
                        storage,
                        precision,
                    },
                )
                .unwrap();
                files.push(std::fs::read(&p).unwrap());
            }
        }
    }
    let mut errors = 0;
    for k in 0..6000 {
        let good = &files[k % files.len()];
        let bad = corrupt(&mut rng, good);
        if parse_op4(&bad, Path::new("fuzz.op4")).is_err() {
            errors += 1;
        }
    }
    // Most corruptions must be caught (a changed digit in a value is legitimately accepted).
    assert!(
        errors > 3000,
        "only {errors} of 6000 corrupted files were rejected"
    );
}

#[test]
fn corrupted_text_files_never_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(100);
    let mm = [
        "%%MatrixMarket matrix coordinate complex hermitian\n3 3 3\n1 1 4 0\n2 1 1 2\n3 3 5 0\n",
        "%%MatrixMarket matrix array real symmetric\n3 3\n1\n2\n3\n4\n5\n6\n",
        "%%MatrixMarket matrix coordinate pattern general\n2 3 2\n1 1\n2 3\n",
    ];
    let dof = "grid,component\n101,1\n101,2\n102,6\n";
    let uff = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/frf_hand.uff"))
        .unwrap();
    let (mut rejected, mut tried) = ([0usize; 3], [0usize; 3]);
    for k in 0..6000 {
        let src: &[u8] = match k % 5 {
            0..=2 => mm[k % 3].as_bytes(),
            3 => dof.as_bytes(),
            _ => &uff,
        };
        let bad = corrupt(&mut rng, src);
        let text = String::from_utf8_lossy(&bad);
        // Every parser meets every corrupted text (none may panic); the one the source was
        // written for must reject a good share of them with an error.
        let results = [
            parse_matrix_market(&text, Path::new("fuzz.mtx")).is_err(),
            parse_dof_map(&text, Path::new("fuzz.csv")).is_err(),
            parse_uff58(&text, Path::new("fuzz.uff")).is_err(),
        ];
        let own = match k % 5 {
            0..=2 => 0,
            3 => 1,
            _ => 2,
        };
        rejected[own] += usize::from(results[own]);
        tried[own] += 1;
    }
    println!("rejected corrupted files: {rejected:?} of {tried:?}");
    for (name, (r, t)) in ["Matrix Market", "DOF map", "UFF-58"]
        .iter()
        .zip(rejected.iter().zip(&tried))
    {
        assert!(
            *r * 5 >= *t,
            "{name}: only {r} of {t} corrupted files rejected"
        );
    }
    // The uncorrupted sources parse: the rejections come from the corruption.
    for m in mm {
        assert!(parse_matrix_market(m, Path::new("good.mtx")).is_ok());
    }
    assert!(parse_dof_map(dof, Path::new("good.csv")).is_ok());
    assert!(parse_uff58(&String::from_utf8_lossy(&uff), Path::new("good.uff")).is_ok());
}
