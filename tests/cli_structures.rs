//! End-to-end tests of `rotorvib modes` and `rotorvib cb` on the structures in
//! tests/data/structures/.

use faer::Mat;
use rotorvib_io::{
    Endian, Matrix, Op4Encoding, Op4Precision, Op4Storage, Op4WriteOptions, read_matrix_market,
    write_op4,
};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rotorvib"))
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/structures")
        .join(name)
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

fn run(args: &[String]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

fn ok(args: &[String]) {
    let o = run(args);
    assert!(
        o.status.success(),
        "rotorvib {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Runs a command that must fail; returns its stderr.
fn fails(args: &[String]) -> String {
    let o = run(args);
    assert!(!o.status.success(), "rotorvib {args:?} should have failed");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A row of modes.csv.
#[derive(Debug)]
struct Row {
    model: String,
    index: usize,
    freq_hz: f64,
    description: String,
}

fn read_modes(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "model,index,freq_hz,description");
    lines
        .map(|l| {
            let f: Vec<&str> = l.splitn(4, ',').collect();
            Row {
                model: f[0].into(),
                index: f[1].parse().unwrap(),
                freq_hz: f[2].parse().unwrap(),
                description: f[3].trim_matches('"').into(),
            }
        })
        .collect()
}

fn freqs(rows: &[Row], model: &str) -> Vec<f64> {
    let r: Vec<&Row> = rows.iter().filter(|r| r.model == model).collect();
    for (i, row) in r.iter().enumerate() {
        assert_eq!(row.index, i + 1, "{model}: indices run 1, 2, …");
    }
    r.iter().map(|r| r.freq_hz).collect()
}

fn modes(structure: &Path, cb: Option<&str>, out: &Path) -> Vec<Row> {
    let mut a = vec!["modes".to_string(), s(structure), "--out".into(), s(out)];
    if let Some(c) = cb {
        a.push("--cb-modes".into());
        a.push(c.into());
    }
    ok(&a);
    read_modes(out)
}

// The cantilever of cantilever.toml: steel, 1 m, 20 mm (y) × 10 mm (z).
const E: f64 = 210e9;
const RHO: f64 = 7850.0;
const AREA: f64 = 2.0e-4;
const IY: f64 = 0.02 * 0.01 * 0.01 * 0.01 / 12.0;
const IZ: f64 = 0.01 * 0.02 * 0.02 * 0.02 / 12.0;

/// Euler–Bernoulli cantilever: f_i = (β_i L)² / (2π L²) √(EI/(ρA)), β_i L the roots of
/// cos βL cosh βL = −1.
fn cantilever_hz(beta_l: f64, i: f64) -> f64 {
    beta_l * beta_l / (2.0 * PI) * (E * i / (RHO * AREA)).sqrt()
}

/// Roots of 1 + cos x cosh x = 0 by bisection (independent of any tabulated value).
fn cantilever_roots(n: usize) -> Vec<f64> {
    let f = |x: f64| 1.0 + x.cos() * x.cosh();
    (0..n)
        .map(|k| {
            let (mut lo, mut hi) = (k as f64 * PI + 0.5, (k as f64 + 1.0) * PI + 0.5);
            assert!(f(lo) * f(hi) < 0.0);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if f(lo) * f(mid) <= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            0.5 * (lo + hi)
        })
        .collect()
}

#[test]
fn cantilever_modes_match_euler_bernoulli() {
    let dir = tempfile::tempdir().unwrap();
    let rows = modes(
        &data("cantilever.toml"),
        None,
        &dir.path().join("modes.csv"),
    );
    let full = freqs(&rows, "full");
    // 11 nodes, the root clamped: 60 DOFs, all with mass.
    assert_eq!(full.len(), 60);
    let roots = cantilever_roots(3);
    assert!((roots[0] - 1.875_104_068_711_961).abs() < 1e-12);
    // Bending along z (iy) and along y (iz = 4 iy: twice the frequency), merged in order.
    let mut exact: Vec<(f64, &str)> = Vec::new();
    for &r in &roots {
        exact.push((cantilever_hz(r, IY), "tz"));
        exact.push((cantilever_hz(r, IZ), "ty"));
    }
    exact.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Consistent-mass beams converge from above as h⁴; ten elements.
    let tol = [2e-6, 2e-6, 5e-5, 5e-5, 5e-4];
    for (i, &(f_exact, dir)) in exact.iter().take(5).enumerate() {
        let rel = (full[i] - f_exact) / f_exact;
        eprintln!(
            "mode {}: {} Hz, closed form {f_exact} Hz, rel {rel:.2e}",
            i + 1,
            full[i]
        );
        assert!(rel > -1e-12, "mode {} below the closed form", i + 1);
        assert!(rel < tol[i], "mode {}: rel error {rel:e}", i + 1);
        assert!(
            rows[i].description.starts_with(dir),
            "mode {} should be bending along {dir}: {}",
            i + 1,
            rows[i].description
        );
    }
}

#[test]
fn two_halves_assembled_equal_the_whole_beam() {
    let dir = tempfile::tempdir().unwrap();
    let whole = freqs(
        &modes(&data("cantilever.toml"), None, &dir.path().join("a.csv")),
        "full",
    );
    let halves = freqs(
        &modes(&data("two_halves.toml"), None, &dir.path().join("b.csv")),
        "full",
    );
    assert_eq!(whole.len(), halves.len());
    for (a, b) in whole.iter().zip(&halves) {
        assert!((a - b).abs() <= 1e-9 * a, "{a} vs {b}");
    }
}

#[test]
fn craig_bampton_frequencies_are_upper_bounds_decreasing_with_the_mode_count() {
    let dir = tempfile::tempdir().unwrap();
    let counts = [1usize, 2, 5, 10, 20];
    let list = counts.map(|c| c.to_string()).join(",");
    let rows = modes(
        &data("two_halves.toml"),
        Some(&list),
        &dir.path().join("m.csv"),
    );
    let full = freqs(&rows, "full");
    let mut prev: Option<Vec<f64>> = None;
    for n in counts {
        let red = freqs(&rows, &format!("cb-{n}"));
        // One shared boundary node (6 DOFs) plus n modes per component.
        assert_eq!(red.len(), 6 + 2 * n, "cb-{n}");
        for (i, f) in red.iter().enumerate() {
            assert!(
                *f >= full[i] * (1.0 - 1e-10),
                "cb-{n} mode {}: {f} < {}",
                i + 1,
                full[i]
            );
            if let Some(p) = &prev
                && i < p.len()
            {
                assert!(
                    *f <= p[i] * (1.0 + 1e-10),
                    "cb-{n} mode {} rose: {f} > {}",
                    i + 1,
                    p[i]
                );
            }
        }
        prev = Some(red);
    }
    // With 20 modes per half the first three modes are converged.
    let last = prev.unwrap();
    for i in 0..3 {
        let rel = (last[i] - full[i]) / full[i];
        eprintln!("cb-20 mode {}: rel {rel:.2e}", i + 1);
        assert!(rel < 1e-6);
    }
}

/// The chain of chain_k.mtx: five 2 kg masses, 1000 N/m springs.
const K_N_M: f64 = 1000.0;
const M_KG: f64 = 2.0;

#[test]
fn matrix_component_has_the_chain_frequencies_and_one_rigid_mode() {
    let dir = tempfile::tempdir().unwrap();
    let rows = modes(
        &data("chain.toml"),
        Some("1,2,3"),
        &dir.path().join("c.csv"),
    );
    let full = freqs(&rows, "full");
    assert_eq!(full.len(), 5);
    // Free-free chain of n equal masses: ω_j = 2 √(k/m) sin(jπ/(2n)), j = 0…n−1.
    for (j, f) in full.iter().enumerate() {
        let w = 2.0 * (K_N_M / M_KG).sqrt() * (j as f64 * PI / 10.0).sin();
        assert!(
            (2.0 * PI * f - w).abs() < 1e-9 * w.max(1.0),
            "mode {j}: {f} Hz"
        );
    }
    assert!(
        rows[0].description.starts_with("rigid:"),
        "{}",
        rows[0].description
    );
    assert!(!rows[1].description.starts_with("rigid:"));
    for n in [1usize, 2, 3] {
        let red = freqs(&rows, &format!("cb-{n}"));
        assert_eq!(red.len(), 1 + n);
        for i in 1..red.len() {
            assert!(red[i] >= full[i] * (1.0 - 1e-12));
        }
    }
}

fn read_real(path: &Path) -> Mat<f64> {
    match read_matrix_market(path).unwrap() {
        Matrix::Real(m) => m,
        Matrix::Complex(_) => panic!("complex"),
    }
}

fn cb_args(k: &str, m: &str, out: &Path, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = vec![
        "cb".into(),
        "--k".into(),
        k.into(),
        "--m".into(),
        m.into(),
        "--dof-map".into(),
        s(&data("chain_dofs.csv")),
        "--boundary".into(),
        s(&data("chain_boundary.txt")),
        "--out".into(),
        s(out),
    ];
    a.extend(extra.iter().map(|x| x.to_string()));
    a
}

/// fixed_interface_freq.csv as (freq_hz, kept).
fn read_fixed(dir: &Path) -> Vec<(f64, bool)> {
    let text = std::fs::read_to_string(dir.join("fixed_interface_freq.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "index,freq_hz,omega_rad_s,kept");
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[1].parse().unwrap(), f[3] == "1")
        })
        .collect()
}

#[test]
fn cb_writes_the_reduced_model_with_its_modal_block_equal_to_omega_squared() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cb");
    ok(&cb_args(
        &s(&data("chain_k.mtx")),
        &s(&data("chain_m.mtx")),
        &out,
        &["--modes", "2"],
    ));
    for f in [
        "k_reduced.mtx",
        "m_reduced.mtx",
        "transformation.mtx",
        "fixed_interface_freq.csv",
        "reduced_coords.csv",
        "full_coords.csv",
        "effective_mass.csv",
        "check.txt",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let fixed = read_fixed(&out);
    // Interior = grids 2…5 held at grid 1: a fixed-free chain of n = 4 masses,
    // ω_j = 2 √(k/m) sin((2j − 1)π / (2(2n + 1))).
    assert_eq!(fixed.len(), 4);
    for (j, (f, _)) in fixed.iter().enumerate() {
        let w = 2.0 * (K_N_M / M_KG).sqrt() * ((2 * j + 1) as f64 * PI / 18.0).sin();
        assert!((2.0 * PI * f - w).abs() < 1e-10 * w, "mode {}: {f}", j + 1);
    }
    assert_eq!(fixed.iter().filter(|x| x.1).count(), 2);
    let k = read_real(&out.join("k_reduced.mtx"));
    let m = read_real(&out.join("m_reduced.mtx"));
    let t = read_real(&out.join("transformation.mtx"));
    assert_eq!((k.nrows(), k.ncols()), (3, 3));
    assert_eq!((t.nrows(), t.ncols()), (5, 3));
    for q in 0..2 {
        let w2 = (2.0 * PI * fixed[q].0).powi(2);
        assert!(
            (k[(1 + q, 1 + q)] - w2).abs() < 1e-12 * w2,
            "{} vs {w2}",
            k[(1 + q, 1 + q)]
        );
        assert_eq!(k[(0, 1 + q)], 0.0, "K_bq = 0");
        assert_eq!(m[(1 + q, 1 + q)], 1.0, "M_qq = I");
    }
    assert_eq!(k[(1, 2)], 0.0);
    // Tᵀ M T equals the reduced mass (an identity of the transformation, recomputed here).
    let m_full = read_real(&data("chain_m.mtx"));
    let tmt = t.transpose() * &m_full * &t;
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                (tmt[(i, j)] - m[(i, j)]).abs() < 1e-12 * 10.0,
                "TᵀMT ({i},{j})"
            );
        }
    }
    // Rerunning replaces our own folder.
    ok(&cb_args(
        &s(&data("chain_k.mtx")),
        &s(&data("chain_m.mtx")),
        &out,
        &["--cutoff-hz", "5", "--report", "csv"],
    ));
    assert!(out.join("check.csv").is_file());
    assert!(
        !out.join("check.txt").exists(),
        "the previous folder is replaced whole"
    );
    let fixed = read_fixed(&out);
    assert_eq!(fixed.iter().filter(|x| x.1).count(), 2, "modes up to 5 Hz");
}

