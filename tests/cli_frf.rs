//! End-to-end tests of `rotorvib frf`.

use faer::{Mat, c64};
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rotorvib"))
}

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/data/example-plant")
}

fn frf_args(dir: &Path, out: &Path) -> Vec<String> {
    let d = data();
    let s = |p: PathBuf| p.to_string_lossy().into_owned();
    let _ = dir;
    vec![
        "frf".into(),
        "--a".into(),
        s(d.join("A.mtx")),
        "--b".into(),
        s(d.join("B.mtx")),
        "--c".into(),
        s(d.join("C.mtx")),
        "--d".into(),
        s(d.join("D.mtx")),
        "--input-names".into(),
        s(d.join("inputs.txt")),
        "--output-names".into(),
        s(d.join("outputs.txt")),
        "--out".into(),
        s(out.to_path_buf()),
    ]
}

/// Reads the CSV into (ω, output, input, G).
fn read_csv(path: &Path) -> Vec<(f64, String, String, c64)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "omega_rad_s,output,input,re,im");
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].parse().unwrap(),
                f[1].into(),
                f[2].into(),
                c64::new(f[3].parse().unwrap(), f[4].parse().unwrap()),
            )
        })
        .collect()
}

/// Accelerance of the example plant from its physical description (make_plant.py), computed
/// without the state-space matrices: column j of a = −ω² (K − ω²M + jωβK)⁻¹.
fn accelerance(omega: f64) -> Mat<c64> {
    let m = [900.0, 2500.0, 1200.0, 1800.0, 20.0];
    let springs = [
        (0, 1, 2.0e7),
        (1, 2, 3.0e7),
        (1, 3, 4.0e7),
        (2, 3, 1.5e7),
        (4, 2, 2.0e5),
    ];
    let mut k = Mat::<f64>::zeros(5, 5);
    for (i, j, kk) in springs {
        k[(i, i)] += kk;
        k[(j, j)] += kk;
        k[(i, j)] -= kk;
        k[(j, i)] -= kk;
    }
    let beta = 3.2e-4;
    let dyn_stiff = Mat::<c64>::from_fn(5, 5, |i, j| {
        c64::new(
            k[(i, j)] - if i == j { omega * omega * m[i] } else { 0.0 },
            omega * beta * k[(i, j)],
        )
    });
    let rhs = Mat::<c64>::from_fn(5, 5, |i, j| c64::new(f64::from(i == j), 0.0));
    use faer::linalg::solvers::Solve;
    let x = dyn_stiff.partial_piv_lu().solve(&rhs);
    Mat::from_fn(5, 5, |i, j| x[(i, j)] * (-omega * omega))
}

#[test]
fn frf_of_the_example_plant_matches_its_physical_model() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frf.csv");
    for threads in ["1", "2"] {
        let mut args = frf_args(dir.path(), &out);
        args.extend(["--freq-hz", "1,100,200", "--log", "--threads", threads].map(String::from));
        let o = bin().args(&args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            stdout.contains("path: block-diagonal"),
            "a free-free plant leaves the eigen path: {stdout}"
        );
        let rows = read_csv(&out);
        assert_eq!(rows.len(), 200 * 25);
        let outs = ["gearbox.az", "roof.az", "cockpit.az", "cabin.az", "seat.az"];
        let ins = ["hub.fz", "roof.fz", "cockpit.fz", "cabin.fz", "seat.fz"];
        // Errors relative to each output/input pair's peak over the band.
        let exact: Vec<Mat<c64>> = rows.chunks(25).map(|c| accelerance(c[0].0)).collect();
        let mut peak = [0.0f64; 25];
        for e in &exact {
            for k in 0..25 {
                peak[k] = peak[k].max(e[(k / 5, k % 5)].norm());
            }
        }
        let mut worst = 0.0f64;
        for (chunk, e) in rows.chunks(25).zip(&exact) {
            for (k, r) in chunk.iter().enumerate() {
                let (i, j) = (k / 5, k % 5);
                assert_eq!(r.1, outs[i]);
                assert_eq!(r.2, ins[j]);
                worst = worst.max((r.3 - e[(i, j)]).norm() / peak[k]);
            }
        }
        assert!(worst < 1e-9, "relative error {worst:e}");
    }
}

