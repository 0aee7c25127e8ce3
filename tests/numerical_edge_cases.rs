//! Numerical edge cases through the binary, each with a defined behaviour (issue 9). The plants
//! are in `tests/data/edge/`: a 1-DOF oscillator (m = 1 kg, k = 100 N/m) with a normal and a
//! reversed force channel at the same point, damped (c = 0.2 N·s/m) or not. The library-level
//! cases (defective A, ill-conditioned eigenbasis, the rigid-body Jordan block at ω = 0) are in
//! `crates/ss/tests/edge_cases.rs`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rotorvib"))
}

fn edge(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/edge")
        .join(name)
}

fn run(args: &[&str], work: &Path) -> Output {
    bin().args(args).current_dir(work).output().unwrap()
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

#[test]
fn a_device_that_destabilises_the_loop_is_reported_with_its_unstable_poles() {
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("results");
    let o = run(
        &["run", &s(&edge("destabilising.toml")), "--out", &s(&out)],
        work.path(),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "an unstable loop is a result, not an error:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("UNSTABLE"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let nb = summary["analyses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == "nb")
        .unwrap();
    let record = nb["records"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["devices"].as_array().unwrap().len() == 1)
        .unwrap();
    let stability = &record["stability"];
    assert_eq!(stability["stable"], false, "{stability}");
    // m ẍ + c ẋ + (k − K) x = 0 with K = 400 N/m through the reversed channel: the real pole
    // −c/2m + √((c/2m)² + (K − k)/m) = −0.1 + √300.01.
    let expected = -0.1 + 300.01f64.sqrt();
    let poles = stability["unstable_poles"].as_array().unwrap();
    assert_eq!(poles.len(), 1, "{stability}");
    let (re, im) = (poles[0][0].as_f64().unwrap(), poles[0][1].as_f64().unwrap());
    assert!(
        (re - expected).abs() < 1e-9 * expected && im.abs() < 1e-9,
        "unstable pole {re} + {im}j, expected {expected}"
    );
    // The harmonic response of the (unstable) loop still exists at 1 Hz: X = F/(k − K − ω²m + jωc).
    let w = 2.0 * std::f64::consts::PI;
    let x_closed = 1.0 / (100.0f64 - 400.0 - w * w).hypot(0.2 * w);
    let x_open = 1.0 / (100.0f64 - w * w).hypot(0.2 * w);
    let sensor = &record["sensors"][0];
    assert_eq!(sensor["channel"], "x");
    let with = sensor["with_devices"].as_f64().unwrap();
    let nominal = sensor["nominal"].as_f64().unwrap();
    assert!((with / x_closed - 1.0).abs() < 1e-9, "{with} vs {x_closed}");
    assert!(
        (nominal / x_open - 1.0).abs() < 1e-9,
        "{nominal} vs {x_open}"
    );
}

#[test]
fn an_undamped_plant_swept_through_its_natural_frequency_stops_naming_omega_and_the_pole() {
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("results");
    let o = run(
        &["run", &s(&edge("undamped-sweep.toml")), "--out", &s(&out)],
        work.path(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    // ω = 2π · 1.5915494309189535 Hz = 10 rad/s to rounding, on the pole ±10j.
    assert!(
        err.contains("undamped-sweep.toml") && err.contains("pole") && err.contains("1.59154943"),
        "{err}"
    );
    assert!(err.contains("10j") || err.contains("+10"), "{err}");
    assert!(!out.exists());
    assert_eq!(std::fs::read_dir(work.path()).unwrap().count(), 0);
}

#[test]
fn an_ill_posed_loop_at_one_frequency_is_an_error_that_says_so() {
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("results");
    let o = run(
        &["run", &s(&edge("ill-posed.toml")), "--out", &s(&out)],
        work.path(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("ill-posed") && err.contains("20"), "{err}");
    assert!(!out.exists());
}

#[test]
fn a_component_with_an_unrestrained_boundary_set_is_an_error_that_says_so() {
    let work = tempfile::tempdir().unwrap();
    let out = work.path().join("modes.csv");
    let o = run(
        &[
            "modes",
            &s(&edge("unrestrained.toml")),
            "--cb-modes",
            "1",
            "--out",
            &s(&out),
        ],
        work.path(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("pair") && err.contains("singular"),
        "the message must name the component and say K_ii is singular: {err}"
    );
    assert!(!out.exists());
    assert_eq!(std::fs::read_dir(work.path()).unwrap().count(), 0);
}
