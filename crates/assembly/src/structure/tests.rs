//! Tests of the structure schema and its validation.

use super::*;
use std::path::Path;

const CANTILEVER: &str = r#"
name = "bar"
[[components]]
name = "bar"
kind = "elements"
nodes = [
  { id = 1, xyz_m = [0.0, 0.0, 0.0] },
  { id = 2, xyz_m = [0.5, 0.0, 0.0] },
  { id = 3, xyz_m = [1.0, 0.0, 0.0] },
]
spcs = [{ node = 1, components = 123456 }]
[[components.beams]]
id = 1
nodes = [1, 2]
e_pa = 210e9
g_pa = 81e9
rho_kg_m3 = 7850.0
area_m2 = 1e-4
iy_m4 = 8.33e-10
iz_m4 = 8.33e-10
j_m4 = 1.4e-9
orientation = [0.0, 0.0, 1.0]
[[components.beams]]
id = 2
nodes = [2, 3]
e_pa = 210e9
g_pa = 81e9
rho_kg_m3 = 7850.0
area_m2 = 1e-4
iy_m4 = 8.33e-10
iz_m4 = 8.33e-10
j_m4 = 1.4e-9
orientation = [0.0, 0.0, 1.0]
"#;

fn load(text: &str) -> Result<StructureModel, StructureError> {
    load_structure(Path::new("s.toml"), text)
}

fn lines(e: &StructureError) -> Vec<(usize, String)> {
    match e {
        StructureError::Invalid { items, .. } => items
            .iter()
            .map(|d| (d.place.map_or(0, |p| p.line), d.message.clone()))
            .collect(),
        other => panic!("expected validation errors, got {other}"),
    }
}

#[test]
fn cantilever_loads_and_has_twelve_free_dofs() {
    let s = load(CANTILEVER).unwrap();
    assert_eq!(s.name, "bar");
    // 3 nodes × 6 dofs, node 1 clamped.
    assert_eq!(s.components[0].component.n_coords(), 12);
    assert!(s.components[0].cb.is_none());
}

#[test]
fn unknown_key_is_a_syntax_error_with_its_line() {
    let text = CANTILEVER.replace(
        "orientation = [0.0, 0.0, 1.0]\n[[components.beams]]",
        "orientation = [0.0, 0.0, 1.0]\nyoung = 3\n[[components.beams]]",
    );
    let e = load(&text).unwrap_err();
    let line = text.lines().position(|l| l.starts_with("young")).unwrap() + 1;
    match e {
        StructureError::Syntax {
            line: l, message, ..
        } => {
            assert_eq!(l, line);
            assert!(message.contains("young"), "{message}");
        }
        other => panic!("{other}"),
    }
}

#[test]
fn every_validation_problem_is_reported_at_its_line() {
    let text = CANTILEVER
        .replacen("nodes = [1, 2]", "nodes = [1, 9]", 1)
        .replacen("e_pa = 210e9", "e_pa = -1.0", 1)
        .replace("components = 123456", "components = 1237");
    let e = load(&text).unwrap_err();
    let got = lines(&e);
    let line_of = |pat: &str| text.lines().position(|l| l.contains(pat)).unwrap() + 1;
    assert!(
        got.iter()
            .any(|(l, m)| *l == line_of("nodes = [1, 9]")
                && m.contains("node 9, which is not defined")),
        "{got:?}"
    );
    assert!(
        got.iter()
            .any(|(l, m)| *l == line_of("e_pa = -1.0") && m.contains("e_pa must be positive")),
        "{got:?}"
    );
    assert!(
        got.iter()
            .any(|(l, m)| *l == line_of("components = 1237") && m.contains("spc")),
        "{got:?}"
    );
    assert_eq!(got.len(), 3, "{got:?}");
}

#[test]
fn cb_needs_exactly_one_mode_selection_and_known_boundary() {
    let text = format!(
        "{CANTILEVER}[components.cb]\nboundary = [\"2 123456\", \"7 1\"]\nmodes = 2\ncutoff_hz = 10.0\n"
    );
    let got = lines(&load(&text).unwrap_err());
    assert!(got.iter().any(|(_, m)| m.contains("not both")), "{got:?}");
    assert!(
        got.iter()
            .any(|(_, m)| m.contains("dof 7.1 is not in the component")
                || m.contains("7") && m.contains("not in the component")),
        "{got:?}"
    );
}