#[test]
fn cb_reads_op4_like_matrix_market() {
    let dir = tempfile::tempdir().unwrap();
    let k = read_real(&data("chain_k.mtx"));
    let m = read_real(&data("chain_m.mtx"));
    let (km, mm) = (Matrix::Real(k), Matrix::Real(m));
    let reference = dir.path().join("ref");
    ok(&cb_args(
        &s(&data("chain_k.mtx")),
        &s(&data("chain_m.mtx")),
        &reference,
        &["--modes", "3"],
    ));
    let want = read_fixed(&reference);
    for (tag, encoding, storage) in [
        ("ascii", Op4Encoding::Ascii, Op4Storage::Dense),
        (
            "le",
            Op4Encoding::Binary(Endian::Little),
            Op4Storage::Sparse,
        ),
        ("be", Op4Encoding::Binary(Endian::Big), Op4Storage::Bigmat),
    ] {
        let op4 = dir.path().join(format!("chain_{tag}.op4"));
        let opts = Op4WriteOptions {
            encoding,
            storage,
            precision: Op4Precision::Double,
        };
        write_op4(&op4, &[("KAA", &km), ("MAA", &mm)], opts).unwrap();
        let out = dir.path().join(format!("cb_{tag}"));
        ok(&cb_args(
            &format!("{}:KAA", s(&op4)),
            &format!("{}:MAA", s(&op4)),
            &out,
            &["--modes", "3"],
        ));
        let got = read_fixed(&out);
        assert_eq!(got.len(), want.len());
        for (a, b) in got.iter().zip(&want) {
            assert_eq!(a.0, b.0, "{tag}: double precision round-trips bit for bit");
        }
        // A missing matrix name in the OP4 file is an error naming it.
        let err = fails(&cb_args(
            &format!("{}:KXX", s(&op4)),
            &format!("{}:MAA", s(&op4)),
            &dir.path().join("never"),
            &["--modes", "1"],
        ));
        assert!(err.contains("KXX") && err.contains("--k"), "{err}");
    }
}

