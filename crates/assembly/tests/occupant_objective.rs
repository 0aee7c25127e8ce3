//! The occupant in J: body-part accelerations of a Wan–Schimmels pilot (`pilot.head.az`, …) as
//! performance sensors, with weights and the ISO 2631-1 Wk weighting, in the harmonic, tune and
//! harmonic_control analyses of a scenario. Every J is recomputed independently: the seat, the
//! four body masses (paper Table 1, eq. 20) and the absorber are assembled by hand as one
//! mass–spring–damper system, solved at N_b/rev, and weighted by Wk written out from the
//! standard's formula.

use faer::c64;
use rotorvib_assembly::run::{RunOptions, RunOutput};
use rotorvib_assembly::{load_scenario, run};
use std::f64::consts::{FRAC_1_SQRT_2, PI};
use std::path::Path;

// The seat on its support to a rigid floor (the plant), Table 1's pilot, a TMA on the seat.
const M_S: f64 = 12.0;
const K_S: f64 = 4.0e5;
const C_S: f64 = 300.0;
const F: f64 = 1000.0; // seat load, N, at N_b/rev = 25 Hz (5 blades, 300 rpm)
const M_A: f64 = 2.0;
const C_A: f64 = 15.0;
// Table 1: m1..m4 (kg); (c, k) of links 1 (seat–m1), 2 (m1–m2), 3 (m2–m3), 4 (m3–m4), 31 (m1–m3).
const M: [f64; 4] = [36.0, 5.5, 15.0, 4.17];
const LINKS: [(usize, usize, f64, f64); 5] = [
    (0, 1, 2475.0, 49341.6),
    (1, 2, 330.0, 20000.0),
    (2, 3, 909.09, 192000.0),
    (3, 4, 200.0, 10000.0),
    (1, 3, 250.0, 134400.0),
];

/// Wk of ISO 2631-1 Annex A at f (Hz), written out: high-pass, low-pass, transition, step.
fn wk(f_hz: f64) -> c64 {
    let s = c64::new(0.0, 2.0 * PI * f_hz);
    let w = |f: f64| 2.0 * PI * f;
    let (w1, w2, w3, w4, w5, w6) = (w(0.4), w(100.0), w(12.5), w(12.5), w(2.37), w(3.35));
    let (q1, q4, q5, q6) = (FRAC_1_SQRT_2, 0.63, 0.91, 0.91);
    let hh = s * s / (s * s + s * w1 / q1 + w1 * w1);
    let hl = w2 * w2 / (s * s + s * w2 / q1 + w2 * w2);
    let ht = (1.0 + s / w3) / (1.0 + s / (q4 * w4) + s * s / (w4 * w4));
    let hs = (s * s + s * w5 / q5 + w5 * w5) / (s * s + s * w6 / q6 + w6 * w6);
    hh * hl * ht * hs
}

/// Accelerations [seat, pelvis, viscera, chest, head] of the hand-assembled system at ω with
/// the seat load F, with a TMA of stiffness `k_a` on the seat (`None`: without it), and an extra
/// seat force `u`.
fn by_hand(omega: f64, k_a: Option<f64>, u: c64) -> [c64; 5] {
    let n = if k_a.is_some() { 6 } else { 5 };
    let mut d = vec![vec![c64::new(0.0, 0.0); n]; n];
    let mut add = |i: usize, j: usize, c: f64, k: f64| {
        let z = c64::new(k, omega * c);
        d[i][i] += z;
        d[j][j] += z;
        d[i][j] -= z;
        d[j][i] -= z;
    };
    for &(i, j, c, k) in &LINKS {
        add(i, j, c, k);
    }
    if let Some(k) = k_a {
        add(0, 5, C_A, k);
    }
    // Ground spring of the seat, then the masses.
    d[0][0] += c64::new(K_S, omega * C_S);
    let masses: Vec<f64> = std::iter::once(M_S)
        .chain(M)
        .chain(k_a.map(|_| M_A))
        .collect();
    for (i, m) in masses.iter().enumerate() {
        d[i][i] -= omega * omega * m;
    }
    let mut rhs = vec![c64::new(0.0, 0.0); n];
    rhs[0] = c64::new(F, 0.0) + u;
    // Gaussian elimination (the matrix is symmetric, diagonally dominated enough at 25 Hz).
    for p in 0..n {
        for r in p + 1..n {
            let f = d[r][p] / d[p][p];
            for c in p..n {
                let v = d[p][c];
                d[r][c] -= f * v;
            }
            let v = rhs[p];
            rhs[r] -= f * v;
        }
    }
    let mut x = vec![c64::new(0.0, 0.0); n];
    for p in (0..n).rev() {
        let s: c64 = (p + 1..n).map(|c| d[p][c] * x[c]).sum();
        x[p] = (rhs[p] - s) / d[p][p];
    }
    std::array::from_fn(|i| x[i] * (-omega * omega))
}