#[test]
fn channels_must_name_known_components_and_nodes() {
    let text = format!(
        "{CANTILEVER}[[sensors]]\nname = \"tip\"\nkind = \"translation\"\ncomponent = \"bar\"\nnode = 8\ndirection = \"q\"\nmeasure = \"acceleration\"\n[[forces]]\nname = \"f\"\nkind = \"force\"\ncomponent = \"frame\"\nnode = 3\ndirection = [0, 0, 0]\n"
    );
    let got = lines(&load(&text).unwrap_err());
    let msgs: Vec<&str> = got.iter().map(|(_, m)| m.as_str()).collect();
    assert!(msgs.iter().any(|m| m.contains("has no node 8")), "{msgs:?}");
    assert!(
        msgs.iter().any(|m| m.contains("`q` is not x, y or z")),
        "{msgs:?}"
    );
    assert!(
        msgs.iter().any(|m| m.contains("unknown component `frame`")),
        "{msgs:?}"
    );
    assert!(msgs.iter().any(|m| m.contains("zero vector")), "{msgs:?}");
}

#[test]
fn cb_with_all_modes_reproduces_the_full_frequencies() {
    // Boundary at the middle node; the interior (tip node) has 6 dofs with mass.
    let text = format!("{CANTILEVER}[components.cb]\nboundary = \"2 123456\"\nmodes = 6\n");
    let s = load(&text).unwrap();
    let full = structure_modes(&s, Reduction::Full).unwrap();
    let red = structure_modes(&s, Reduction::AsSpecified).unwrap();
    assert_eq!(full.len(), red.len());
    for (a, b) in full.freq_hz.iter().zip(&red.freq_hz) {
        assert!((a - b).abs() <= 1e-8 * a, "{a} vs {b}");
    }
    // Guyan (0 modes): every frequency an upper bound.
    let g = structure_modes(&s, Reduction::Modes(0)).unwrap();
    for (i, f) in g.freq_hz.iter().enumerate() {
        assert!(*f >= full.freq_hz[i] * (1.0 - 1e-10));
    }
}

#[test]
fn the_documented_example_loads_and_exports() {
    let doc = include_str!("../../../../docs/structure-format.md");
    let start = doc.find("```toml\n").unwrap() + 8;
    let end = start + doc[start..].find("```").unwrap();
    let s = load(&doc[start..end]).unwrap();
    assert!(s.components[0].cb.is_some());
    let (ss, axes) = structure_plant(&s).unwrap();
    assert_eq!(axes, vec!["z".to_string()]);
    assert_eq!(ss.outputs()[0].name, "tip.az");
    assert_eq!(ss.inputs()[0].name, "tip.fz");
}

