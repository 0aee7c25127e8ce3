//! Scenarios with a structure plant (`[plant] kind = "structure"`): the N_b/rev response against
//! a dense solve of (K − ω²M + jωC)x = f, a tuned-mass absorber against the closed form of a
//! 1-DOF primary with an absorber, errors inside the structure file with its own line, and the
//! `modes` analysis against closed-form full and Guyan frequencies.

use faer::c64;
use rotorvib_assembly::modes::modes_table;
use rotorvib_assembly::{Model, RunOptions, ScenarioError, load_scenario, run};
use rotorvib_ss::{FrequencyResponse, FrfOptions, FrfPath, Parallelism};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/scenarios")
        .join(rel)
}

fn load(rel: &str) -> Model {
    let path = data(rel);
    let text = std::fs::read_to_string(&path).unwrap();
    load_scenario(&path, &text).unwrap_or_else(|e| panic!("{e}"))
}

fn opts() -> RunOptions {
    RunOptions {
        parallelism: Parallelism::Sequential,
    }
}

/// Solves the 2×2 complex system Z x = f by Cramer's rule.
fn solve2(z: [[c64; 2]; 2], f: [c64; 2]) -> [c64; 2] {
    let det = z[0][0] * z[1][1] - z[0][1] * z[1][0];
    [
        (f[0] * z[1][1] - z[0][1] * f[1]) / det,
        (z[0][0] * f[1] - z[1][0] * f[0]) / det,
    ]
}

/// The x problem of structures/two_mass.toml in physical coordinates: K = [[k1 + k2, −k2],
/// [−k2, k2]], M = diag(m1, m2), modal damping C = M Φ diag(2ζωᵢ) Φᵀ M; returns the
/// accelerations −ω² x of both masses per newton on mass 1.
fn two_mass_dense(omega: f64) -> [c64; 2] {
    let (k1, k2, m1, m2, zeta) = (2e4, 1e4, 2.0, 1.0, 0.02);
    let k = [[k1 + k2, -k2], [-k2, k2]];
    let m = [[m1, 0.0], [0.0, m2]];
    // Eigenpairs in closed form: λ = 5e3 with φ ∝ [1, 2], λ = 2e4 with φ ∝ [1, −1], M-normalized.
    let modes = [
        (5e3, [1.0 / 6f64.sqrt(), 2.0 / 6f64.sqrt()]),
        (2e4, [1.0 / 3f64.sqrt(), -1.0 / 3f64.sqrt()]),
    ];
    for (lam, phi) in modes {
        for i in 0..2 {
            let kp = k[i][0] * phi[0] + k[i][1] * phi[1];
            let mp = m[i][0] * phi[0] + m[i][1] * phi[1];
            assert!((kp - lam * mp).abs() < 1e-9 * lam, "K φ = λ M φ");
        }
        let n = phi[0] * phi[0] * m1 + phi[1] * phi[1] * m2;
        assert!((n - 1.0).abs() < 1e-14, "φᵀ M φ = 1");
    }
    let mut c = [[0.0; 2]; 2];
    for (lam, phi) in modes {
        let w = 2.0 * zeta * f64::sqrt(lam);
        let mphi = [m1 * phi[0], m2 * phi[1]];
        for i in 0..2 {
            for j in 0..2 {
                c[i][j] += w * mphi[i] * mphi[j];
            }
        }
    }
    let mut z = [[c64::new(0.0, 0.0); 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            z[i][j] = c64::new(k[i][j] - omega * omega * m[i][j], omega * c[i][j]);
        }
    }
    let x = solve2(z, [c64::new(1.0, 0.0), c64::new(0.0, 0.0)]);
    [x[0] * (-omega * omega), x[1] * (-omega * omega)]
}

