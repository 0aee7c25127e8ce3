//! The scenario objective end to end: ISO 2631-1 frequency weighting of the sensors and the
//! parameter cost R (J = Σ wᵢ|hᵢ(ω) zᵢ|² + Σ r_k (g_k/g_ref)²), checked against an independent
//! evaluation from the reported amplitudes, and robust tuning over a rotor-speed band.

use rotorvib_objective::Iso2631Weighting;
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rotorvib"))
}

fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/data/example-plant")
}

/// The example plant with the pilot, an MSA and a DAVI; `extra` is appended.
fn scenario(dir: &Path, name: &str, sensors: &str, extra: &str) -> PathBuf {
    let text = format!(
        r#"
name = "{name}"
[rotor]
blades = 5
rpm = 300.0
[plant]
kind = "state-space"
a = "@DATA@/A.mtx"
b = "@DATA@/B.mtx"
c = "@DATA@/C.mtx"
d = "@DATA@/D.mtx"
inputs = [
    {{ name = "hub.fz", quantity = "force" }}, {{ name = "roof.fz", quantity = "force" }},
    {{ name = "cockpit.fz", quantity = "force" }}, {{ name = "cabin.fz", quantity = "force" }},
    {{ name = "seat.fz", quantity = "force" }},
]
outputs = [
    {{ name = "gearbox.az", quantity = "acceleration" }}, {{ name = "roof.az", quantity = "acceleration" }},
    {{ name = "cockpit.az", quantity = "acceleration" }}, {{ name = "cabin.az", quantity = "acceleration" }},
    {{ name = "seat.az", quantity = "acceleration" }},
]
[[load_cases]]
name = "vertical-hub"
forces = [{{ channel = "hub.fz", amplitude = 1255.0 }}]
{sensors}
[[devices]]
name = "pilot"
preset = "wan-schimmels"
terminals = [{{ motion = "seat.az", force = "seat.fz" }}]
[[devices]]
name = "msa"
preset = "msa"
terminals = [{{ motion = "gearbox.az", force = "hub.fz" }}, {{ motion = "roof.az", force = "roof.fz" }}]
params = {{ beater_mass_kg = 5.0, spring_stiffness_n_per_m = 61590.0 }}
[[device_sets]]
name = "msa"
devices = ["msa"]
{extra}
"#
    )
    .replace("@DATA@", &data().to_string_lossy());
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

fn run(p: &Path, out: &Path) -> serde_json::Value {
    let o = bin()
        .args(["run", &p.to_string_lossy(), "--out", &out.to_string_lossy()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn check_err(p: &Path) -> String {
    let o = bin()
        .args(["check", &p.to_string_lossy()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn analysis<'a>(s: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    s["analyses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == name)
        .unwrap()
}

fn with_msa(a: &serde_json::Value) -> &serde_json::Value {
    a["records"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["devices"] == serde_json::json!(["msa"]))
        .unwrap()
}

/// Σ wᵢ |hᵢ|² |zᵢ|² from the reported peak amplitudes.
fn j_from(
    record: &serde_json::Value,
    field: &str,
    weights: &[(&str, f64, Option<Iso2631Weighting>)],
) -> f64 {
    let omega = 2.0 * std::f64::consts::PI * record["freq_hz"].as_f64().unwrap();
    record["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let (_, w, iso) = weights
                .iter()
                .find(|(ch, _, _)| s["channel"] == *ch)
                .unwrap();
            let h = iso.map_or(1.0, |f| f.filter().magnitude(omega));
            w * (h * s[field].as_f64().unwrap()).powi(2)
        })
        .sum()
}

const SENSORS: &str = r#"
[[sensors]]
channel = "cockpit.az"
weight = 2.0
[[sensors]]
channel = "cabin.az"
iso_weighting = "none"
[[sensors]]
channel = "seat.az"
iso_weighting = "Wk"
"#;

#[test]
fn iso_weighting_and_parameter_costs_enter_j_as_the_formula_says() {
    let dir = tempfile::tempdir().unwrap();
    let extra = r#"
[objective]
iso_weighting = "seated"
[[objective.parameter_costs]]
device = "msa"
parameter = "beater_mass_kg"
weight = 0.25
reference = 10.0
[[analyses]]
name = "h"
kind = "harmonic"
"#;
    let p = scenario(dir.path(), "iso", SENSORS, extra);
    let s = run(&p, &dir.path().join("out"));
    let r = with_msa(analysis(&s, "h"));
    // cockpit.az: z axis, acceleration, no own weighting → Wk from "seated"; cabin.az opts out.
    let w = [
        ("cockpit.az", 2.0, Some(Iso2631Weighting::Wk)),
        ("cabin.az", 1.0, None),
        ("seat.az", 1.0, Some(Iso2631Weighting::Wk)),
    ];
    let j0 = j_from(r, "nominal", &w);
    let cost = 0.25 * (5.0f64 / 10.0).powi(2);
    let j = j_from(r, "with_devices", &w) + cost;
    let (rj, rj0) = (r["j"].as_f64().unwrap(), r["j0"].as_f64().unwrap());
    assert!((rj0 - j0).abs() <= 1e-9 * j0, "j0 {rj0} vs {j0}");
    assert!((rj - j).abs() <= 1e-9 * j, "j {rj} vs {j}");
    let pi = (j / j0 - 1.0) * 100.0;
    assert!((r["pi_percent"].as_f64().unwrap() - pi).abs() < 1e-7);
    // The weighting is not 1 there: ISO 2631-1 Table 3 lists Wk = 0.512 at 25 Hz.
    let wk25 = Iso2631Weighting::Wk
        .filter()
        .magnitude(2.0 * std::f64::consts::PI * 25.0);
    assert!((wk25 - 0.512).abs() < 2e-3, "Wk(25 Hz) = {wk25}");
}

#[test]
fn a_parameter_cost_on_the_tuned_stiffness_moves_the_optimum_down() {
    let dir = tempfile::tempdir().unwrap();
    let tune = r#"
[[analyses]]
name = "t"
kind = "tune"
device_set = "msa"
tune = [{ device = "msa", parameter = "spring_stiffness_n_per_m", lower = 2.0e4, upper = 2.0e5 }]
[[analyses]]
name = "after"
kind = "harmonic"
"#;
    let free = run(
        &scenario(dir.path(), "free", SENSORS, tune),
        &dir.path().join("free-out"),
    );
    // A cost that equals J₀ at twice the free optimum's stiffness.
    let k_free = analysis(&free, "t")["tuning"]["parameters"][0]["value"]
        .as_f64()
        .unwrap_or_else(|| panic!("{}", analysis(&free, "t")));
    let j0 = analysis(&free, "t")["tuning"]["j0"].as_f64().unwrap();
    let costed = format!(
        "[[objective.parameter_costs]]\ndevice = \"msa\"\nparameter = \"spring_stiffness_n_per_m\"\nweight = {j0}\nreference = {}\n{tune}",
        2.0 * k_free
    );
    let s = run(
        &scenario(dir.path(), "costed", SENSORS, &costed),
        &dir.path().join("costed-out"),
    );
    let t = &analysis(&s, "t")["tuning"];
    let k = t["parameters"][0]["value"].as_f64().unwrap();
    assert!(k < k_free, "cost should lower k_b: {k} vs free {k_free}");
    // The reported J at the optimum is the response part plus the cost, recomputed from the
    // harmonic analysis that follows (it runs with the tuned value).
    let after = with_msa(analysis(&s, "after"));
    let w = [
        ("cockpit.az", 2.0, None),
        ("cabin.az", 1.0, None),
        ("seat.az", 1.0, Some(Iso2631Weighting::Wk)),
    ];
    let j = j_from(after, "with_devices", &w) + j0 * (k / (2.0 * k_free)).powi(2);
    let tj = t["j"].as_f64().unwrap();
    assert!((tj - j).abs() <= 1e-8 * j, "tuned j {tj} vs recomputed {j}");
    assert!((after["j"].as_f64().unwrap() - j).abs() <= 1e-8 * j);
}

#[test]
fn a_cost_on_an_untuned_parameter_is_charged_alike_by_tune_and_harmonic() {
    // The cost sits on the beater mass (5 kg, not tuned): a constant of the search that both the
    // tuning and the harmonic re-evaluation at the optimum must include once.
    let dir = tempfile::tempdir().unwrap();
    let extra = r#"
[[objective.parameter_costs]]
device = "msa"
parameter = "beater_mass_kg"
weight = 0.5
reference = 4.0
[[analyses]]
name = "t"
kind = "tune"
device_set = "msa"
tune = [{ device = "msa", parameter = "spring_stiffness_n_per_m", lower = 2.0e4, upper = 2.0e5 }]
[[analyses]]
name = "after"
kind = "harmonic"
"#;
    let s = run(
        &scenario(dir.path(), "untuned-cost", SENSORS, extra),
        &dir.path().join("out"),
    );
    let t = &analysis(&s, "t")["tuning"];
    let after = with_msa(analysis(&s, "after"));
    let w = [
        ("cockpit.az", 2.0, None),
        ("cabin.az", 1.0, None),
        ("seat.az", 1.0, Some(Iso2631Weighting::Wk)),
    ];
    let cost = 0.5 * (5.0f64 / 4.0).powi(2);
    let j = j_from(after, "with_devices", &w) + cost;
    let j0 = j_from(after, "nominal", &w);
    for (what, v) in [("tune", t), ("harmonic", after)] {
        let (vj, vj0) = (v["j"].as_f64().unwrap(), v["j0"].as_f64().unwrap());
        assert!(
            (vj - j).abs() <= 1e-8 * j,
            "{what}: j {vj} vs recomputed {j}"
        );
        assert!((vj0 - j0).abs() <= 1e-9 * j0, "{what}: j0 {vj0} vs {j0}");
        let pi = (j / j0 - 1.0) * 100.0;
        let vpi = v["pi_percent"].as_f64().unwrap();
        assert!((vpi - pi).abs() <= 1e-6, "{what}: PI {vpi} vs {pi}");
    }
}

#[test]
fn robust_tuning_over_the_rotor_speed_band_is_no_worse_than_the_point_optimum_at_its_worst() {
    let dir = tempfile::tempdir().unwrap();
    let extra = r#"
[[analyses]]
name = "point"
kind = "tune"
device_set = "msa"
tune = [{ device = "msa", parameter = "spring_stiffness_n_per_m", lower = 2.0e4, upper = 2.0e5 }]
[[analyses]]
name = "band-at-point-optimum"
kind = "rpm"
speed_band_percent = 5.0
samples = 11
[[analyses]]
name = "robust"
kind = "robust-tune"
device_set = "msa"
speed_band_percent = 5.0
samples = 11
tune = [{ device = "msa", parameter = "spring_stiffness_n_per_m", lower = 2.0e4, upper = 2.0e5 }]
[[analyses]]
name = "band-at-robust-optimum"
kind = "rpm"
speed_band_percent = 5.0
samples = 11
"#;
    let s = run(
        &scenario(dir.path(), "robust", SENSORS, extra),
        &dir.path().join("out"),
    );
    let worst = |name: &str| {
        analysis(&s, name)["rpm"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["devices"] == "msa")
            .map(|r| r["j"].as_f64().unwrap())
            .fold(0.0f64, f64::max)
    };
    let (w_point, w_robust) = (
        worst("band-at-point-optimum"),
        worst("band-at-robust-optimum"),
    );
    let robust = &analysis(&s, "robust")["tuning"];
    // The robust optimum minimises the worst J over the same 11 speeds the rpm analysis samples.
    assert!(
        w_robust <= w_point * (1.0 + 1e-9),
        "{w_robust} vs {w_point}"
    );
    let rj = robust["j"].as_f64().unwrap();
    assert!(
        (rj - w_robust).abs() <= 1e-8 * w_robust,
        "{rj} vs {w_robust}"
    );
    // The point optimum is the best at Ω₀, so its k_b differs from the band's.
    let kp = analysis(&s, "point")["tuning"]["parameters"][0]["value"]
        .as_f64()
        .unwrap();
    let kr = robust["parameters"][0]["value"].as_f64().unwrap();
    assert!((kp - kr).abs() > 1e-6 * kp, "{kp} vs {kr}");
}

#[test]
fn objective_errors_name_their_entry_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let sensors = r#"
[[sensors]]
channel = "cockpit.az"
iso_weighting = "Wz"
"#;
    let extra = r#"
[objective]
iso_weighting = "standing"
[[objective.parameter_costs]]
device = "msa"
parameter = "mass_kg"
weight = -1.0
reference = 0.0
[[objective.parameter_costs]]
device = "pilot"
parameter = "beater_mass_kg"
weight = 1.0
reference = 1.0
"#;
    let p = scenario(dir.path(), "bad", sensors, extra);
    let e = check_err(&p);
    for what in [
        "iso_weighting 'Wz' is not one of Wk, Wd, Wc, We, Wj, Wf, none",
        "[objective] iso_weighting 'standing' is not none or seated",
        "device 'msa' has no parameter 'mass_kg'",
        "weight must be finite and non-negative, got -1",
        "reference must be finite and positive, got 0",
        "device 'pilot' is a fixture",
    ] {
        assert!(e.contains(what), "expected '{what}' in\n{e}");
    }
    assert!(e.contains("bad.toml:"), "{e}");
}

/// A 1-DOF primary (m = 1 kg, 20 Hz, ζ = 2 %) whose one coordinate is measured six ways:
/// displacement, velocity, acceleration, and the same as a rotation, an angular velocity and an
/// angular acceleration, with a force and a moment input on it (the same B column). A TMA tied to
/// any of the four derivative or rotational terminals sees the same displacement, so every
/// analysis must give the same closed loop whichever terminal it uses.
fn write_one_dof(dir: &Path) {
    let m = 1.0_f64;
    let k = m * (2.0 * std::f64::consts::PI * 20.0_f64).powi(2);
    let c = 2.0 * 0.02 * (k * m).sqrt();
    let mm = |rows: usize, cols: usize, v: &[f64]| {
        let mut s = format!("%%MatrixMarket matrix array real general\n{rows} {cols}\n");
        // Matrix Market arrays are column-major; `v` is given row by row.
        for j in 0..cols {
            for i in 0..rows {
                s.push_str(&format!("{:e}\n", v[i * cols + j]));
            }
        }
        s
    };
    let (a, b) = (-k / m, -c / m);
    std::fs::write(dir.join("A.mtx"), mm(2, 2, &[0.0, 1.0, a, b])).unwrap();
    std::fs::write(dir.join("B.mtx"), mm(2, 2, &[0.0, 0.0, 1.0 / m, 1.0 / m])).unwrap();
    #[rustfmt::skip]
    let cm = [1.0, 0.0, 0.0, 1.0, a, b, 1.0, 0.0, 0.0, 1.0, a, b];
    std::fs::write(dir.join("C.mtx"), mm(6, 2, &cm)).unwrap();
    #[rustfmt::skip]
    let dm = [0.0, 0.0, 0.0, 0.0, 1.0 / m, 1.0 / m, 0.0, 0.0, 0.0, 0.0, 1.0 / m, 1.0 / m];
    std::fs::write(dir.join("D.mtx"), mm(6, 2, &dm)).unwrap();
}

fn one_dof_scenario(dir: &Path, name: &str, motion: &str, force: &str) -> PathBuf {
    let text = format!(
        r#"
name = "{name}"
[rotor]
blades = 5
rpm = 300.0
[plant]
kind = "state-space"
a = "A.mtx"
b = "B.mtx"
c = "C.mtx"
d = "D.mtx"
inputs = [{{ name = "f", quantity = "force" }}, {{ name = "t", quantity = "moment" }}]
outputs = [
    {{ name = "x.d", quantity = "displacement" }}, {{ name = "x.v", quantity = "velocity" }},
    {{ name = "x.a", quantity = "acceleration" }}, {{ name = "x.r", quantity = "rotation" }},
    {{ name = "x.w", quantity = "angular_velocity" }}, {{ name = "x.aa", quantity = "angular_acceleration" }},
]
[[load_cases]]
name = "hub"
forces = [{{ channel = "f", amplitude = 100.0 }}]
[[sensors]]
channel = "x.d"
[[devices]]
name = "tma"
preset = "tma"
terminals = [{{ motion = "{motion}", force = "{force}" }}]
params = {{ mass_kg = 0.05, stiffness_n_per_m = 1000.0, damping_n_s_per_m = 0.5 }}
[[device_sets]]
name = "tma"
devices = ["tma"]
[[analyses]]
name = "h0"
kind = "harmonic"
[[analyses]]
name = "sweep"
kind = "sweep"
freq_hz = [10.0, 40.0]
points = 31
[[analyses]]
name = "rpm"
kind = "rpm"
speed_band_percent = 5.0
samples = 5
[[analyses]]
name = "tune"
kind = "tune"
device_set = "tma"
tune = [{{ device = "tma", parameter = "stiffness_n_per_m", lower = 300.0, upper = 3000.0 }}]
[[analyses]]
name = "h1"
kind = "harmonic"
[[analyses]]
name = "robust"
kind = "robust-tune"
device_set = "tma"
speed_band_percent = 5.0
samples = 5
tune = [{{ device = "tma", parameter = "stiffness_n_per_m", lower = 300.0, upper = 3000.0 }}]
[[analyses]]
name = "h2"
kind = "harmonic"
"#
    );
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

fn record_of(a: &serde_json::Value, devices: serde_json::Value) -> &serde_json::Value {
    a["records"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["devices"] == devices)
        .unwrap()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

#[test]
fn a_device_on_any_motion_terminal_gives_one_closed_loop_in_every_analysis() {
    let dir = tempfile::tempdir().unwrap();
    write_one_dof(dir.path());
    let variants = [
        ("rotation", "x.r", "t"),
        ("angular-velocity", "x.w", "t"),
        ("velocity", "x.v", "f"),
        ("acceleration", "x.a", "f"),
        ("angular-acceleration", "x.aa", "t"),
    ];
    let mut figures: Vec<(String, Vec<f64>)> = Vec::new();
    for (name, motion, force) in variants {
        let p = one_dof_scenario(dir.path(), name, motion, force);
        let s = run(&p, &dir.path().join(format!("out-{name}")));
        let with = serde_json::json!(["tma"]);
        let h0 = record_of(analysis(&s, "h0"), with.clone())["j"]
            .as_f64()
            .unwrap();
        let nominal = record_of(analysis(&s, "h0"), with.clone())["j0"]
            .as_f64()
            .unwrap();
        // The absorber changes the response: the loop is really closed.
        assert!(!close(h0, nominal, 1e-3), "{name}: {h0} vs {nominal}");
        let tune = &analysis(&s, "tune")["tuning"];
        // At its start (the device's own stiffness) the tuner evaluates the very J the harmonic
        // analysis closes: one kernel, one terminal conversion, one device built once.
        let j_start = tune["j_start"].as_f64().unwrap();
        assert!(
            close(j_start, h0, 1e-12),
            "{name}: tune J at the start {j_start}, harmonic J {h0}"
        );
        let (j_tune, k_tune) = (
            tune["j"].as_f64().unwrap(),
            tune["parameters"][0]["value"].as_f64().unwrap(),
        );
        let h1 = record_of(analysis(&s, "h1"), with.clone())["j"]
            .as_f64()
            .unwrap();
        // The tuner's J at its optimum is the J the harmonic analysis recomputes there.
        assert!(
            close(j_tune, h1, 1e-8),
            "{name}: tune J {j_tune}, harmonic J {h1}"
        );
        let robust = &analysis(&s, "robust")["tuning"];
        let h2 = record_of(analysis(&s, "h2"), with.clone())["j"]
            .as_f64()
            .unwrap();
        let rpm: Vec<f64> = analysis(&s, "rpm")["rpm"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["j"].as_f64().unwrap())
            .collect();
        // Five speeds, nominal and with the absorber.
        assert_eq!(rpm.len(), 10, "{name}");
        let peaks: Vec<f64> = analysis(&s, "sweep")["sweep"]["peaks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["peak"].as_f64().unwrap())
            .collect();
        assert!(!peaks.is_empty(), "{name}");
        let mut v = vec![h0, j_tune, k_tune, h1, robust["j"].as_f64().unwrap(), h2];
        v.extend(rpm);
        v.extend(peaks);
        figures.push((name.to_string(), v));
    }
    let (first, reference) = &figures[0];
    for (name, v) in &figures[1..] {
        assert_eq!(v.len(), reference.len(), "{name} vs {first}");
        for (i, (a, b)) in v.iter().zip(reference).enumerate() {
            // Conversions differ in rounding only; the tuned optimum in a little more.
            assert!(
                close(*a, *b, 1e-7),
                "{name} vs {first}, figure {i}: {a} vs {b}"
            );
        }
    }
}