/// No output folder and no temporary sibling is left behind.
fn nothing_written(dir: &Path) {
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".cb") || n == "cb")
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn cb_input_errors_name_the_file_line_or_argument_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cb");
    let (k, m) = (s(&data("chain_k.mtx")), s(&data("chain_m.mtx")));
    // Missing matrix file.
    let missing = s(&dir.path().join("nope.mtx"));
    let e = fails(&cb_args(&missing, &m, &out, &["--modes", "1"]));
    assert!(e.contains("--k") && e.contains("nope.mtx"), "{e}");
    // A bad boundary file: file and line.
    let bfile = dir.path().join("boundary.txt");
    std::fs::write(&bfile, "# interface\n1 1\n2 17x\n").unwrap();
    let mut a = cb_args(&k, &m, &out, &["--modes", "1"]);
    let bi = a.iter().position(|x| x == "--boundary").unwrap() + 1;
    a[bi] = s(&bfile);
    let e = fails(&a);
    assert!(e.contains("boundary.txt") && e.contains("line 3"), "{e}");
    // An inline boundary naming a DOF that is not in the map.
    a[bi] = "9 1".into();
    let e = fails(&a);
    assert!(e.contains("9.1") || e.contains("dof 9"), "{e}");
    // More modes than the interior has.
    let e = fails(&cb_args(&k, &m, &out, &["--modes", "7"]));
    assert!(e.contains("7 modes") && e.contains("only 4"), "{e}");
    // A bad dof map: file and line.
    let map = dir.path().join("map.csv");
    std::fs::write(&map, "grid,component\n1,1\n2,1\n3,9\n4,1\n5,1\n").unwrap();
    let mut a = cb_args(&k, &m, &out, &["--modes", "1"]);
    let mi = a.iter().position(|x| x == "--dof-map").unwrap() + 1;
    a[mi] = s(&map);
    let e = fails(&a);
    assert!(e.contains("map.csv") && e.contains('4'), "{e}");
    nothing_written(dir.path());
    // A foreign folder is never replaced.
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("precious.txt"), "keep").unwrap();
    let e = fails(&cb_args(&k, &m, &out, &["--modes", "1"]));
    assert!(e.contains("not a rotorvib result folder"), "{e}");
    assert_eq!(
        std::fs::read_to_string(out.join("precious.txt")).unwrap(),
        "keep"
    );
}