#[test]
fn structure_plant_nb_rev_response_matches_a_dense_solve() {
    let model = load("two_mass_structure.toml");
    assert!(model.structure.is_some());
    assert_eq!(model.output_axes, ["x", "x"]);
    let names: Vec<&str> = model
        .plant
        .outputs()
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(names, ["m1.ax", "m2.ax"]);
    let omega = 2.0 * PI * model.rotor.nb_per_rev_hz();
    assert!((model.rotor.nb_per_rev_hz() - 20.0).abs() < 1e-12);

    // The exported plant is modal: the frequency response takes the block-diagonal kernel.
    let frf = FrequencyResponse::prepare(&model.plant, &FrfOptions::auto()).unwrap();
    assert_eq!(frf.path(), FrfPath::Modal);
    let h = frf.eval(omega).unwrap();
    let dense = two_mass_dense(omega);
    for (i, want) in dense.iter().enumerate() {
        let err = (h[(i, 0)] - want).norm() / want.norm();
        assert!(
            err < 1e-6,
            "output {i}: {} vs {want}, rel {err:.2e}",
            h[(i, 0)]
        );
    }

    // The harmonic analysis reports the peak amplitudes |H f| of the 100 N load case.
    let out = run(&model, &opts()).unwrap();
    let a = &out.summary.analyses[0];
    let rec = &a.records.as_ref().unwrap()[0];
    assert!((rec.freq_hz - 20.0).abs() < 1e-12);
    for (i, s) in rec.sensors.iter().enumerate() {
        let want = 100.0 * dense[i].norm();
        let err = (s.nominal - want).abs() / want;
        assert!(err < 1e-6, "{}: {} vs {want}", s.channel, s.nominal);
        assert_eq!(s.axis, "x");
    }
}

#[test]
fn tma_on_a_structure_matches_the_absorber_closed_form() {
    let model = load("structure_tma.toml");
    let out = run(&model, &opts()).unwrap();
    let recs = out.summary.analyses[0].records.as_ref().unwrap();
    let (m, k, zeta, f) = (10.0, 10.0 * (2.0 * PI * 20.0f64).powi(2), 0.02, 100.0);
    let c = 2.0 * zeta * (k * m).sqrt();
    let omega = 2.0 * PI * 20.0;
    let w2 = omega * omega;
    let primary = c64::new(k - w2 * m, omega * c);
    // Nominal: a = ω² F / |k − ω²m + jωc| (at resonance, F/(ωc)·ω).
    let nominal = w2 * f / primary.norm();
    // Absorber (m_a, k_a, c_a) on the primary: its force is −Z_a x with
    // Z_a = −ω² m_a (k_a + jωc_a) / (k_a − ω² m_a + jωc_a).
    let (ma, ka) = (1.0, (2.0 * PI * 20.0f64).powi(2));
    let with = |ca: f64| {
        let num = c64::new(ka, omega * ca) * (-w2 * ma);
        let den = c64::new(ka - w2 * ma, omega * ca);
        w2 * f / (primary + num / den).norm()
    };
    let by_set = |name: &str| {
        recs.iter()
            .find(|r| r.devices == [name.to_string()])
            .unwrap_or_else(|| panic!("no record for {name}"))
    };
    let damped = by_set("tma_damped");
    let s = &damped.sensors[0];
    assert!(
        (s.nominal - nominal).abs() < 1e-6 * nominal,
        "{} vs {nominal}",
        s.nominal
    );
    let want = with(5.0);
    assert!(
        (s.with_devices - want).abs() < 1e-6 * want,
        "{} vs {want}",
        s.with_devices
    );
    assert!(
        s.with_devices < 0.1 * s.nominal,
        "the absorber reduces the response"
    );
    // A practically undamped absorber (c_a = 1e-6 N s/m) tuned to the load frequency: the
    // primary's antiresonance, |a| ≈ ω c_a F / (m_a ω²)·… → 0.
    let undamped = by_set("tma_undamped");
    let s = &undamped.sensors[0];
    let want = with(1e-6);
    assert!(
        (s.with_devices - want).abs() < 1e-6 * want,
        "{} vs {want}",
        s.with_devices
    );
    assert!(
        s.with_devices < 1e-6 * s.nominal,
        "antiresonance: {} vs nominal {}",
        s.with_devices,
        s.nominal
    );
    assert!((undamped.added_mass_kg - 1.0).abs() < 1e-12);
}

