//! The terminal report of `rotorvib run` as a vibration engineer reads it (docs/outputs.md,
//! "Terminal output"): one line per item for every analysis kind, the device-set name whole,
//! the worst channel among those that matter with its level beside its ratio, nouns that agree
//! with their counts, and a warning when a tuned value ends on a bound of its search.

use std::path::Path;
use std::process::Command;

/// Runs the example scenario, edited by `edit`, into `<tmp>/out`: (tmp, standard output).
fn run_example(edit: impl Fn(String) -> String) -> (tempfile::TempDir, String) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let text = std::fs::read_to_string(root.join("example-plant.toml"))
        .unwrap()
        .replace(
            "\"data/example-plant/",
            &format!("\"{}/", root.join("data/example-plant").display()),
        );
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("scenario.toml");
    std::fs::write(&sc, edit(text)).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_rotorvib"))
        .arg("run")
        .arg(&sc)
        .arg("--out")
        .arg(dir.path().join("out"))
        .args(["--threads", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (dir, String::from_utf8_lossy(&o.stdout).into_owned())
}

/// The report lines of `analysis` (they start with its name after the indent).
fn lines_of<'a>(out: &'a str, analysis: &str) -> Vec<&'a str> {
    out.lines()
        .filter(|l| l.split_whitespace().next() == Some(analysis))
        .collect()
}

#[test]
fn every_analysis_kind_has_its_lines_and_the_columns_line_up() {
    let (dir, out) = run_example(|t| t);
    // One line per harmonic record: 3 device sets × 1 load case, each with the set's whole name.
    let h = lines_of(&out, "nb-response");
    assert_eq!(h.len(), 3, "{out}");
    for (line, set) in h.iter().zip(["msa", "davi", "msa+davi"]) {
        let words: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(words[1], "vertical-hub", "{line}");
        assert_eq!(words[2], set, "{line}");
        // The worst channel with its ratio, its level with devices and its nominal level.
        assert!(line.contains("worst cockpit.az ×"), "{line}");
        assert!(line.contains(" m/s^2, nominal "), "{line}");
        assert!(line.contains("PI -") && line.contains(" kg") && line.contains("stable"));
    }
    // Aligned: the ratio column starts at the same place on every harmonic line.
    let at: Vec<usize> = h.iter().map(|l| l.find("worst").unwrap()).collect();
    assert!(at.windows(2).all(|w| w[0] == w[1]), "{h:#?}");
    // One line each for the sweep, the stability analysis and the tuning, one per set for rpm.
    let sweep = lines_of(&out, "floor-sweep");
    assert_eq!(sweep.len(), 1, "{out}");
    assert!(
        sweep[0].contains("sweep 1–100 Hz, 400 points; largest peak "),
        "{}",
        sweep[0]
    );
    let poles = lines_of(&out, "poles");
    assert_eq!(poles.len(), 1, "{out}");
    assert!(
        poles[0].contains("stability: stable, ζmin "),
        "{}",
        poles[0]
    );
    assert!(poles[0].contains("2 rigid-body poles"), "{}", poles[0]);
    let tune = lines_of(&out, "msa-tuning");
    assert_eq!(tune.len(), 1, "{out}");
    assert!(
        tune[0].contains("msa.spring_stiffness_n_per_m = ") && tune[0].contains(" N/m"),
        "{}",
        tune[0]
    );
    let rpm = lines_of(&out, "rotor-speed");
    assert_eq!(rpm.len(), 3, "{out}");
    for l in &rpm {
        assert!(l.contains("rpm 285–315 (11 speeds): worst PI "), "{l}");
    }
    // The folder line counts its files with nouns that agree.
    assert!(out.contains("(6 tables, 3 plots, 1 UFF file)"), "{out}");
    assert!(!out.contains("warning"), "{out}");
    // summary.json carries words, not the program's debug text.
    let summary = std::fs::read_to_string(dir.path().join("out/summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&summary).unwrap();
    let tuning = v["analyses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == "msa-tuning")
        .unwrap();
    assert_eq!(
        tuning["tuning"]["method"], "grid scan and Brent",
        "{tuning}"
    );
    for debug in ["Some(", "None", "{ ", "NelderMead", "Brent {", "::"] {
        assert!(!summary.contains(debug), "`{debug}` in summary.json");
    }
}

#[test]
fn a_tuned_value_on_a_bound_of_its_search_is_warned_about() {
    // The MSA's optimum lies at 61 590 N/m (eq. 13): with the lower bound at 70 000 N/m (and
    // the start inside), J only grows away from it over the range and the search must end on
    // that bound.
    let (_dir, out) = run_example(|t| {
        t.replace(
            "lower = 2.0e4, upper = 2.0e5 }",
            "lower = 7.0e4, upper = 2.0e5, start = 1.0e5 }",
        )
    });
    let warn: Vec<&str> = out.lines().filter(|l| l.contains("warning")).collect();
    assert_eq!(warn.len(), 1, "{out}");
    assert!(
        warn[0].contains(
            "msa-tuning: msa.spring_stiffness_n_per_m ended on its lower bound 70000: the optimum may lie beyond it; widen the bounds"
        ),
        "{}",
        warn[0]
    );
}