/// 1-based line of the first line of `text` containing `pat`.
fn line_of(text: &str, pat: &str) -> usize {
    text.lines().position(|l| l.contains(pat)).expect(pat) + 1
}

#[test]
fn structure_errors_are_all_reported_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(data("cantilever.toml")).unwrap();
    // Syntax: an unknown key stops at the first, with its line.
    let bad = base.replacen("j_m4 = 4.58e-9", "j_m4 = 4.58e-9\nwarp_m6 = 1.0", 1);
    let f = dir.path().join("syntax.toml");
    std::fs::write(&f, &bad).unwrap();
    let out = dir.path().join("m.csv");
    let e = fails(&["modes".into(), s(&f), "--out".into(), s(&out)]);
    assert!(
        e.contains(&format!("syntax.toml:{}:", line_of(&bad, "warp_m6"))),
        "{e}"
    );
    assert!(e.contains("warp_m6"), "{e}");
    // Validation: every problem at once, each with its line.
    let bad = base
        .replacen("nodes = [3, 4]", "nodes = [3, 44]", 1)
        .replacen("e_pa = 210e9", "e_pa = 0.0", 1)
        .replace("components = 123456", "components = 1238")
        .replace("direction = \"z\"\nmeasure", "direction = \"w\"\nmeasure")
        .replace("measure = \"acceleration\"", "measure = \"jerk\"")
        .replace("kind = \"uniform\"", "kind = \"hysteretic\"")
        .replace(
            "component = \"beam\"\nnode = 11\ndirection = \"z\"\n",
            "component = \"bean\"\nnode = 11\ndirection = \"z\"\n",
        )
        + "\n[[components]]\nname = \"airframe\"\nkind = \"matrices\"\nk = \"missing_k.mtx\"\nm = \"missing_m.mtx\"\ndof_map = \"DOFS\"\n[components.cb]\nboundary = \"1 1\"\nmodes = 2\ncutoff_hz = 3.0\n[assembly]\nmatching = \"coordinates\"\n[[assembly.joints]]\na = \"fuselage\"\nnode_a = 99\nb = \"airframe\"\nnode_b = 1\ncomponents = 123\n";
    let bad = bad.replace("DOFS", &s(&data("chain_dofs.csv")));
    let f = dir.path().join("invalid.toml");
    std::fs::write(&f, &bad).unwrap();
    let e = fails(&["modes".into(), s(&f), "--out".into(), s(&out)]);
    let expect = [
        (
            line_of(&bad, "nodes = [3, 44]"),
            "node 44, which is not defined",
        ),
        (line_of(&bad, "e_pa = 0.0"), "e_pa must be positive"),
        (line_of(&bad, "components = 1238"), "spc on node 1"),
        (line_of(&bad, "direction = \"w\""), "`w` is not x, y or z"),
        (line_of(&bad, "measure = \"jerk\""), "measure `jerk`"),
        (line_of(&bad, "hysteretic"), "unknown kind `hysteretic`"),
        (line_of(&bad, "\"bean\""), "unknown component `bean`"),
        (line_of(&bad, "missing_k.mtx"), "missing_k.mtx"),
        (line_of(&bad, "missing_m.mtx"), "missing_m.mtx"),
        (line_of(&bad, "modes = 2"), "not both"),
        (line_of(&bad, "matching = \"coordinates\""), "needs tol_m"),
        (
            line_of(&bad, "\"fuselage\""),
            "joint: unknown component `fuselage`",
        ),
    ];
    for (line, msg) in expect {
        let hit = e
            .lines()
            .any(|l| l.contains(&format!("invalid.toml:{line}:")) && l.contains(msg));
        assert!(hit, "expected `{msg}` at line {line} in:\n{e}");
    }
    assert!(e.contains(&format!("{} problems", expect.len())), "{e}");
    assert!(!out.exists(), "no output on error");
    // --cb-modes on a structure without any [components.cb] table.
    let e = fails(&[
        "modes".into(),
        s(&data("cantilever.toml")),
        "--cb-modes".into(),
        "2".into(),
        "--out".into(),
        s(&out),
    ]);
    assert!(
        e.contains("cantilever.toml") && e.contains("[components.cb]"),
        "{e}"
    );
    let e = fails(&[
        "modes".into(),
        s(&data("two_halves.toml")),
        "--cb-modes".into(),
        "2,x".into(),
        "--out".into(),
        s(&out),
    ]);
    assert!(e.contains("--cb-modes") && e.contains("`x`"), "{e}");
    assert!(!out.exists());
}