fn copy_scenario_with(structure_edit: (&str, &str)) -> (tempfile::TempDir, PathBuf, String) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("structures")).unwrap();
    let s = std::fs::read_to_string(data("structures/two_mass.toml")).unwrap();
    assert!(s.contains(structure_edit.0));
    let s = s.replacen(structure_edit.0, structure_edit.1, 1);
    std::fs::write(dir.path().join("structures/two_mass.toml"), &s).unwrap();
    let scen = std::fs::read_to_string(data("two_mass_structure.toml")).unwrap();
    let path = dir.path().join("two_mass_structure.toml");
    std::fs::write(&path, &scen).unwrap();
    (dir, path, s)
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn errors_inside_the_structure_file_carry_its_line() {
    // A validation error: a negative mass.
    let (_dir, path, s) = copy_scenario_with(("mass_kg = 2.0", "mass_kg = -2.0"));
    let scen = std::fs::read_to_string(&path).unwrap();
    let e = load_scenario(&path, &scen).unwrap_err();
    let ScenarioError::Invalid { items, .. } = &e else {
        panic!("expected validation errors, got {e}");
    };
    let sline = line_of(&s, "mass_kg = -2.0");
    let key_line = line_of(&scen, "structure = ");
    let hit = items
        .iter()
        .find(|d| d.message.contains(&format!("two_mass.toml:{sline}:")))
        .unwrap_or_else(|| panic!("no diagnostic with the structure line {sline}: {e}"));
    assert_eq!(
        hit.place.unwrap().line,
        key_line,
        "anchored at the structure key"
    );
    assert!(hit.message.contains("mass"), "{}", hit.message);

    // A syntax error (an unknown key) stops the structure file at its line.
    let (_dir, path, s) = copy_scenario_with(("zeta = 0.02", "zeta = 0.02\nzetta = 0.1"));
    let e = load_scenario(&path, &scen).unwrap_err();
    let sline = line_of(&s, "zetta");
    assert!(
        e.to_string().contains(&format!("two_mass.toml:{sline}:")),
        "{e}"
    );
}