#[test]
fn a_matrix_component_reads_its_files_relative_to_the_structure() {
    let dir = tempfile::tempdir().unwrap();
    // Two masses (1 kg, 2 kg) on springs 100 N/m (to ground) and 50 N/m (between).
    std::fs::write(
        dir.path().join("k.mtx"),
        "%%MatrixMarket matrix array real general\n2 2\n150\n-50\n-50\n50\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("m.mtx"),
        "%%MatrixMarket matrix array real general\n2 2\n1\n0\n0\n2\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("dofs.csv"), "grid,component\n1,3\n2,3\n").unwrap();
    let text = r#"
[[components]]
name = "pair"
kind = "matrices"
k = "k.mtx"
m = "m.mtx"
dof_map = "dofs.csv"
"#;
    let file = dir.path().join("pair.toml");
    let s = load_structure(&file, text).unwrap();
    let modes = structure_modes(&s, Reduction::Full).unwrap();
    // det(K − λM) = 2λ² − 350λ + 5000 = 0.
    let disc = (350.0f64 * 350.0 - 4.0 * 2.0 * 5000.0).sqrt();
    let want = [(350.0 - disc) / 4.0, (350.0 + disc) / 4.0];
    for (l, w) in modes.lambda.iter().zip(want) {
        assert!((l - w).abs() < 1e-10 * w, "{l} vs {w}");
    }
    // A wrong OP4 reference and a missing map are both reported, each at its key.
    let bad = text
        .replace("k.mtx", "k.op4")
        .replace("dofs.csv", "nodofs.csv");
    let got = lines(&load_structure(&file, &bad).unwrap_err());
    assert!(
        got.iter().any(|(l, m)| *l == 5 && m.contains(":NAME")),
        "{got:?}"
    );
    assert!(
        got.iter().any(|(l, m)| *l == 7 && m.contains("nodofs.csv")),
        "{got:?}"
    );
}

#[test]
fn damping_kinds_and_their_keys_are_checked() {
    let base = format!("{CANTILEVER}[damping]\n");
    let ok = load(&format!(
        "{base}kind = \"rayleigh\"\nalpha_per_s = 0.1\nbeta_s = 1e-4\n"
    ))
    .unwrap();
    assert_eq!(
        ok.damping,
        Some(Damping::Rayleigh {
            alpha_per_s: 0.1,
            beta_s: 1e-4
        })
    );
    let got = lines(
        &load(&format!(
            "{base}kind = \"uniform\"\nzeta = -0.1\nbeta_s = 1.0\n"
        ))
        .unwrap_err(),
    );
    let msgs: Vec<&str> = got.iter().map(|(_, m)| m.as_str()).collect();
    assert!(
        msgs.iter().any(|m| m.contains("`beta_s` does not belong")),
        "{msgs:?}"
    );
    assert!(
        msgs.iter()
            .any(|m| m.contains("damping.zeta must be non-negative")),
        "{msgs:?}"
    );
    let got = lines(&load(&format!("{base}kind = \"per_mode\"\n")).unwrap_err());
    assert!(got[0].1.contains("needs zetas"), "{got:?}");
}

#[test]
fn rods_and_bushings_need_one_stiffness_form() {
    let text = r#"
[[components]]
name = "strut"
kind = "elements"
nodes = [{ id = 1, xyz_m = [0.0, 0.0, 0.0] }, { id = 2, xyz_m = [0.0, 0.0, 1.0] }]
rods = [{ id = 1, nodes = [1, 2], k_n_m = 1e6, e_pa = 7e10 }]
bushings = [{ id = 1, nodes = [2], location = "point" }, { id = 2, nodes = [1, 2], k = [1.0, 2.0] }]
masses = [{ id = 1, node = 2, mass_kg = 3.0, mass_model = "x" }]
"#;
    // `mass_model` is not a key of masses: a syntax error at its line.
    match load(text).unwrap_err() {
        StructureError::Syntax { line, message, .. } => {
            assert_eq!(line, 8);
            assert!(message.contains("mass_model"), "{message}");
        }
        other => panic!("{other}"),
    }
    let text = text.replace(", mass_model = \"x\"", "");
    let got = lines(&load(&text).unwrap_err());
    let msgs: Vec<&str> = got.iter().map(|(_, m)| m.as_str()).collect();
    assert!(
        msgs.iter()
            .any(|m| m.contains("rod 1: give either k_n_m or both")),
        "{msgs:?}"
    );
    assert!(
        msgs.iter().any(|m| m.contains("bushing 1: give either k")),
        "{msgs:?}"
    );
    assert!(
        msgs.iter().any(|m| m.contains("bushing 2: k needs 6")),
        "{msgs:?}"
    );
    assert!(got.iter().all(|(l, _)| *l == 6 || *l == 7), "{got:?}");
}

#[test]
fn plant_of_a_spring_mass_has_the_closed_form_static_gain() {
    // 2 kg on 800 N/m in x: ω = 20 rad/s; static displacement per newton 1/800 m.
    let text = r#"
[[components]]
name = "sdof"
kind = "elements"
nodes = [{ id = 1, xyz_m = [0.0, 0.0, 0.0] }]
bushings = [{ id = 1, nodes = [1], k = [800.0, 1e5, 1e5, 0.0, 0.0, 0.0] }]
masses = [{ id = 1, node = 1, mass_kg = 2.0 }]
[damping]
kind = "uniform"
zeta = 0.05
[export]
cutoff_hz = 1000.0
[[sensors]]
name = "m.dx"
kind = "translation"
component = "sdof"
node = 1
direction = "x"
measure = "displacement"
[[forces]]
name = "m.fx"
kind = "force"
component = "sdof"
node = 1
direction = "x"
"#;
    let s = load(text).unwrap();
    let mm = export_structure(&s, &[]).unwrap();
    assert!((mm.omega_rad_s[0] - 20.0).abs() < 1e-9);
    let (ss, axes) = structure_plant(&s).unwrap();
    assert_eq!(axes, vec!["x".to_string()]);
    // Static gain −C A⁻¹ B + D over the 2×2 blocks: Σ c_i b_i / ω_i².
    let (a, b, c) = (ss.a(), ss.b(), ss.c());
    let mut g = ss.d()[(0, 0)];
    for i in (0..ss.n_states()).step_by(2) {
        let w2 = -a[(i + 1, i)];
        g += c[(0, i)] * b[(i + 1, 0)] / w2;
    }
    assert!((g - 1.0 / 800.0).abs() < 1e-12, "{g}");
}

#[test]
fn a_negative_stiffness_is_reported_at_its_own_line() {
    let text = r#"
[[components]]
name = "pair"
kind = "elements"
nodes = [{ id = 1, xyz_m = [0.0, 0.0, 0.0] }, { id = 2, xyz_m = [0.0, 0.0, 0.0] }]
bushings = [
  { id = 1, nodes = [1], k = [1e4, 1e7, 1e7, 0.0, 0.0, 0.0] },
  { id = 2, nodes = [1, 2], k = [1e4, 1e7, -3.0, 0.0, 0.0, 0.0] },
  { id = 3, nodes = [2], stiffness = [[1e4, 0, 0, 0, 0, 0], [0, 1e4, 0, 0, 0, 0], [0, 0, 1e4, 0, 0, 0], [0, 0, 0, -1.0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]] },
]
masses = [{ id = 1, node = 1, mass_kg = 2.0 }, { id = 2, node = 2, mass_kg = 1.0 }]
"#;
    let got = lines(&load(text).unwrap_err());
    assert_eq!(got.len(), 2, "{got:?}");
    assert_eq!(got[0].0, 8, "{got:?}");
    assert!(
        got[0]
            .1
            .contains("bushing 2: k entry 3 (tz) is negative, got -3"),
        "{got:?}"
    );
    assert_eq!(got[1].0, 9, "{got:?}");
    assert!(
        got[1]
            .1
            .contains("bushing 3: stiffness diagonal 4 (rx) is negative"),
        "{got:?}"
    );
    // A matrix component: the `k` key's line names the row and its DOF.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("k.mtx"),
        "%%MatrixMarket matrix array real general\n2 2\n150\n-50\n-50\n-5\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("m.mtx"),
        "%%MatrixMarket matrix array real general\n2 2\n1\n0\n0\n2\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("dofs.csv"), "grid,component\n1,3\n2,3\n").unwrap();
    let text = "[[components]]\nname = \"pair\"\nkind = \"matrices\"\nk = \"k.mtx\"\nm = \"m.mtx\"\ndof_map = \"dofs.csv\"\n";
    let got = lines(&load_structure(&dir.path().join("pair.toml"), text).unwrap_err());
    assert_eq!(got.len(), 1, "{got:?}");
    assert_eq!(got[0].0, 4, "{got:?}");
    assert!(
        got[0]
            .1
            .contains("diagonal entry 2 of K (dof 2.3) is negative, got -5"),
        "{got:?}"
    );
}

const PAIR_WITH_DAMPER: &str = r#"
[[components]]
name = "pair"
kind = "elements"
nodes = [{ id = 1, xyz_m = [0.0, 0.0, 0.0] }, { id = 2, xyz_m = [0.0, 0.0, 0.0] }]
bushings = [
  { id = 1, nodes = [1], k = [2e4, 1e7, 1e7, 0.0, 0.0, 0.0] },
  { id = 2, nodes = [1, 2], k = [1e4, 1e7, 1e7, 0.0, 0.0, 0.0], c = [30.0, 0.0, 0.0, 0.0, 0.0, 0.0] },
]
masses = [{ id = 1, node = 1, mass_kg = 2.0 }, { id = 2, node = 2, mass_kg = 1.0 }]
[damping]
kind = "uniform"
zeta = 0.0
[export]
cutoff_hz = 15.0
residual_vectors = true
[[sensors]]
name = "m2.ax"
kind = "translation"
component = "pair"
node = 2
direction = "x"
measure = "acceleration"
[[forces]]
name = "m1.fx"
kind = "force"
component = "pair"
node = 1
direction = "x"
"#;

/// A bushing's `c` gives the plant a full modal damping matrix; `residual_vectors` adds one
/// pseudo-mode for the force; the truncation error is reported at the asked frequency and the
/// export summary says all of it.
#[test]
fn bushing_damping_and_residual_vectors_reach_the_plant() {
    let s = load(PAIR_WITH_DAMPER).unwrap();
    assert!(s.residual_vectors);
    let mm = export_structure(&s, &[25.0]).unwrap();
    assert!(mm.damping_matrix.is_some());
    // One x mode below 15 Hz (11.25 Hz), the other x mode's flexibility as a pseudo-mode.
    assert_eq!(mm.n_residual, 1);
    let summary = ExportSummary::of(&mm);
    assert_eq!(summary.residual_pseudo_modes, 1);
    assert!(summary.damping_matrix);
    // The pseudo-mode spans the truncated x mode exactly: the x response is complete.
    assert!(summary.truncation_error[0].rel_error < 1e-9, "{summary:?}");
    assert_eq!(summary.truncation_error[0].freq_hz, 25.0);
    // Without residual vectors the truncated x mode is missing from the response.
    let plain = load(&PAIR_WITH_DAMPER.replace("residual_vectors = true", "")).unwrap();
    let mp = export_structure(&plain, &[25.0]).unwrap();
    assert_eq!(mp.n_residual, 0);
    assert!(mp.truncation_error[0].rel_error > 1e-2);
    // A negative damping is reported at its own line.
    let bad = PAIR_WITH_DAMPER.replace("c = [30.0,", "c = [-30.0,");
    let got = lines_of(&load(&bad).unwrap_err());
    assert_eq!(got.len(), 1, "{got:?}");
    assert_eq!(got[0].0, 8, "{got:?}");
    assert!(got[0].1.contains("c entry 1 (tx) is negative"), "{got:?}");
}

fn lines_of(e: &StructureError) -> Vec<(usize, String)> {
    lines(e)
}