#[test]
fn omega_file_and_paths_agree() {
    let dir = tempfile::tempdir().unwrap();
    let wfile = dir.path().join("w.txt");
    std::fs::write(&wfile, "# rad/s\n10\n\n157.08\n300.5\n").unwrap();
    let mut results = Vec::new();
    for path in ["hessenberg", "dense-lu"] {
        let out = dir.path().join(format!("{path}.csv"));
        let mut args = frf_args(dir.path(), &out);
        args.extend([
            "--omega-file".into(),
            wfile.to_string_lossy().into_owned(),
            "--path".into(),
            path.into(),
        ]);
        let o = bin().args(&args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        results.push(read_csv(&out));
    }
    // Relative to each channel's largest value over the three frequencies.
    for other in &results[1..] {
        for ch in 0..4 {
            let peak = results[1]
                .iter()
                .skip(ch)
                .step_by(4)
                .map(|r| r.3.norm())
                .fold(0.0, f64::max);
            for (a, b) in results[0].iter().zip(other).skip(ch).step_by(4) {
                assert_eq!(a.0, b.0);
                assert!((a.3 - b.3).norm() <= 1e-10 * peak, "{} vs {}", a.3, b.3);
            }
        }
    }
    assert_eq!(results[0].len(), 3 * 25);
}

fn expect_failure(args: &[String], needle: &str, out: &Path) {
    let o = bin().args(args).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(needle), "expected '{needle}' in: {err}");
    assert!(!out.exists(), "no output file may be written on failure");
    let parent = out.parent().unwrap();
    let leftovers: Vec<_> = std::fs::read_dir(parent)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains("rotorvib-tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn bad_inputs_fail_with_one_clear_message_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frf.csv");
    let with = |extra: &[&str]| {
        let mut a = frf_args(dir.path(), &out);
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    // Malformed Matrix Market: the message names the file and the line.
    let bad = dir.path().join("bad.mtx");
    std::fs::write(
        &bad,
        "%%MatrixMarket matrix array real general\n2 2\n1.0\nx\n0.0\n1.0\n",
    )
    .unwrap();
    let mut args = with(&["--freq-hz", "1,10,5"]);
    args[2] = bad.to_string_lossy().into_owned();
    expect_failure(&args, "bad.mtx: line 4", &out);
    // Wrong dimensions: C does not fit A; the message names the file given for C.
    let c_wrong = dir.path().join("c_wrong.mtx");
    std::fs::write(
        &c_wrong,
        "%%MatrixMarket matrix array real general\n1 3\n1\n2\n3\n",
    )
    .unwrap();
    let mut args = with(&["--freq-hz", "1,10,5"]);
    args[6] = c_wrong.to_string_lossy().into_owned();
    expect_failure(
        &args,
        "c_wrong.mtx: matrix C is 1x3, expected 10 columns",
        &out,
    );
    // The modal kernel cannot be forced on a dense A.
    expect_failure(
        &with(&["--freq-hz", "1,10,5", "--path", "modal"]),
        "block-diagonal",
        &out,
    );
    // Empty range, wrong names count, missing file, a frequency on the rigid-body pole.
    expect_failure(&with(&["--freq-hz", "10,10,5"]), "empty", &out);
    let mut args = with(&["--freq-hz", "1,10,5"]);
    args[12] = "a,b".into();
    expect_failure(&args, "output names: 2 given", &out);
    let mut args = with(&["--freq-hz", "1,10,5"]);
    args[6] = dir
        .path()
        .join("missing.mtx")
        .to_string_lossy()
        .into_owned();
    expect_failure(&args, "missing.mtx", &out);
    expect_failure(&with(&["--freq-hz", "0,10,5"]), "pole", &out);
    let wfile = dir.path().join("w.txt");
    std::fs::write(&wfile, "10\nnan\n").unwrap();
    expect_failure(
        &with(&["--omega-file", &wfile.to_string_lossy()]),
        "w.txt:2",
        &out,
    );
}

#[test]
fn out_that_is_an_input_file_is_refused_and_left_intact() {
    let dir = tempfile::tempdir().unwrap();
    // A copy of the plant, so that the input overwritten by mistake would be ours.
    for f in ["A.mtx", "B.mtx", "C.mtx", "D.mtx"] {
        std::fs::copy(data().join(f), dir.path().join(f)).unwrap();
    }
    let b = dir.path().join("B.mtx");
    let before = std::fs::read(&b).unwrap();
    let s = |p: PathBuf| p.to_string_lossy().into_owned();
    // The same file named through another spelling of its folder.
    let out = dir.path().join(".").join("B.mtx");
    let o = bin()
        .args([
            "frf",
            "--a",
            &s(dir.path().join("A.mtx")),
            "--b",
            &s(b.clone()),
        ])
        .args(["--c", &s(dir.path().join("C.mtx")), "--freq-hz", "1,10,5"])
        .args(["--out", &s(out)])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("B.mtx") && err.contains("--b") && err.contains("input"),
        "{err}"
    );
    assert_eq!(std::fs::read(&b).unwrap(), before);
}

#[test]
fn npy_output_holds_the_same_response_as_the_csv() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("frf.csv");
    let npy = dir.path().join("frf.npy");
    let run = |out: &Path, extra: &[&str]| {
        let o = bin()
            .args(frf_args(dir.path(), out))
            .args(["--freq-hz", "1,60,7", "--log"])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&csv, &[]);
    run(&npy, &["--format", "npy"]);
    let rows = read_csv(&csv);
    let g = rotorvib_io::read_npy(&npy).unwrap();
    let w = rotorvib_io::read_npy(dir.path().join("frf.omega_rad_s.npy")).unwrap();
    assert!(g.complex && !w.complex);
    let (f, p, m) = (g.shape[0], g.shape[1], g.shape[2]);
    assert_eq!(w.shape, vec![f]);
    assert_eq!(rows.len(), f * p * m);
    // The CSV is written in the same order (frequency, output, input), shortest round trip:
    // the two files hold the very same numbers.
    for (k, (om, _, _, v)) in rows.iter().enumerate() {
        assert_eq!(*om, w.data[k / (p * m)]);
        assert_eq!(v.re, g.data[2 * k]);
        assert_eq!(v.im, g.data[2 * k + 1]);
    }
}