#[test]
fn structure_plant_keys_are_checked() {
    let path = data("two_mass_structure.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    // A state-space key on a structure plant, and a channel the structure does not have.
    let bad = text
        .replace(
            "structure = \"structures/two_mass.toml\"",
            "structure = \"structures/two_mass.toml\"\na = \"a.mtx\"",
        )
        .replace("channel = \"m2.ax\"", "channel = \"m3.ax\"");
    let e = load_scenario(&path, &bad).unwrap_err();
    let ScenarioError::Invalid { items, .. } = &e else {
        panic!("{e}");
    };
    let a_line = line_of(&bad, "a = \"a.mtx\"");
    assert!(
        items
            .iter()
            .any(|d| d.place.unwrap().line == a_line && d.message.contains("plant.a")),
        "{e}"
    );
    let s_line = line_of(&bad, "m3.ax");
    assert!(
        items
            .iter()
            .any(|d| d.place.unwrap().line == s_line && d.message.contains("m3.ax")),
        "{e}"
    );
    // A missing structure file is reported at the key.
    let missing = text.replace(
        "structure = \"structures/two_mass.toml\"",
        "structure = \"structures/nowhere.toml\"",
    );
    let e = load_scenario(&path, &missing).unwrap_err();
    let ScenarioError::Invalid { items, .. } = &e else {
        panic!("{e}");
    };
    // (The channels are unknown then, so the references to them are reported too.)
    assert_eq!(items[0].place.unwrap().line, line_of(&missing, "nowhere"));
    assert!(items[0].message.contains("cannot read"), "{e}");
}

#[test]
fn modes_analysis_tabulates_full_and_reduced_models() {
    let model = load("two_mass_structure.toml");
    let a = model.analyses.iter().find(|a| a.name == "modes").unwrap();
    let (summary, table) = modes_table(&model, a).unwrap();
    assert_eq!(table.header, ["model", "index", "freq_hz", "description"]);
    let freqs = |label: &str| -> Vec<f64> {
        table
            .rows
            .iter()
            .filter(|r| r[0] == rotorvib_io::CsvCell::Text(label.into()))
            .map(|r| match r[2] {
                rotorvib_io::CsvCell::Real(f) => f,
                _ => panic!("freq_hz is a number"),
            })
            .collect()
    };
    let hz = |w2: f64| w2.sqrt() / (2.0 * PI);
    let full = freqs("full");
    // Two masses, three translations each (the rotations carry nothing).
    assert_eq!(full.len(), 6);
    for w2 in [5e3, 2e4] {
        let f = hz(w2);
        assert!(
            full.iter().any(|x| (x - f).abs() < 1e-9 * f),
            "full model lacks {f} Hz: {full:?}"
        );
    }
    // Guyan (cb-0): mass 2 follows mass 1 statically, so x is one mass m1 + m2 on k1.
    let guyan = freqs("cb-0");
    assert_eq!(guyan.len(), 3);
    assert!(
        (guyan[0] - hz(2e4 / 3.0)).abs() < 1e-9 * guyan[0],
        "{guyan:?}"
    );
    // Rayleigh–Ritz: the i-th reduced frequency bounds the i-th full one from above.
    for label in ["cb-0", "cb-1"] {
        for (r, f) in freqs(label).iter().zip(&full) {
            assert!(*r >= f * (1.0 - 1e-12), "{label}: {r} < {f}");
        }
    }
    // All three interior modes kept: the reduction is exact.
    let all = freqs("cb-3");
    assert_eq!(all.len(), 6);
    for (r, f) in all.iter().zip(&full) {
        assert!((r - f).abs() < 1e-8 * f, "cb-3 {r} vs full {f}");
    }
    let names: Vec<&str> = summary.models.iter().map(|m| m.model.as_str()).collect();
    assert_eq!(names, ["full", "cb-0", "cb-1", "cb-3"]);
    assert_eq!(summary.models[0].n_rigid, 0);
    assert!((summary.models[0].first_elastic_hz[0] - hz(5e3)).abs() < 1e-9);
    // The run produces the same table.
    let out = run(&model, &opts()).unwrap();
    let t = out.tables.iter().find(|(n, _)| n == "modes.csv").unwrap();
    assert_eq!(t.1, table);
}

#[test]
fn modes_needs_a_structure_plant_and_cb_tables() {
    // No component of sdof.toml has a cb table: cb_modes cannot be honoured.
    let path = data("structure_tma.toml");
    let text = std::fs::read_to_string(&path).unwrap()
        + "\n[[analyses]]\nname = \"modes\"\nkind = \"modes\"\ncb_modes = [2]\n";
    let e = load_scenario(&path, &text).unwrap_err();
    let ScenarioError::Invalid { items, .. } = &e else {
        panic!("{e}");
    };
    assert_eq!(items.len(), 1, "{e}");
    assert_eq!(items[0].place.unwrap().line, line_of(&text, "cb_modes"));
    assert!(items[0].message.contains("components.cb"), "{e}");
    // Without cb_modes the full model's table is fine: one x mode at 20 Hz.
    let ok = text.replace("cb_modes = [2]\n", "");
    let model = load_scenario(&path, &ok).unwrap();
    let a = model.analyses.iter().find(|a| a.name == "modes").unwrap();
    let (summary, _) = modes_table(&model, a).unwrap();
    assert!((summary.models[0].first_elastic_hz[0] - 20.0).abs() < 1e-9);
}
