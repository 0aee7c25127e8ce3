//! Harmonic control from a scenario on the two-mass structure: T against finite differences of
//! the response, u* recomputed by hand from the written T, z₀, W and R_u, the controlled response
//! against a plain harmonic run loaded with the optimal forces, and the limited optimum.

use faer::c64;
use rotorvib_assembly::run::{RunOptions, RunOutput};
use rotorvib_assembly::{load_scenario, run};
use rotorvib_io::CsvCell;
use std::path::PathBuf;

const H: f64 = 0.05; // finite-difference force step, N (the load is 100 N)
const R: f64 = 1e-4; // effort weight, (m/s²)² per N²

fn run_text(text: &str) -> RunOutput {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/scenarios/control.toml");
    let model = load_scenario(&p, text).unwrap_or_else(|e| panic!("{e}"));
    run(
        &model,
        &RunOptions {
            parallelism: rotorvib_ss::Parallelism::Sequential,
        },
    )
    .unwrap()
}

fn force(channel: &str, v: c64) -> String {
    format!(
        "{{ channel = \"{channel}\", amplitude = {}, phase_deg = {} }}",
        v.norm(),
        v.arg().to_degrees()
    )
}

fn scenario(
    load_cases: &[(&str, Vec<(&str, c64)>)],
    pair_limit: Option<f64>,
    analysis: &str,
) -> String {
    let mut s = String::from(
        "name = \"control\"\n[rotor]\nblades = 4\nrpm = 300.0\n[plant]\nkind = \"structure\"\nstructure = \"structures/two_mass_actuated.toml\"\n",
    );
    for (name, forces) in load_cases {
        let f: Vec<String> = forces.iter().map(|(c, v)| force(c, *v)).collect();
        s += &format!(
            "[[load_cases]]\nname = \"{name}\"\nforces = [{}]\n",
            f.join(", ")
        );
    }
    s += "[[sensors]]\nchannel = \"m1.ax\"\n[[sensors]]\nchannel = \"m2.ax\"\nweight = 2.0\n";
    s += "[[actuators]]\nname = \"pair\"\nterminals = [{ motion = \"m1.ax\", force = \"m1.fx\" }, { motion = \"m2.ax\", force = \"m2.fx\" }]\n";
    if let Some(f) = pair_limit {
        s += &format!("max_force_n = {f}\n");
    }
    s += "[[actuators]]\nname = \"single\"\nterminals = [{ motion = \"m2.ax\", force = \"m2.fx\" }]\nlag_corner_hz = 40.0\n";
    s += analysis;
    s
}

fn control_analysis() -> String {
    format!("[[analyses]]\nname = \"ctl\"\nkind = \"harmonic_control\"\neffort_weight = {R}\n")
}

/// The phasor written for (`load_case`, `quantity`, `row`, `column`) in the control table.
fn entry(out: &RunOutput, lc: &str, quantity: &str, row: &str, col: &str) -> c64 {
    let (_, t) = &out.tables[0];
    let text = |c: &CsvCell| match c {
        CsvCell::Text(s) => s.clone(),
        _ => String::new(),
    };
    let real = |c: &CsvCell| match c {
        CsvCell::Real(x) => *x,
        other => panic!("{other:?}"),
    };
    let r = t
        .rows
        .iter()
        .find(|r| {
            text(&r[0]) == lc
                && text(&r[1]) == "nominal"
                && text(&r[3]) == quantity
                && text(&r[4]) == row
                && text(&r[5]) == col
        })
        .unwrap_or_else(|| panic!("no {lc} {quantity} {row} {col}"));
    c64::new(real(&r[6]), real(&r[7]))
}

fn w0() -> c64 {
    c64::from_polar(100.0, 30f64.to_radians())
}

