//! Cross-check against pyyeti's OP4 reader and writer (and scipy's Matrix Market), run only when
//! `ROTORVIB_PYTHON_CROSSCHECK=1` (needs `pip install pyyeti scipy`); the default test suite
//! needs nothing but Rust.

use std::path::Path;
use std::process::Command;

use rotorvib_io::*;

fn same_bits(a: &Matrix, b: &Matrix) -> bool {
    let (ca, cb) = (a.to_complex(), b.to_complex());
    ca.nrows() == cb.nrows()
        && ca.ncols() == cb.ncols()
        && (0..ca.ncols()).all(|j| {
            (0..ca.nrows()).all(|i| {
                ca[(i, j)].re.to_bits() == cb[(i, j)].re.to_bits()
                    && ca[(i, j)].im.to_bits() == cb[(i, j)].im.to_bits()
            })
        })
}

fn python(script: &Path, mode: &str, dir: &Path) {
    let out = Command::new(std::env::var("PYTHON").unwrap_or_else(|_| "python3".into()))
        .arg(script)
        .arg(mode)
        .arg(dir)
        .output()
        .expect("python3 runs");
    println!("{}", String::from_utf8_lossy(&out.stdout));
    assert!(
        out.status.success(),
        "python {mode} failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn pyyeti_and_rotorvib_read_each_others_op4_files() {
    if std::env::var("ROTORVIB_PYTHON_CROSSCHECK").as_deref() != Ok("1") {
        println!(
            "skipped: set ROTORVIB_PYTHON_CROSSCHECK=1 (with pyyeti and scipy installed) to cross-check OP4 against pyyeti"
        );
        return;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/crosscheck_pyyeti.py");
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();

    // pyyeti writes, rotorvib reads; scipy's .mtx of the same matrices is the reference.
    python(&script, "write", d);
    let names = ["real", "cplx", "sym", "sprs"];
    let mut reference = Vec::new();
    for n in names {
        reference.push((n, read_matrix_market(d.join(format!("{n}.mtx"))).unwrap()));
    }
    let mut checked = 0;
    for entry in std::fs::read_dir(d).unwrap() {
        let p = entry.unwrap().path();
        let fname = p.file_name().unwrap().to_string_lossy().to_string();
        if !(fname.starts_with("py_") && fname.ends_with(".op4")) {
            continue;
        }
        let all = read_op4_full(&p).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(all.len(), names.len(), "{fname}");
        for m in &all {
            let (_, r) = reference
                .iter()
                .find(|(n, _)| m.name.eq_ignore_ascii_case(n))
                .unwrap();
            assert!(same_bits(&m.data.to_dense(), r), "{fname}: {}", m.name);
            checked += 1;
        }
        if fname.contains("nonbigmat") {
            assert!(
                all.iter().all(|m| m.storage == Op4Storage::Sparse),
                "{fname}"
            );
        } else if fname.contains("bigmat") {
            assert!(
                all.iter().all(|m| m.storage == Op4Storage::Bigmat),
                "{fname}"
            );
        }
    }
    assert_eq!(checked, 7 * names.len());

    // rotorvib writes (every encoding and storage), pyyeti reads; our .mtx is the reference.
    for (n, m) in &reference {
        std::fs::remove_file(d.join(format!("{n}.mtx"))).unwrap();
        write_matrix_market(d.join(format!("{n}.mtx")), m, MmSymmetry::General).unwrap();
    }
    let items: Vec<(&str, &Matrix)> = reference.iter().map(|(n, m)| (*n, m)).collect();
    for (tag, encoding) in [
        ("ascii", Op4Encoding::Ascii),
        ("le", Op4Encoding::Binary(Endian::Little)),
        ("be", Op4Encoding::Binary(Endian::Big)),
    ] {
        for (stag, storage) in [
            ("dense", Op4Storage::Dense),
            ("sparse", Op4Storage::Sparse),
            ("bigmat", Op4Storage::Bigmat),
        ] {
            let opts = Op4WriteOptions {
                encoding,
                storage,
                precision: Op4Precision::Double,
            };
            write_op4(d.join(format!("rs_{tag}_{stag}.op4")), &items, opts).unwrap();
        }
    }
    python(&script, "read", d);

    // rotorvib writes UFF-58 FRFs, pyuff (when installed) reads them.
    let mut table = CsvTable::new(["record", "freq_hz", "re", "im"]);
    let mut records = Vec::new();
    for k in 0..2 {
        let f: Vec<f64> = (0..50)
            .map(|i| 1.0 + 2.0 * i as f64 + 0.123_456 * k as f64)
            .collect();
        let h: Vec<c64> = f
            .iter()
            .map(|&fh| {
                let w = 2.0 * std::f64::consts::PI * fh;
                c64::new(-w * w, 0.0) / c64::new(4.0e4 - 1.5 * w * w, 2.0 * w)
            })
            .collect();
        for (fh, v) in f.iter().zip(&h) {
            table.rows.push(vec![
                CsvCell::Int(k),
                CsvCell::Real(*fh),
                CsvCell::Real(v.re),
                CsvCell::Real(v.im),
            ]);
        }
        records.push(Uff58Record {
            id_lines: [
                format!("ckpt{}.az / hub.fz", k + 1),
                "rotorvib".into(),
                "NONE".into(),
                "NONE".into(),
                "NONE".into(),
            ],
            function_type: FunctionType::FrequencyResponse,
            function_id: k as i32 + 1,
            version: 0,
            load_case: 0,
            response_entity: format!("ckpt{}", k + 1),
            response_node: 7 + k,
            response_direction: UffDirection::PLUS_Z,
            reference_entity: "hub".into(),
            reference_node: 100,
            reference_direction: UffDirection::from_code(-3).unwrap(),
            abscissa: Uff58Axis::frequency_hz(),
            ordinate: Uff58Axis::acceleration_m_s2(),
            denominator: Uff58Axis::force_n(),
            z_axis: Uff58Axis::none(),
            z_value: 0.0,
            freq_hz: f,
            values: h,
        });
    }
    write_uff58(d.join("rs_frf.uff"), &records).unwrap();
    write_csv(d.join("rs_frf.csv"), &table).unwrap();
    python(&script, "uff", d);
}
