//! End-to-end tests of `rotorvib run`, `check` and `list` on the example scenario and on
//! small scenarios written by the tests.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rotorvib"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn example() -> PathBuf {
    root().join("scenarios/example-plant.toml")
}

fn run_ok(args: &[&str]) -> String {
    let o = bin().args(args).output().unwrap();
    assert!(
        o.status.success(),
        "rotorvib {args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn run_err(args: &[&str]) -> String {
    let o = bin().args(args).output().unwrap();
    assert!(!o.status.success(), "rotorvib {args:?} should fail");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn record<'a>(s: &'a serde_json::Value, analysis: &str, devices: &[&str]) -> &'a serde_json::Value {
    let a = s["analyses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == analysis)
        .unwrap();
    a["records"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| {
            r["devices"]
                .as_array()
                .unwrap()
                .iter()
                .map(|d| d.as_str().unwrap())
                .collect::<Vec<_>>()
                == devices
        })
        .unwrap()
}

fn ratio(r: &serde_json::Value, channel: &str) -> f64 {
    r["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["channel"] == channel)
        .unwrap()["ratio"]
        .as_f64()
        .unwrap()
}

#[test]
fn example_scenario_runs_twice_and_reproduces_the_device_physics() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    let out_s = out.to_string_lossy().into_owned();
    let ex = example().to_string_lossy().into_owned();
    let stdout = run_ok(&["run", &ex, "--out", &out_s]);
    assert!(stdout.contains("N_b/rev = 25.000 Hz"), "{stdout}");
    // A second run replaces the first.
    run_ok(&["run", &ex, "--out", &out_s, "--threads", "1"]);
    let s = summary(&out);
    assert_eq!(s["scenario"], "example-plant");
    assert_eq!(s["rotor"]["blades"], 5);
    assert!((s["rotor"]["nb_per_rev_hz"].as_f64().unwrap() - 25.0).abs() < 1e-12);
    for f in [
        "nb-response.csv",
        "floor-sweep.csv",
        "poles.csv",
        "msa-tuning.csv",
        "rotor-speed.csv",
        ".rotorvib-results",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }

    // MSA across the strut, tuned by eq. 13 (k_s = 2e7 N/m, m_b = 5 kg, 25 Hz): the strut
    // carries no N_b/rev force, so the airframe sees almost none; only the strut's Rayleigh
    // damping (c = βk_s) is left to transmit.
    let msa = record(&s, "nb-response", &["msa"]);
    for ch in ["cockpit.az", "cabin.az", "seat.az"] {
        assert!(ratio(msa, ch) < 0.02, "{ch}: {}", ratio(msa, ch));
    }
    assert!((msa["added_mass_kg"].as_f64().unwrap() - 5.0).abs() < 1e-12);
    assert!(msa["stability"]["stable"].as_bool().unwrap());

    // DAVI under the seat, tuned by eq. 19 with the seat spring k_s = 2e5 N/m: the seat's
    // acceleration falls below 10 % of its nominal value (the support's damping remains).
    let davi = record(&s, "nb-response", &["davi"]);
    assert!(ratio(davi, "seat.az") < 0.1, "{}", ratio(davi, "seat.az"));
    // The DAVI does not isolate the floor.
    assert!((ratio(davi, "cockpit.az") - 1.0).abs() < 0.05);

    // J and PI are consistent with the sensors (unit weights): J = Σ|z|², PI = (J/J₀ − 1)·100.
    for r in [msa, davi] {
        let j: f64 = r["sensors"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x["with_devices"].as_f64().unwrap().powi(2))
            .sum();
        let j0: f64 = r["sensors"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x["nominal"].as_f64().unwrap().powi(2))
            .sum();
        assert!((r["j"].as_f64().unwrap() - j).abs() <= 1e-12 * j0);
        assert!((r["j0"].as_f64().unwrap() - j0).abs() <= 1e-12 * j0);
        assert!((r["pi_percent"].as_f64().unwrap() - (j / j0 - 1.0) * 100.0).abs() < 1e-9);
    }

    // Numerical tuning of k_b finds the closed-form antiresonance k_b = k_s(√(1 + m_bω²/k_s) − 1).
    let tuning = s["analyses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == "msa-tuning")
        .unwrap();
    let kb = tuning["tuning"]["parameters"][0]["value"].as_f64().unwrap();
    let (ks, mb, w) = (2.0e7f64, 5.0f64, 2.0 * std::f64::consts::PI * 25.0);
    let kb_exact = ks * ((1.0 + mb * w * w / ks).sqrt() - 1.0);
    assert!(
        (kb / kb_exact - 1.0).abs() < 1e-3,
        "k_b = {kb}, eq. 13 gives {kb_exact}"
    );
    assert!(tuning["tuning"]["pi_percent"].as_f64().unwrap() < -99.0);

    // The occupant is a fixture: it is in the baseline, adds no mass, and its body parts are
    // in the sweep; the sweep peaks below N_b/rev near the airframe mode.
    let sweep = s["analyses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == "floor-sweep")
        .unwrap();
    let peaks = sweep["sweep"]["peaks"].as_array().unwrap();
    assert!(peaks.iter().any(|p| p["channel"] == "pilot.head.az"));

    // Head acceleration relative to the cockpit floor (normalize_by, the paper's Fig. 9). The seat
    // is driven by the floor alone, so this transmissibility is a property of the seat and the
    // occupant: the MSA, which only changes the floor's level, leaves it unchanged; the DAVI,
    // tuned to 25 Hz, cuts it by more than an order of magnitude there.
    let csv = std::fs::read_to_string(out.join("floor-sweep.csv")).unwrap();
    let at_25 = |devices: &str| -> f64 {
        csv.lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|f| f[1] == devices && f[3] == "pilot.head.az/cockpit.az")
            .map(|f| (f[2].parse::<f64>().unwrap(), f[6].parse::<f64>().unwrap()))
            .min_by(|a, b| (a.0 - 25.0).abs().total_cmp(&(b.0 - 25.0).abs()))
            .unwrap()
            .1
    };
    let (nominal, with_msa, with_davi) = (at_25("nominal"), at_25("msa"), at_25("davi"));
    assert!(
        (with_msa / nominal - 1.0).abs() < 1e-9,
        "{with_msa} vs {nominal}"
    );
    assert!(with_davi < 0.1 * nominal, "{with_davi} vs {nominal}");

    // Rotor-speed band: at Ω₀ the tuned MSA is at its antiresonance; away from Ω₀ it is less effective.
    let rpm = s["analyses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == "rotor-speed")
        .unwrap();
    let msa_rpm: Vec<(f64, f64)> = rpm["rpm"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["devices"] == "msa")
        .map(|r| {
            (
                r["rpm"].as_f64().unwrap(),
                r["pi_percent"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(msa_rpm.len(), 11);
    let at_nominal = msa_rpm
        .iter()
        .find(|(r, _)| (r - 300.0).abs() < 1e-9)
        .unwrap()
        .1;
    assert!(msa_rpm.iter().all(|&(_, pi)| pi >= at_nominal - 1e-9));
}

#[test]
fn a_state_space_scenario_reproduces_rotorvib_frf() {
    let dir = tempfile::tempdir().unwrap();
    let data = root().join("scenarios/data/example-plant");
    let d = |f: &str| data.join(f).to_string_lossy().into_owned();
    let csv = dir.path().join("frf.csv");
    run_ok(&[
        "frf",
        "--a",
        &d("A.mtx"),
        "--b",
        &d("B.mtx"),
        "--c",
        &d("C.mtx"),
        "--d",
        &d("D.mtx"),
        "--input-names",
        &d("inputs.txt"),
        "--output-names",
        &d("outputs.txt"),
        "--freq-hz",
        "2,60,30",
        "--log",
        "--out",
        &csv.to_string_lossy(),
    ]);
    let scenario = dir.path().join("s.toml");
    std::fs::write(
        &scenario,
        format!(
            r#"
name = "frf-check"
[rotor]
blades = 4
omega_rad_s = 40.0
[plant]
kind = "state-space"
a = "{a}"
b = "{b}"
c = "{c}"
d = "{dd}"
inputs_file = "{inp}"
outputs_file = "{out}"
[[load_cases]]
name = "unit-hub"
forces = [{{ channel = "hub.fz", amplitude = 1.0 }}]
[[analyses]]
name = "sw"
kind = "sweep"
freq_hz = [2.0, 60.0]
points = 30
outputs = ["gearbox.az", "roof.az", "cockpit.az", "cabin.az", "seat.az"]
"#,
            a = d("A.mtx"),
            b = d("B.mtx"),
            c = d("C.mtx"),
            dd = d("D.mtx"),
            inp = dir.path().join("in.csv").to_string_lossy(),
            out = dir.path().join("out.csv").to_string_lossy(),
        ),
    )
    .unwrap();
    std::fs::write(dir.path().join("in.csv"), "name,quantity\nhub.fz,force\nroof.fz,force\ncockpit.fz,force\ncabin.fz,force\nseat.fz,force\n").unwrap();
    std::fs::write(dir.path().join("out.csv"), "gearbox.az,acceleration\nroof.az,acceleration\ncockpit.az,acceleration\ncabin.az,acceleration\nseat.az,acceleration\n").unwrap();
    let out = dir.path().join("res");
    run_ok(&[
        "run",
        &scenario.to_string_lossy(),
        "--out",
        &out.to_string_lossy(),
    ]);
    let frf = std::fs::read_to_string(&csv).unwrap();
    let sweep = std::fs::read_to_string(out.join("sw.csv")).unwrap();
    // frf: omega,output,input,re,im — keep the hub.fz column; sweep: load_case,devices,freq_hz,channel,re,im,abs.
    let a: Vec<(String, f64, f64)> = frf
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(2) == Some("hub.fz"))
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[1].to_string(),
                f[3].parse().unwrap(),
                f[4].parse().unwrap(),
            )
        })
        .collect();
    let b: Vec<(String, f64, f64)> = sweep
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[3].to_string(),
                f[4].parse().unwrap(),
                f[5].parse().unwrap(),
            )
        })
        .collect();
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.0, y.0);
        let scale = x.1.hypot(x.2).max(1e-300);
        assert!(
            (x.1 - y.1).hypot(x.2 - y.2) <= 1e-12 * scale,
            "{x:?} vs {y:?}"
        );
    }
}