/// A free-free chain of `n` masses of `M_KG` joined by `K_N_M` springs, with dashpots
/// (`(i, j, c)`, 1-based DOFs, j = 0 for ground), written as Matrix Market files and a DOF map
/// (grid i, component 1) in `dir`; returns the paths of K, M, C and the map.
fn chain_files(dir: &Path, n: usize, dashpots: &[(usize, usize, f64)]) -> [String; 4] {
    let mut k = format!(
        "%%MatrixMarket matrix coordinate real symmetric\n{n} {n} {}\n",
        2 * n - 1
    );
    for i in 1..=n {
        let d = if i == 1 || i == n { 1.0 } else { 2.0 };
        k += &format!("{i} {i} {}\n", d * K_N_M);
        if i < n {
            k += &format!("{} {i} {}\n", i + 1, -K_N_M);
        }
    }
    let mut m = format!("%%MatrixMarket matrix coordinate real symmetric\n{n} {n} {n}\n");
    for i in 1..=n {
        m += &format!("{i} {i} {M_KG}\n");
    }
    let mut entries: Vec<(usize, usize, f64)> = Vec::new();
    for &(a, b, c) in dashpots {
        entries.push((a, a, c));
        if b > 0 {
            entries.push((b, b, c));
            entries.push((a.max(b), a.min(b), -c));
        }
    }
    let mut c = format!(
        "%%MatrixMarket matrix coordinate real symmetric\n{n} {n} {}\n",
        entries.len()
    );
    for (i, j, v) in entries {
        c += &format!("{i} {j} {v}\n");
    }
    let mut dofs = String::from("grid,component\n");
    for i in 1..=n {
        dofs += &format!("{i},1\n");
    }
    let paths = ["k.mtx", "m.mtx", "c.mtx", "dofs.csv"].map(|f| dir.join(f));
    for (p, text) in paths.iter().zip([k, m, c, dofs]) {
        std::fs::write(p, text).unwrap();
    }
    paths.map(|p| s(&p))
}