/// J by hand: head weight 2 with Wk, chest weight 0.5 unweighted, seat weight 1 unweighted.
fn j_by_hand(a: &[c64; 5]) -> f64 {
    2.0 * (wk(25.0) * a[4]).norm_sqr() + 0.5 * a[3].norm_sqr() + a[0].norm_sqr()
}

fn write_plant(dir: &Path) {
    let mtx = |name: &str, rows: usize, cols: usize, col_major: &[f64]| {
        let mut s = format!("%%MatrixMarket matrix array real general\n{rows} {cols}\n");
        for v in col_major {
            s += &format!("{v:e}\n");
        }
        std::fs::write(dir.join(name), s).unwrap();
    };
    mtx("A.mtx", 2, 2, &[0.0, -K_S / M_S, 1.0, -C_S / M_S]);
    mtx("B.mtx", 2, 1, &[0.0, 1.0 / M_S]);
    mtx("C.mtx", 1, 2, &[-K_S / M_S, -C_S / M_S]);
    mtx("D.mtx", 1, 1, &[1.0 / M_S]);
}

const HEADER: &str = r#"
name = "occupant"
[rotor]
blades = 5
rpm = 300.0
[plant]
kind = "state-space"
a = "A.mtx"
b = "B.mtx"
c = "C.mtx"
d = "D.mtx"
inputs = [{ name = "seat.fz", quantity = "force" }]
outputs = [{ name = "seat.az", quantity = "acceleration" }]
[[load_cases]]
name = "seat"
forces = [{ channel = "seat.fz", amplitude = 1000.0 }]
[[sensors]]
channel = "pilot.head.az"
weight = 2.0
iso_weighting = "Wk"
[[sensors]]
channel = "pilot.chest.az"
weight = 0.5
[[sensors]]
channel = "seat.az"
[[devices]]
name = "pilot"
preset = "wan-schimmels"
terminals = [{ motion = "seat.az", force = "seat.fz" }]
[[devices]]
name = "tma"
preset = "tma"
terminals = [{ motion = "seat.az", force = "seat.fz" }]
params = { mass_kg = 2.0, stiffness_n_per_m = 40000.0, damping_n_s_per_m = 15.0 }
[[device_sets]]
name = "tma"
devices = ["tma"]
"#;

fn run_with(analyses: &str) -> RunOutput {
    let dir = tempfile::tempdir().unwrap();
    write_plant(dir.path());
    let file = dir.path().join("occupant.toml");
    let text = format!("{HEADER}{analyses}");
    let model = load_scenario(&file, &text).unwrap_or_else(|e| panic!("{e}"));
    run(
        &model,
        &RunOptions {
            parallelism: rotorvib_ss::Parallelism::Sequential,
        },
    )
    .unwrap()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(f64::MIN_POSITIVE)
}

#[test]
fn wk_at_nb_per_rev_is_the_standard_formula_and_its_table() {
    // The weighting J applies is rotorvib-objective's Wk; at 25 Hz it equals the formula above
    // and ISO 2631-1 Table 3's rounded factor 0.513 (×1000: 513).
    let h = rotorvib_objective::Iso2631Weighting::Wk
        .filter()
        .response(2.0 * PI * 25.0);
    assert!(
        (h - wk(25.0)).norm() <= 1e-12 * wk(25.0).norm(),
        "{h} vs {}",
        wk(25.0)
    );
    assert!(
        (h.norm() - 0.513).abs() < 0.0005 + 1e-3 * 0.513,
        "{}",
        h.norm()
    );
}

