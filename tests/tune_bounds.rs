//! The tuner finds what it evaluates: with damping in the MSA springs the four beater springs of
//! the generic helicopter's example 1 tune to interior values (none on a bound), the reported PI
//! reaches the better optimum, and the harmonic analysis that recomputes J with the tuned values
//! agrees with it.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Copies the example-1 scenario (and the structure it names) into `dir`, with `extra` added to
/// every MSA's params.
fn damped_scenario(dir: &Path, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("scenarios/generic-5-blade-msa.toml")).unwrap();
    let from = "spring_stiffness_n_per_m = 61661.0 }";
    assert_eq!(text.matches(from).count(), 4, "four MSAs in the scenario");
    let text = text.replace(
        from,
        &format!("spring_stiffness_n_per_m = 61661.0, {extra} }}"),
    );
    let data = dir.join("generic-5-blade");
    std::fs::create_dir_all(&data).unwrap();
    for e in std::fs::read_dir(repo().join("scenarios/generic-5-blade")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), data.join(e.file_name())).unwrap();
    }
    let path = dir.join("damped-msa.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn run(extra: &str) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let scenario = damped_scenario(dir.path(), extra);
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_rotorvib"))
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// Checks the tuning of `summary` and returns its PI, %.
fn check(summary: &serde_json::Value) -> f64 {
    let analyses = summary["analyses"].as_array().unwrap();
    let tune = &analyses.iter().find(|a| a["kind"] == "tune").unwrap()["tuning"];
    let params = tune["parameters"].as_array().unwrap();
    assert_eq!(params.len(), 4);
    for p in params {
        let (v, l, u) = (
            p["value"].as_f64().unwrap(),
            p["lower"].as_f64().unwrap(),
            p["upper"].as_f64().unwrap(),
        );
        // Off both bounds by more than 1 % of the range.
        assert!(
            v > l + 0.01 * (u - l) && v < u - 0.01 * (u - l),
            "{} {} = {v} is on a bound [{l}, {u}]",
            p["device"],
            p["name"]
        );
    }
    assert_eq!(tune["converged"], true);
    let pi = tune["pi_percent"].as_f64().unwrap();
    // The harmonic analysis with the tuned devices recomputes the same J.
    let harmonic = analyses.iter().find(|a| a["kind"] == "harmonic").unwrap();
    let record = harmonic["records"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["load_case"] == "vertical")
        .unwrap();
    let (j_tune, j_harm) = (tune["j"].as_f64().unwrap(), record["j"].as_f64().unwrap());
    assert!(
        (j_tune - j_harm).abs() <= 1e-8 * j_tune.abs(),
        "tune J {j_tune} vs harmonic J {j_harm}"
    );
    pi
}

#[test]
fn viscous_damped_msa_springs_tune_off_their_bounds() {
    // 1 % of critical for k = 61661 N/m and the 25 Hz tuning: c ≈ 11.1 N s/m.
    let pi = check(&run("spring_damping_n_s_per_m = 11.1"));
    assert!(pi <= -7.4, "PI {pi} %");
}

#[test]
fn loss_factor_msa_springs_tune_off_their_bounds() {
    let pi = check(&run("spring_loss_factor = 0.01"));
    assert!(pi <= -18.5, "PI {pi} %");
}