/// `rotorvib cb --c` writes the reduced damping beside K̂ and M̂ in the same symmetric Matrix
/// Market form, on the dense path (a 5-mass chain) and on the sparse path (a 2101-mass chain,
/// above the dense limit): read back, it equals `TᵀCT` formed here from the input C and the
/// written transformation to 1e-12, and the sparse path's fixed-interface frequencies are the
/// fixed-free chain's closed form.
#[test]
fn cb_writes_the_reduced_damping_matrix_that_reads_back_as_t_transpose_c_t() {
    for (n, modes) in [(5usize, 2usize), (2101, 30)] {
        let dir = tempfile::tempdir().unwrap();
        let dashpots = [(2, n - 1, 30.0), (n, 0, 10.0), (3, 4, 5.0)];
        let [k, m, c, dofs] = chain_files(dir.path(), n, &dashpots);
        let out = dir.path().join("cb");
        let modes_s = modes.to_string();
        ok(&[
            "cb",
            "--k",
            &k,
            "--m",
            &m,
            "--c",
            &c,
            "--dof-map",
            &dofs,
            "--boundary",
            "1 1",
            "--modes",
            &modes_s,
            "--out",
            &s(&out),
        ]
        .map(String::from));
        let t = read_real(&out.join("transformation.mtx"));
        let cr = read_real(&out.join("c_reduced.mtx"));
        assert_eq!((t.nrows(), t.ncols()), (n, 1 + modes));
        assert_eq!((cr.nrows(), cr.ncols()), (1 + modes, 1 + modes));
        // C T from the dashpot list, then Tᵀ (C T).
        let mut ct = Mat::<f64>::zeros(n, t.ncols());
        for &(a, b, cv) in &dashpots {
            for col in 0..t.ncols() {
                let rel = t[(a - 1, col)] - if b > 0 { t[(b - 1, col)] } else { 0.0 };
                ct[(a - 1, col)] += cv * rel;
                if b > 0 {
                    ct[(b - 1, col)] -= cv * rel;
                }
            }
        }
        let want = t.transpose() * &ct;
        let scale = (0..want.nrows())
            .flat_map(|i| (0..want.ncols()).map(move |j| (i, j)))
            .fold(0.0f64, |a, (i, j)| a.max(want[(i, j)].abs()));
        for i in 0..want.nrows() {
            for j in 0..want.ncols() {
                assert!(
                    (cr[(i, j)] - want[(i, j)]).abs() <= 1e-12 * scale,
                    "n = {n}: C_hat ({i},{j}) {} vs {}",
                    cr[(i, j)],
                    want[(i, j)]
                );
            }
        }
        let check = std::fs::read_to_string(out.join("check.txt")).unwrap();
        assert!(check.contains("c_reduced.mtx"), "{check}");
        let sparse = check
            .lines()
            .any(|l| l.starts_with("solver") && l.contains("sparse:"));
        assert_eq!(sparse, n > 2000, "{check}");
        // Interior: the chain of N = n − 1 masses held at mass 1, fixed-free:
        // ω_j = 2 √(k/m) sin((2j − 1)π / (2(2N + 1))).
        let fixed = read_fixed(&out);
        let big_n = (n - 1) as f64;
        for (j, (f, _)) in fixed.iter().take(modes).enumerate() {
            let w = 2.0
                * (K_N_M / M_KG).sqrt()
                * ((2 * j + 1) as f64 * PI / (2.0 * (2.0 * big_n + 1.0))).sin();
            assert!(
                (2.0 * PI * f - w).abs() < 1e-8 * w,
                "n = {n}, mode {}",
                j + 1
            );
        }
    }
    // Without --c there is no c_reduced.mtx, and a C of the wrong size names both sizes.
    let dir = tempfile::tempdir().unwrap();
    let [k, m, _, dofs] = chain_files(dir.path(), 5, &[(2, 3, 1.0)]);
    let out = dir.path().join("cb");
    ok(&[
        "cb",
        "--k",
        &k,
        "--m",
        &m,
        "--dof-map",
        &dofs,
        "--boundary",
        "1 1",
        "--modes",
        "1",
        "--out",
        &s(&out),
    ]
    .map(String::from));
    assert!(!out.join("c_reduced.mtx").exists());
    let other = tempfile::tempdir().unwrap();
    let [_, _, c6, _] = chain_files(other.path(), 6, &[(2, 3, 1.0)]);
    let e = fails(
        &[
            "cb",
            "--k",
            &k,
            "--m",
            &m,
            "--c",
            &c6,
            "--dof-map",
            &dofs,
            "--boundary",
            "1 1",
            "--modes",
            "1",
            "--out",
            &s(&dir.path().join("never")),
        ]
        .map(String::from),
    );
    assert!(
        e.contains("6×6") && e.contains("5×5") && e.contains("c.mtx"),
        "{e}"
    );
    assert!(!dir.path().join("never").exists());
}

