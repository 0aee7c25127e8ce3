//! Feedback controllers K(s) closed on the two-mass plant of scenarios/two-mass-feedback.toml,
//! against the closed forms: a static velocity feedback across the masses is a dashpot (the
//! responses, the force and the closed-loop damping), a one-state non-collocated controller
//! changes the dynamic stiffness by K(jω)·(−ω²) off the diagonal, and a positive velocity
//! feedback destabilises the loop, its unstable poles those of the hand-built closed-loop A.

use faer::{Mat, c64};
use rotorvib_assembly::analysis::feedback::FeedbackRecord;
use rotorvib_assembly::run::{RunOptions, RunOutput};
use rotorvib_assembly::{load_scenario, run};
use std::path::PathBuf;

const M1: f64 = 2.0;
const M2: f64 = 1.0;
const K1: f64 = 2.0e4;
const K2: f64 = 1.0e4;
const C0: f64 = 10.0;

fn run_scenario() -> RunOutput {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/two-mass-feedback.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    let model = load_scenario(&p, &text).unwrap_or_else(|e| panic!("{e}"));
    run(
        &model,
        &RunOptions {
            parallelism: rotorvib_ss::Parallelism::Sequential,
        },
    )
    .unwrap()
}

fn records<'a>(out: &'a RunOutput, analysis: &str) -> &'a [FeedbackRecord] {
    out.summary
        .analyses
        .iter()
        .find(|a| a.name == analysis)
        .and_then(|a| a.feedback.as_deref())
        .unwrap_or_else(|| panic!("no feedback records for {analysis}"))
}

/// The 2×2 solve of `z x = f`.
fn solve(z: [[c64; 2]; 2], f: [c64; 2]) -> [c64; 2] {
    let det = z[0][0] * z[1][1] - z[0][1] * z[1][0];
    [
        (z[1][1] * f[0] - z[0][1] * f[1]) / det,
        (z[0][0] * f[1] - z[1][0] * f[0]) / det,
    ]
}

