//! Writes the seed corpora of the fuzz targets into `fuzz/seeds/<target>/` (docs/fuzzing.md):
//! the repository's own test files, and OP4 files written by rotorvib's writer in every
//! encoding, storage and precision (the repository holds no binary OP4 file).
//!
//! Run from `fuzz/`: `cargo run --release --bin make_seeds` (no sanitizer flags needed).

use faer::{Mat, c64};
use rotorvib_io::{
    Endian, Matrix, Op4Encoding, Op4Precision, Op4Storage, Op4WriteOptions, write_mat, write_op4,
};
use std::fs;
use std::path::{Path, PathBuf};

fn copy_matching(from: &Path, ext: &str, to: &Path, prefix: &str) {
    let Ok(entries) = fs::read_dir(from) else {
        return;
    };
    let mut names: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
    names.sort();
    for p in names {
        if p.extension().is_some_and(|e| e == ext) {
            let name = format!("{prefix}{}", p.file_name().unwrap().to_string_lossy());
            fs::copy(&p, to.join(name)).expect("copy a seed");
        }
    }
}

fn main() {
    let fuzz = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root = fuzz.join("..");
    let corpus = fuzz.join("seeds");
    let dir = |t: &str| {
        let d = corpus.join(t);
        fs::create_dir_all(&d).expect("corpus folder");
        d
    };

    // Matrix Market: the reader's test files, the example plant, the test structures.
    let mm = dir("matrix_market");
    copy_matching(&root.join("crates/io/tests/data"), "mtx", &mm, "io-");
    copy_matching(&root.join("crates/io/tests/data/mat"), "mtx", &mm, "mat-");
    copy_matching(
        &root.join("scenarios/data/example-plant"),
        "mtx",
        &mm,
        "plant-",
    );
    copy_matching(
        &root.join("tests/data/structures"),
        "mtx",
        &mm,
        "structure-",
    );

    // OP4: a real, a complex and a sparse-looking matrix in every layout.
    let real = Matrix::Real(Mat::from_fn(4, 3, |i, j| {
        if (i + j) % 3 == 0 {
            0.0
        } else {
            (i as f64 + 1.0) * 10f64.powi(j as i32) - 2.5
        }
    }));
    let cplx = Matrix::Complex(Mat::from_fn(3, 3, |i, j| {
        c64::new(
            i as f64 - j as f64,
            if i == j {
                0.0
            } else {
                0.5 * (i + 2 * j) as f64
            },
        )
    }));
    let gappy = Matrix::Real(Mat::from_fn(7, 4, |i, j| {
        if i == j || i == j + 3 {
            1.0 + i as f64
        } else {
            0.0
        }
    }));
    let ascii = dir("op4_ascii");
    let binary = dir("op4_binary");
    copy_matching(&root.join("crates/io/tests/data"), "op4", &ascii, "io-");
    for (enc, tag, out) in [
        (Op4Encoding::Ascii, "ascii", &ascii),
        (Op4Encoding::Binary(Endian::Little), "le", &binary),
        (Op4Encoding::Binary(Endian::Big), "be", &binary),
    ] {
        for (storage, st) in [
            (Op4Storage::Dense, "dense"),
            (Op4Storage::Sparse, "sparse"),
            (Op4Storage::Bigmat, "bigmat"),
        ] {
            for (precision, pr) in [(Op4Precision::Double, "d"), (Op4Precision::Single, "s")] {
                let opts = Op4WriteOptions {
                    encoding: enc,
                    storage,
                    precision,
                };
                let p = out.join(format!("{tag}-{st}-{pr}.op4"));
                write_op4(&p, &[("KAA", &real), ("ZC", &cplx), ("GAP", &gappy)], opts)
                    .expect("write an OP4 seed");
            }
        }
    }

    // MAT-files: scipy's and MATLAB's test files, and one of rotorvib's own writer.
    let mat = dir("mat");
    copy_matching(
        &root.join("crates/io/tests/data/mat"),
        "mat",
        &mat,
        "scipy-",
    );
    copy_matching(
        &root.join("crates/io/tests/data/mat/matlab"),
        "mat",
        &mat,
        "matlab-",
    );
    write_mat(
        mat.join("rotorvib-plant.mat"),
        &[("A", &real), ("Z", &cplx)],
    )
    .expect("write a MAT seed");

    // Scenarios, their relative paths rewritten for the target's file `<root>/fuzz-scenario.toml`.
    let sc = dir("scenario");
    let example = fs::read_to_string(root.join("scenarios/example-plant.toml")).expect("example");
    fs::write(
        sc.join("example-plant.toml"),
        example.replace("\"data/", "\"scenarios/data/"),
    )
    .expect("write a scenario seed");
    for name in ["two_mass_structure.toml", "structure_tma.toml"] {
        let text = fs::read_to_string(root.join("tests/data/scenarios").join(name))
            .expect("test scenario");
        fs::write(
            sc.join(name),
            text.replace("\"structures/", "\"tests/data/scenarios/structures/"),
        )
        .expect("write a scenario seed");
    }
    println!("seeds written under {}", corpus.display());
}