#[test]
fn t_equals_finite_differences_and_u_star_is_recomputed_from_the_table() {
    let h = c64::new(H, 0.0);
    let cases = [
        ("base", vec![("m1.fx", w0())]),
        // The pair: +u on m1, −u on m2.
        ("pair", vec![("m1.fx", w0() + h), ("m2.fx", -h)]),
        // The single actuator on m2.
        ("single", vec![("m1.fx", w0()), ("m2.fx", h)]),
    ];
    let out = run_text(&scenario(&cases, None, &control_analysis()));
    let sensors = ["m1.ax", "m2.ax"];
    let acts = ["pair", "single"];
    // The single actuator's first-order lag at 20 Hz with its corner at 40 Hz.
    let lag = c64::new(1.0, 0.0) / c64::new(1.0, 0.5);
    for (j, a) in acts.iter().enumerate() {
        let mut num = 0.0;
        let mut den = 0.0;
        for s in sensors {
            let fd = (entry(&out, a, "z0", s, "") - entry(&out, "base", "z0", s, "")) / H;
            let fd = if j == 1 { fd * lag } else { fd };
            let t = entry(&out, "base", "T", s, a);
            num += (fd - t).norm_sqr();
            den += t.norm_sqr();
        }
        let e = (num / den).sqrt();
        assert!(e < 1e-8, "T column {a}: finite-difference error {e:e}");
    }
    // u* = −(TᴴWT + R_u)⁻¹ TᴴW z₀ from the written entries, by the 2 × 2 inverse.
    let t = |i: usize, j: usize| entry(&out, "base", "T", sensors[i], acts[j]);
    let w = |i: usize| entry(&out, "base", "W", sensors[i], sensors[i]).re;
    let r = |j: usize| entry(&out, "base", "R_u", acts[j], acts[j]).re;
    let z0 = |i: usize| entry(&out, "base", "z0", sensors[i], "");
    assert_eq!((w(0), w(1), r(0), r(1)), (1.0, 2.0, R, R));
    let hm = |a: usize, b: usize| -> c64 {
        (0..2).map(|i| t(i, a).conj() * w(i) * t(i, b)).sum::<c64>()
            + if a == b {
                c64::new(r(a), 0.0)
            } else {
                c64::new(0.0, 0.0)
            }
    };
    let b = |a: usize| -> c64 { (0..2).map(|i| t(i, a).conj() * w(i) * z0(i)).sum() };
    let det = hm(0, 0) * hm(1, 1) - hm(0, 1) * hm(1, 0);
    let u = [
        -(hm(1, 1) * b(0) - hm(0, 1) * b(1)) / det,
        -(hm(0, 0) * b(1) - hm(1, 0) * b(0)) / det,
    ];
    let unorm = (u[0].norm_sqr() + u[1].norm_sqr()).sqrt();
    for j in 0..2 {
        let got = entry(&out, "base", "u_opt", "", acts[j]);
        assert!(
            (got - u[j]).norm() < 1e-10 * unorm,
            "{}: {got} vs {}",
            acts[j],
            u[j]
        );
    }
    // J of the record: Σ wᵢ|z0ᵢ + (Tu)ᵢ|² + r|u|², with the effort term declared.
    let rec = out.summary.analyses[0]
        .control
        .as_ref()
        .unwrap()
        .iter()
        .find(|r| r.load_case == "base" && !r.actuators.is_empty())
        .unwrap();
    let z: Vec<c64> = (0..2)
        .map(|i| z0(i) + t(i, 0) * u[0] + t(i, 1) * u[1])
        .collect();
    let j = (0..2).map(|i| w(i) * z[i].norm_sqr()).sum::<f64>()
        + R * (u[0].norm_sqr() + u[1].norm_sqr());
    assert!((rec.j - j).abs() < 1e-9 * rec.j0, "J {} vs {j}", rec.j);
    assert!(rec.j_terms.contains(&"u^H R_u u") && rec.j0_terms == ["y^H W y"]);
    assert!(rec.j < rec.j_passive && rec.j_passive == rec.j0);
    let c = rec.control.as_ref().unwrap();
    assert!(c.iteration.spectral_radius < 1e-12 && c.iteration.converges);
    assert_eq!(c.robustness.len(), 2);
    // Delivered forces: the pair's command, the single's command times its lag.
    assert!((c.actuators[0].force_n - u[0].norm()).abs() < 1e-10 * unorm);
    assert!((c.actuators[1].force_n - (u[1] * lag).norm()).abs() < 1e-10 * unorm);
    // The controlled response equals a plain harmonic run loaded with the delivered forces.
    let f_pair = u[0];
    let f_single = u[1] * lag;
    let loaded = [(
        "loaded",
        vec![("m1.fx", w0() + f_pair), ("m2.fx", -f_pair + f_single)],
    )];
    let out2 = run_text(&scenario(
        &loaded,
        None,
        "[[analyses]]\nname = \"h\"\nkind = \"harmonic\"\n",
    ));
    let h = &out2.summary.analyses[0].records.as_ref().unwrap()[0];
    for (s, zc) in h.sensors.iter().zip(&rec.sensors) {
        assert!(
            (s.with_devices - zc.with_devices).abs() < 1e-9 * zc.nominal,
            "{}: {} vs {}",
            s.channel,
            s.with_devices,
            zc.with_devices
        );
    }
}