/// The plant's dynamic stiffness K − ω²M + jωC₀.
fn plant_stiffness(w: f64) -> [[c64; 2]; 2] {
    let jw = c64::new(0.0, w);
    [
        [
            c64::new(K1 + K2 - w * w * M1, 0.0) + jw * C0,
            c64::new(-K2, 0.0),
        ],
        [c64::new(-K2, 0.0), c64::new(K2 - w * w * M2, 0.0)],
    ]
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The closed-loop poles of `[x; v]` with a damper `c` across the masses (negative: active
/// negative damping), from the hand-built A.
fn dashpot_poles(c: f64) -> Vec<c64> {
    let mut a = Mat::<f64>::zeros(4, 4);
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    a[(2, 0)] = -(K1 + K2) / M1;
    a[(2, 1)] = K2 / M1;
    a[(2, 2)] = -(C0 + c) / M1;
    a[(2, 3)] = c / M1;
    a[(3, 0)] = K2 / M2;
    a[(3, 1)] = -K2 / M2;
    a[(3, 2)] = c / M2;
    a[(3, 3)] = -c / M2;
    let ss =
        rotorvib_ss::StateSpace::unnamed(a, Mat::zeros(4, 1), Mat::zeros(1, 4), Mat::zeros(1, 1))
            .unwrap();
    rotorvib_ss::poles(&ss).unwrap()
}

fn min_damping(poles: &[c64]) -> f64 {
    poles
        .iter()
        .map(|p| -p.re / p.norm())
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn velocity_feedback_equals_a_dashpot() {
    let out = run_scenario();
    let c = 40.0;
    for r in records(&out, "dashpot") {
        let w = 2.0 * std::f64::consts::PI * r.freq_hz;
        let jw = c64::new(0.0, w);
        let mut z = plant_stiffness(w);
        let x = if r.controllers.is_empty() {
            solve(z, [c64::new(100.0, 0.0), c64::new(0.0, 0.0)])
        } else {
            z[0][0] += jw * c;
            z[1][1] += jw * c;
            z[0][1] -= jw * c;
            z[1][0] -= jw * c;
            solve(z, [c64::new(100.0, 0.0), c64::new(0.0, 0.0)])
        };
        for (s, xi) in r.sensors.iter().zip(x) {
            let e = rel(s.with_devices, (xi * w * w).norm());
            assert!(e < 1e-10, "{} {}: error {e:e}", r.load_case, s.channel);
        }
        if r.controllers.is_empty() {
            assert!(r.forces.is_empty());
            continue;
        }
        // The pair delivers u = −c (v₁ − v₂) on m1 (and −u on m2).
        let u = -(x[0] - x[1]) * jw * c;
        let f = c64::new(r.forces[0].force_phasor_n[0], r.forces[0].force_phasor_n[1]);
        let e = (f - u).norm() / u.norm();
        assert!(e < 1e-10, "{}: force error {e:e}", r.load_case);
        assert!(r.stability.stable);
        let expect = min_damping(&dashpot_poles(c));
        let got = r.stability.min_damping_ratio.unwrap();
        assert!(rel(got, expect) < 1e-10, "damping {got} against {expect}");
    }
}

#[test]
fn a_non_collocated_controller_matches_its_closed_form() {
    let out = run_scenario();
    let (g, a) = (30.0, 5.0);
    let recs = records(&out, "noncollocated");
    assert!(recs.iter().any(|r| !r.controllers.is_empty()));
    for r in recs.iter().filter(|r| !r.controllers.is_empty()) {
        let w = 2.0 * std::f64::consts::PI * r.freq_hz;
        // f₁ = K(jω) a₂ = −g/(jω + a) · (−ω² x₂): the m1 row gains −K(jω)(−ω²) on x₂.
        let k = c64::new(-g, 0.0) / c64::new(a, w);
        let mut z = plant_stiffness(w);
        z[0][1] -= k * (-w * w);
        let x = solve(z, [c64::new(100.0, 0.0), c64::new(0.0, 0.0)]);
        for (s, xi) in r.sensors.iter().zip(x) {
            let e = rel(s.with_devices, (xi * w * w).norm());
            assert!(e < 1e-10, "{} {}: error {e:e}", r.load_case, s.channel);
        }
        let f = c64::new(r.forces[0].force_phasor_n[0], r.forces[0].force_phasor_n[1]);
        let expect = k * (-w * w) * x[1];
        assert!((f - expect).norm() / expect.norm() < 1e-10);
        // Poles of [x₁ x₂ v₁ v₂ ξ] with ξ̇ = −aξ + a₂, the force −gξ on m1.
        let mut am = Mat::<f64>::zeros(5, 5);
        am[(0, 2)] = 1.0;
        am[(1, 3)] = 1.0;
        am[(2, 0)] = -(K1 + K2) / M1;
        am[(2, 1)] = K2 / M1;
        am[(2, 2)] = -C0 / M1;
        am[(2, 4)] = -g / M1;
        am[(3, 0)] = K2 / M2;
        am[(3, 1)] = -K2 / M2;
        am[(4, 0)] = K2 / M2;
        am[(4, 1)] = -K2 / M2;
        am[(4, 4)] = -a;
        let ss = rotorvib_ss::StateSpace::unnamed(
            am,
            Mat::zeros(5, 1),
            Mat::zeros(1, 5),
            Mat::zeros(1, 1),
        )
        .unwrap();
        let poles = rotorvib_ss::poles(&ss).unwrap();
        let stable = poles.iter().all(|p| p.re < 0.0);
        assert_eq!(r.stability.stable, stable);
        if stable {
            let got = r.stability.min_damping_ratio.unwrap();
            assert!(rel(got, min_damping(&poles)) < 1e-9, "{got}");
        }
    }
}

#[test]
fn positive_velocity_feedback_is_reported_unstable_with_its_poles() {
    let out = run_scenario();
    let recs = records(&out, "unstable");
    let mut expect: Vec<c64> = dashpot_poles(-60.0)
        .into_iter()
        .filter(|p| p.re > 0.0)
        .collect();
    assert!(!expect.is_empty(), "the hand-built loop is unstable");
    expect.sort_by(|a, b| a.im.total_cmp(&b.im));
    for r in recs {
        if r.controllers.is_empty() {
            assert!(r.stability.stable && r.stability.unstable_poles.is_empty());
            continue;
        }
        assert!(!r.stability.stable);
        let mut got: Vec<c64> = r
            .stability
            .unstable_poles
            .iter()
            .map(|p| c64::new(p[0], p[1]))
            .collect();
        got.sort_by(|a, b| a.im.total_cmp(&b.im));
        assert_eq!(got.len(), expect.len());
        for (g, e) in got.iter().zip(&expect) {
            assert!((g - e).norm() / e.norm() < 1e-10, "pole {g} against {e}");
        }
    }
    // The report names the unstable poles.
    let reported: Vec<&Vec<[f64; 2]>> = out
        .report
        .iter()
        .filter_map(|i| match i {
            rotorvib_assembly::run::ReportItem::Feedback(f) => Some(&f.unstable_poles),
            _ => None,
        })
        .collect();
    assert!(
        reported.iter().any(|p| p.len() == expect.len()),
        "the report carries the unstable poles: {reported:?}"
    );
}

/// The scenario's text with `from` replaced by `to`, loaded: its validation message.
fn invalid(from: &str, to: &str) -> String {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/two-mass-feedback.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains(from));
    match load_scenario(&p, &text.replacen(from, to, 1)) {
        Ok(_) => panic!("{to} was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_controllers_are_refused_with_their_place() {
    // D of the dashpot is 1×2; with one sensor it must be 1×1.
    let e = invalid(
        "sensors = [\"m1.vx\", \"m2.vx\"]\nactuators = [\"pair\"]\n",
        "sensors = [\"m1.vx\"]\nactuators = [\"pair\"]\n",
    );
    assert!(
        e.contains("controller 'dashpot': d is 1x2, expected 1x1"),
        "{e}"
    );
    let e = invalid("sensors = [\"m2.ax\"]", "sensors = [\"m2.az\"]");
    assert!(
        e.contains("controller 'lowpass': no plant output named 'm2.az'"),
        "{e}"
    );
    let e = invalid("actuators = [\"m1.fx\"]", "actuators = [\"m1.fz\"]");
    assert!(
        e.contains("neither an [[actuators]] name nor a plant input"),
        "{e}"
    );
    let e = invalid("K_lowpass_B.mtx", "K_missing_B.mtx");
    assert!(e.contains("controller 'lowpass': b"), "{e}");
    let e = invalid(
        "controllers = [\"negative\"]",
        "controllers = [\"negativ\"]",
    );
    assert!(e.contains("no controller named 'negativ'"), "{e}");
}