/// Runs `scenario` (in `dir`) into `out` and returns its summary.json.
fn run_summary(scenario: &Path, out: &Path) -> serde_json::Value {
    ok(&["run".into(), s(scenario), "--out".into(), s(out)]);
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// The PI of every record of the `nb-response` analysis, in order.
fn nb_pi(summary: &serde_json::Value) -> Vec<f64> {
    summary["analyses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == "nb-response")
        .unwrap()["records"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["pi_percent"].as_f64().unwrap())
        .collect()
}

/// The shipped seat-damper scenario: its plant carries the seat dampers' full modal damping
/// matrix and residual pseudo-modes, its truncation error at N_b/rev against the full model is
/// below 1e-6, and every N_b/rev PI equals that of the same structure exported with every mode
/// (the file edited here) to 0.05 percentage points, while plain truncation at the same cutoff
/// misses the in-plane MSA's PI by more than 10 points.
#[test]
fn the_seat_damper_scenario_matches_its_untruncated_plant() {
    let work = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let sub = work.path().join("generic-5-blade");
    std::fs::create_dir(&sub).unwrap();
    let scenario = work.path().join("seat-damper.toml");
    std::fs::copy(root.join("generic-5-blade-seat-damper.toml"), &scenario).unwrap();
    let airframe =
        std::fs::read_to_string(root.join("generic-5-blade/airframe-seat-damper.toml")).unwrap();
    let write = |text: &str| {
        std::fs::write(sub.join("airframe-seat-damper.toml"), text).unwrap();
    };
    write(&airframe);
    let shipped = run_summary(&scenario, &work.path().join("shipped"));
    let plant = &shipped["structure_plant"];
    assert_eq!(plant["damping_matrix"], true);
    assert!(plant["residual_pseudo_modes"].as_u64().unwrap() > 0);
    let err = plant["truncation_error"][0]["rel_error"].as_f64().unwrap();
    assert_eq!(plant["truncation_error"][0]["freq_hz"], 25.0);
    assert!(err < 1e-6, "truncation error {err:e}");
    // Every mode kept, no residual vectors: the untruncated plant.
    let export = "cutoff_hz = 100.0\nresidual_vectors = true\n";
    assert!(
        airframe.ends_with(export),
        "the [export] table ends the file"
    );
    let base = &airframe[..airframe.len() - export.len()];
    write(&format!("{base}cutoff_hz = 1.0e6\n"));
    let full = run_summary(&scenario, &work.path().join("full"));
    write(&format!("{base}cutoff_hz = 100.0\n"));
    let plain = run_summary(&scenario, &work.path().join("plain"));
    let (a, b, c) = (nb_pi(&shipped), nb_pi(&full), nb_pi(&plain));
    assert_eq!(a.len(), 6);
    for (x, y) in a.iter().zip(&b) {
        assert!(
            (x - y).abs() < 0.05,
            "PI {x} with residual vectors vs {y} untruncated"
        );
    }
    let worst = c
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(worst > 10.0, "plain truncation is off by only {worst}");
}