fn write_scenario(dir: &Path, name: &str, body: &str) -> PathBuf {
    let data = root().join("scenarios/data/example-plant");
    let p = dir.join(name);
    let text = body.replace("@DATA@", &data.to_string_lossy());
    std::fs::write(&p, text).unwrap();
    p
}

const GOOD: &str = r#"
name = "small"
[rotor]
blades = 5
rpm = 300.0
[plant]
kind = "state-space"
a = "@DATA@/A.mtx"
b = "@DATA@/B.mtx"
c = "@DATA@/C.mtx"
inputs = [
    { name = "hub.fz", quantity = "force" }, { name = "roof.fz", quantity = "force" },
    { name = "cockpit.fz", quantity = "force" }, { name = "cabin.fz", quantity = "force" },
    { name = "seat.fz", quantity = "force" },
]
outputs = [
    { name = "gearbox.az", quantity = "acceleration" }, { name = "roof.az", quantity = "acceleration" },
    { name = "cockpit.az", quantity = "acceleration" }, { name = "cabin.az", quantity = "acceleration" },
    { name = "seat.az", quantity = "acceleration" },
]
[[load_cases]]
name = "v"
forces = [{ channel = "hub.fz", amplitude = 100.0 }]
[[analyses]]
name = "h"
kind = "harmonic"
"#;