#[test]
fn a_force_limit_below_the_optimum_is_reported_and_the_limited_optimum_respects_it() {
    let cases = [("base", vec![("m1.fx", w0())])];
    let free = run_text(&scenario(&cases, None, &control_analysis()));
    let rec = |o: &RunOutput| {
        o.summary.analyses[0]
            .control
            .as_ref()
            .unwrap()
            .iter()
            .find(|r| !r.actuators.is_empty())
            .unwrap()
            .clone()
    };
    let f_free = rec(&free).control.unwrap().actuators[0].force_n;
    let limit = 0.25 * f_free;
    let out = run_text(&scenario(&cases, Some(limit), &control_analysis()));
    let r = rec(&out);
    let c = r.control.as_ref().unwrap();
    assert!(c.limits_exceeded);
    assert_eq!(c.actuators[0].exceeded, vec!["force"]);
    let l = c.limited.as_ref().expect("a limited optimum");
    assert_eq!(l.at_limit, vec!["pair".to_string()]);
    assert!((l.actuators[0].force_n / limit - 1.0).abs() < 1e-9);
    assert!(l.actuators[0].exceeded.is_empty());
    assert!(
        l.j >= r.j && l.j < r.j_passive,
        "{} {} {}",
        l.j,
        r.j,
        r.j_passive
    );
}

#[test]
fn bad_actuators_are_reported_with_their_place() {
    let mut s = scenario(
        &[("base", vec![("m1.fx", w0())])],
        Some(-1.0),
        &control_analysis(),
    );
    s += "[[actuators]]\nname = \"ghost\"\nterminals = [{ motion = \"m9.ax\", force = \"m1.fx\" }]\nlag_natural_hz = 5.0\n";
    s = s.replace(
        "kind = \"harmonic_control\"",
        "kind = \"harmonic_control\"\nactuators = [\"pair\", \"nobody\"]",
    );
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/scenarios/control.toml");
    let e = load_scenario(&p, &s).unwrap_err().to_string();
    for needle in [
        "actuator 'pair': max_force_n must be a positive finite number, got -1",
        "actuator 'ghost': no plant output named 'm9.ax'",
        "actuator 'ghost': give lag_corner_hz alone",
        "analysis 'ctl': no actuator named 'nobody'",
    ] {
        assert!(e.contains(needle), "missing '{needle}' in:\n{e}");
    }
}

#[test]
fn a_set_with_a_periodic_device_is_refused_with_the_reason() {
    let mut s = scenario(
        &[("base", vec![("m1.fx", w0())])],
        None,
        &control_analysis(),
    );
    s += "[[devices]]\nname = \"aniso\"\npreset = \"anisotropic-mva\"\nterminals = [{ motion = \"m1.ax\", force = \"m1.fx\" }, { motion = \"m2.ax\", force = \"m2.fx\" }]\nparams = { mass_kg = 1.0, stiffness_x_n_per_m = 1.0e4, stiffness_y_n_per_m = 1.2e4, damping_x_n_s_per_m = 1.0, damping_y_n_s_per_m = 1.0 }\n[[device_sets]]\nname = \"p\"\ndevices = [\"aniso\"]\n";
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/scenarios/control.toml");
    let e = load_scenario(&p, &s).unwrap_err().to_string();
    assert!(
        e.contains("device set 'p' holds the periodic device 'aniso': the response is then real-linear in the actuator forces"),
        "{e}"
    );
}
