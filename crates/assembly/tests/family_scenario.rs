//! `kind = "family"` plants and the `parameter` analysis, end to end through the library.

use rotorvib_assembly::run::RunOptions;
use rotorvib_assembly::{load_scenario, run};
use std::path::PathBuf;

fn path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/scenarios/family.toml")
}

fn opts() -> RunOptions {
    RunOptions {
        parallelism: rotorvib_ss::Parallelism::Sequential,
    }
}

/// J with the MVA from a harmonic analysis of `text`.
fn harmonic_j(text: &str) -> f64 {
    let model = load_scenario(&path(), text).unwrap();
    let out = run(&model, &opts()).unwrap();
    out.summary.analyses[0].records.as_ref().unwrap()[0].j
}

fn parameter_j(out: &rotorvib_assembly::RunOutput, value: f64) -> f64 {
    out.summary.analyses[1]
        .parameter
        .as_ref()
        .unwrap()
        .iter()
        .find(|r| r.value == value && r.devices == ["mva"])
        .unwrap()
        .j
}

/// The same scenario with one structure as a plain plant.
fn plain(text: &str, file: &str) -> String {
    let start = text.find("[plant]").unwrap();
    let end = text.find("[[load_cases]]").unwrap();
    let cut = text
        .find("[[analyses]]\nname = \"over-stiffness\"")
        .unwrap();
    format!(
        "{}[plant]\nkind = \"structure\"\nstructure = \"structures/family/{file}\"\n\n{}",
        &text[..start],
        &text[end..cut]
    )
}

#[test]
fn the_family_reproduces_its_grid_plants_and_interpolates_between_them() {
    let text = std::fs::read_to_string(path()).unwrap();
    let model = load_scenario(&path(), &text).unwrap();
    assert!(model.warnings.is_empty(), "{:?}", model.warnings);
    let out = run(&model, &opts()).unwrap();
    // At grid values the interpolated response is the grid plant's.
    for (v, file) in [(4.0e7, "hub_4e+07.toml"), (4.2e7, "hub_4.2e+07.toml")] {
        let (a, b) = (parameter_j(&out, v), harmonic_j(&plain(&text, file)));
        assert!((a - b).abs() <= 1e-10 * b, "at {v}: {a} vs {b}");
    }
    // Between grid values: cubic interpolation of G(jω) against the structure built there.
    let (a, b) = (
        parameter_j(&out, 4.05e7),
        harmonic_j(&plain(&text, "hub_4.05e+07.toml")),
    );
    let rel = (a - b).abs() / b;
    assert!(rel < 1e-4, "at 4.05e7: {a} vs {b} ({rel:.2e})");
    // And the family's own value is the plant of every other analysis.
    let nb = out.summary.analyses[0].records.as_ref().unwrap()[0].j;
    assert!((nb - parameter_j(&out, 4.0e7)).abs() <= 1e-10 * nb);
}

#[test]
fn a_coarse_grid_and_values_outside_it_are_warned_about() {
    let text = std::fs::read_to_string(path())
        .unwrap()
        .replace(
            "grid = [3.9e7, 4.0e7, 4.1e7, 4.2e7]",
            "grid = [3.0e7, 4.0e7, 5.0e7]",
        )
        .replace(
            "[[plant.points]]\nkind = \"structure\"\nstructure = \"structures/family/hub_3.9e+07.toml\"\n",
            "[[plant.points]]\nkind = \"structure\"\nstructure = \"structures/family/hub_3e+07.toml\"\n",
        )
        .replace(
            "[[plant.points]]\nkind = \"structure\"\nstructure = \"structures/family/hub_4.1e+07.toml\"\n",
            "",
        )
        .replace("hub_4.2e+07.toml", "hub_5e+07.toml")
        .replace("values = [3.9e7, 4.0e7, 4.05e7, 4.1e7, 4.2e7]", "values = [4.5e7, 6.0e7]");
    let model = load_scenario(&path(), &text).unwrap();
    // The hub-support modes move by more than their half-power bandwidth 2ζω between these
    // grid points: the interpolation's accuracy condition fails, and says so.
    assert!(
        model
            .warnings
            .iter()
            .any(|w| w.contains("more than its half-power bandwidth")),
        "{:?}",
        model.warnings
    );
    let out = run(&model, &opts()).unwrap();
    let recs = out.summary.analyses[1].parameter.as_ref().unwrap();
    let outside = recs.iter().find(|r| r.value == 6.0e7).unwrap();
    assert!(!outside.warnings.is_empty(), "no warning outside the grid");
    assert!(out.report.iter().any(|l| matches!(
        l,
        rotorvib_assembly::run::ReportItem::Warning { message, .. } if message.contains("6")
    )));
    // Mismatched grid and points are an error naming the counts.
    let bad = text.replace("grid = [3.0e7, 4.0e7, 5.0e7]", "grid = [3.0e7, 5.0e7]");
    let e = load_scenario(&path(), &bad).unwrap_err().to_string();
    assert!(
        e.contains("plant.grid has 2 values but 3 [[plant.points]]"),
        "{e}"
    );
}

#[test]
fn robust_tuning_over_the_parameter_minimises_the_worst_j_over_the_grid() {
    let text = std::fs::read_to_string(path()).unwrap();
    let model = load_scenario(&path(), &text).unwrap();
    let out = run(&model, &opts()).unwrap();
    let tuning = out.summary.analyses[2].tuning.as_ref().unwrap();
    assert!(
        tuning
            .objective
            .starts_with("parameter support_stiffness_n_per_m over 4 values"),
        "{}",
        tuning.objective
    );
    // The parameter analysis that follows runs with the tuned stiffness over the same grid.
    let after = out.summary.analyses[3].parameter.as_ref().unwrap();
    let worst = after
        .iter()
        .filter(|r| r.devices == ["mva"])
        .map(|r| r.j)
        .fold(0.0f64, f64::max);
    assert!(
        (tuning.j - worst).abs() <= 1e-9 * worst,
        "{} vs {worst}",
        tuning.j
    );
    // No worse at its worst than the untuned start.
    assert!(tuning.j <= tuning.j_start * (1.0 + 1e-12));
    let before = out.summary.analyses[1].parameter.as_ref().unwrap();
    let worst_before = before
        .iter()
        .filter(|r| {
            r.devices == ["mva"] && model.family.as_ref().unwrap().grid().contains(&r.value)
        })
        .map(|r| r.j)
        .fold(0.0f64, f64::max);
    assert!(
        tuning.j <= worst_before * (1.0 + 1e-12),
        "{} vs {worst_before}",
        tuning.j
    );
}