#[test]
fn syntax_errors_and_unknown_keys_stop_at_the_first_with_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_scenario(
        dir.path(),
        "a.toml",
        &GOOD.replace("rpm = 300.0", "rpm = 300.0\nrmp = 3"),
    );
    let e = run_err(&["check", &p.to_string_lossy()]);
    assert!(
        e.contains("a.toml:6:1") && e.contains("unknown field `rmp`"),
        "{e}"
    );
    let p = write_scenario(dir.path(), "b.toml", &GOOD.replace("[rotor]", "[rotor"));
    let e = run_err(&["check", &p.to_string_lossy()]);
    assert!(e.contains("b.toml:3:"), "{e}");
}

#[test]
fn validation_reports_every_problem_with_its_place() {
    let dir = tempfile::tempdir().unwrap();
    let bad = GOOD
        .replace("blades = 5", "blades = 1")
        .replace(
            r#"channel = "hub.fz", amplitude = 100.0"#,
            r#"channel = "hub.fx", amplitude = -1.0"#,
        )
        .replace("C.mtx", "missing.mtx")
        .replace(r#"kind = "harmonic""#, r#"kind = "harmonics""#);
    let p = write_scenario(dir.path(), "bad.toml", &bad);
    let e = run_err(&["check", &p.to_string_lossy()]);
    for (line, what) in [
        (4, "a rotor has 2 to 64 blades"),
        (10, "missing.mtx"),
        (23, "no plant input named 'hub.fx'"),
        (23, "amplitude must be finite and non-negative"),
        (26, "unknown kind 'harmonics'"),
    ] {
        assert!(
            e.contains(&format!("bad.toml:{line}:")) && e.contains(what),
            "expected line {line}: {what} in\n{e}"
        );
    }
    assert!(e.contains("5 problems"), "{e}");
}

#[test]
fn device_errors_name_the_device() {
    let dir = tempfile::tempdir().unwrap();
    let with_dev = format!(
        "{GOOD}\n[[devices]]\nname = \"m\"\npreset = \"msa\"\nterminals = [{{ motion = \"gearbox.az\", force = \"hub.fz\" }}, {{ motion = \"roof.fz\", force = \"roof.az\" }}]\nparams = {{ beater_mass_kg = -5.0, spring_stiffness_n_per_m = 1.0e5 }}\n[[devices]]\nname = \"t\"\npreset = \"tmd\"\nterminals = []\n"
    );
    let p = write_scenario(dir.path(), "dev.toml", &with_dev);
    let e = run_err(&["check", &p.to_string_lossy()]);
    assert!(
        e.contains("output 'roof.fz'") || e.contains("no plant output named 'roof.fz'"),
        "{e}"
    );
    assert!(
        e.contains("input 'roof.az'") || e.contains("no plant input named 'roof.az'"),
        "{e}"
    );
    assert!(e.contains("unknown preset 'tmd'"), "{e}");
}

#[test]
fn a_failed_run_leaves_nothing_and_foreign_folders_are_not_touched() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_scenario(dir.path(), "s.toml", GOOD);
    let out = dir.path().join("res");
    // A folder that is not a result folder is refused without --force and left as it was.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let e = run_err(&["run", &p.to_string_lossy(), "--out", &out.to_string_lossy()]);
    assert!(e.contains("not a rotorvib result folder"), "{e}");
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    run_ok(&[
        "run",
        &p.to_string_lossy(),
        "--out",
        &out.to_string_lossy(),
        "--force",
    ]);
    // --force writes into the folder but removes nothing the program did not write.
    assert!(out.join("summary.json").is_file());
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    // A run that fails during the analyses (a sweep through ω = 0, the rigid-body pole) leaves
    // the previous results as they were and no temporary folder.
    let before = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let failing = GOOD.replace(
        r#"kind = "harmonic""#,
        "kind = \"sweep\"\nfreq_hz = [0.0, 10.0]\nlog = false\npoints = 5",
    );
    let p2 = write_scenario(
        dir.path(),
        "s2.toml",
        &failing.replace("name = \"small\"", "name = \"small2\""),
    );
    let e = run_err(&[
        "run",
        &p2.to_string_lossy(),
        "--out",
        &out.to_string_lossy(),
    ]);
    assert!(e.contains("pole"), "{e}");
    assert_eq!(
        std::fs::read_to_string(out.join("summary.json")).unwrap(),
        before
    );
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains("rotorvib-tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn list_shows_presets_and_analyses() {
    let out = run_ok(&["list"]);
    for k in [
        "msa",
        "davi",
        "mva",
        "wan-schimmels",
        "harmonic",
        "sweep",
        "tune",
        "robust-tune",
        "rpm",
        "stability",
    ] {
        assert!(
            out.split_whitespace().any(|w| w == k),
            "{k} missing from:\n{out}"
        );
    }
}

#[test]
fn normalize_by_divides_the_recorded_outputs_too_giving_the_seat_transmissibility() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    run_ok(&[
        "run",
        &example().to_string_lossy(),
        "--out",
        &out.to_string_lossy(),
    ]);
    let text = std::fs::read_to_string(out.join("floor-sweep.csv")).unwrap();
    let mut values = std::collections::HashMap::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (re, im): (f64, f64) = (f[4].parse().unwrap(), f[5].parse().unwrap());
        values.insert(
            (f[1].to_string(), f[2].to_string(), f[3].to_string()),
            (re, im),
        );
    }
    let mut checked = 0;
    let mut davi_at_25 = None;
    for ((dev, freq, ch), &(re, im)) in &values {
        if ch != "seat.az/cockpit.az" {
            continue;
        }
        let (sr, si) = values[&(dev.clone(), freq.clone(), "seat.az".to_string())];
        let (cr, ci) = values[&(dev.clone(), freq.clone(), "cockpit.az".to_string())];
        // (s / c) by hand.
        let d = cr * cr + ci * ci;
        let (qr, qi) = ((sr * cr + si * ci) / d, (si * cr - sr * ci) / d);
        let scale = (qr * qr + qi * qi).sqrt();
        assert!(
            ((re - qr).powi(2) + (im - qi).powi(2)).sqrt() <= 1e-12 * scale.max(1e-300),
            "{dev} {freq}: {re},{im} vs {qr},{qi}"
        );
        checked += 1;
        let f: f64 = freq.parse().unwrap();
        if dev == "davi" && (f - 25.0).abs() < 0.2 {
            davi_at_25 = Some(scale);
        }
    }
    assert!(checked >= 400, "{checked}");
    // The DAVI's antiresonance: the seat moves a small fraction of the floor near N_b/rev.
    let t = davi_at_25.expect("a point near 25 Hz");
    assert!(t < 0.1, "seat/floor near 25 Hz with the DAVI: {t}");
}

#[test]
fn a_rotor_speed_beyond_any_rotor_is_a_validation_error_at_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_scenario(
        dir.path(),
        "fast.toml",
        &GOOD.replace("rpm = 300.0", "rpm = 1e300"),
    );
    let e = run_err(&["check", &p.to_string_lossy()]);
    assert!(
        e.contains("fast.toml:5:") && e.contains("is beyond any rotor (at most 100 000 rpm)"),
        "{e}"
    );
}