#[test]
fn harmonic_j_on_body_parts_equals_the_hand_closed_loop() {
    let out =
        run_with("[[analyses]]\nname = \"h\"\nkind = \"harmonic\"\ndevice_sets = [\"tma\"]\n");
    let recs = out.summary.analyses[0].records.as_ref().unwrap();
    let r = &recs[0];
    let omega = 2.0 * PI * 25.0;
    let a0 = by_hand(omega, None, c64::new(0.0, 0.0));
    let a1 = by_hand(omega, Some(40000.0), c64::new(0.0, 0.0));
    let (j0, j) = (j_by_hand(&a0), j_by_hand(&a1));
    assert!(close(r.j0, j0, 1e-10), "J0 {} vs hand {j0}", r.j0);
    assert!(close(r.j, j, 1e-10), "J {} vs hand {j}", r.j);
    let names: Vec<&str> = r.sensors.iter().map(|s| s.channel.as_str()).collect();
    assert_eq!(names, ["pilot.head.az", "pilot.chest.az", "seat.az"]);
    assert_eq!(r.sensors[0].axis, "z");
    for (s, k) in r.sensors.iter().zip([4, 3, 0]) {
        assert!(close(s.nominal, a0[k].norm(), 1e-10), "{}", s.channel);
        assert!(close(s.with_devices, a1[k].norm(), 1e-10), "{}", s.channel);
    }
}

#[test]
fn tuning_on_the_head_reaches_the_hand_j_at_its_optimum() {
    let out = run_with(
        "[[analyses]]\nname = \"t\"\nkind = \"tune\"\ndevice_set = \"tma\"\ntune = [{ device = \"tma\", parameter = \"stiffness_n_per_m\", lower = 1.0e4, upper = 1.0e5 }]\n",
    );
    let t = out.summary.analyses[0].tuning.as_ref().unwrap();
    let omega = 2.0 * PI * 25.0;
    let k = t.parameters[0].value;
    let j = j_by_hand(&by_hand(omega, Some(k), c64::new(0.0, 0.0)));
    let j0 = j_by_hand(&by_hand(omega, None, c64::new(0.0, 0.0)));
    assert!(close(t.j, j, 1e-10), "J {} vs hand {j}", t.j);
    assert!(close(t.j0, j0, 1e-10), "J0 {} vs hand {j0}", t.j0);
    // The optimum is a minimum of the hand J: 1 % either way is not lower.
    for f in [0.99, 1.01] {
        assert!(j_by_hand(&by_hand(omega, Some(k * f), c64::new(0.0, 0.0))) >= j);
    }
}

#[test]
fn harmonic_control_on_body_parts_meets_the_scalar_closed_form() {
    const R: f64 = 1e-6;
    let text = format!(
        "[[actuators]]\nname = \"act\"\nterminals = [{{ motion = \"seat.az\", force = \"seat.fz\" }}]\n[[analyses]]\nname = \"c\"\nkind = \"harmonic_control\"\neffort_weight = {R}\n"
    );
    let out = run_with(&text);
    let recs = out.summary.analyses[0].control.as_ref().unwrap();
    let r = recs
        .iter()
        .find(|r| !r.actuators.is_empty() && r.devices.is_empty())
        .unwrap();
    // One actuator at the load's own input: T = ∂s/∂u = s(F)/F, z₀ = T F, and the scalar optimum
    // u* = −aF/(a + R) gives J* = aR|F|²/(a + R), a = TᴴWT.
    let omega = 2.0 * PI * 25.0;
    let a0 = by_hand(omega, None, c64::new(0.0, 0.0));
    let a = j_by_hand(&a0) / (F * F);
    let j_star = a * R * F * F / (a + R);
    assert!(close(r.j0, j_by_hand(&a0), 1e-10), "J0 {}", r.j0);
    assert!(close(r.j, j_star, 1e-8), "J* {} vs {j_star}", r.j);
    let u = r.control.as_ref().unwrap().actuators[0].force_n;
    assert!(close(u, a * F / (a + R), 1e-10), "u* {u}");
}
