//! `kind = "interconnect"` plants: subsystems of different origin joined by named signals.

use rotorvib_assembly::load_scenario;
use rotorvib_ss::{FrequencyResponse, FrfOptions};
use std::path::PathBuf;

fn path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/scenarios/mixed_source.toml")
}

#[test]
fn the_servo_drives_the_structure_through_the_signal_of_its_name() {
    let p = path();
    let text = std::fs::read_to_string(&p).unwrap();
    let mixed = load_scenario(&p, &text).unwrap();
    // The structure alone, as a plant of its own.
    let alone_text = text.split("[[plant.subsystems]]").next().unwrap().replace(
        "[plant]\nkind = \"interconnect\"",
        "[plant]\nkind = \"structure\"\nstructure = \"structures/hub_xy.toml\"",
    ) + &text[text.find("[[load_cases]]").unwrap()..];
    let alone = load_scenario(&p, &alone_text).unwrap();
    let inputs: Vec<&str> = mixed
        .plant
        .inputs()
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    // hub.fx is driven internally; the command, the free load and the flight control remain.
    assert!(
        inputs.contains(&"act.cmd") && inputs.contains(&"hub.fy"),
        "{inputs:?}"
    );
    assert!(!inputs.contains(&"hub.fx"), "{inputs:?}");
    // 12 structural + 2 servo + 4 flight (u, w, q, θ) states.
    assert_eq!(mixed.plant.n_states(), alone.plant.n_states() + 2 + 4);
    let fm = FrequencyResponse::prepare(&mixed.plant, &FrfOptions::auto()).unwrap();
    let fa = FrequencyResponse::prepare(&alone.plant, &FrfOptions::auto()).unwrap();
    let col = |ss: &rotorvib_ss::StateSpace, n: &str| {
        ss.inputs().iter().position(|c| c.name == n).unwrap()
    };
    let row = |ss: &rotorvib_ss::StateSpace, n: &str| {
        ss.outputs().iter().position(|c| c.name == n).unwrap()
    };
    let (wa, za) = (2.0 * std::f64::consts::PI * 40.0, 0.6);
    for f_hz in [5.0, 25.0, 60.0] {
        let w = 2.0 * std::f64::consts::PI * f_hz;
        let (gm, ga) = (fm.eval(w).unwrap(), fa.eval(w).unwrap());
        // Servo by its closed form: g ω_a² / (ω_a² − ω² + 2jζ ω_a ω).
        let servo = faer::c64::new(500.0 * wa * wa, 0.0)
            / faer::c64::new(wa * wa - w * w, 2.0 * za * wa * w);
        for out in ["cabin.ax", "hub.ay", "cabin.ay"] {
            let expected = ga[(row(&alone.plant, out), col(&alone.plant, "hub.fx"))] * servo;
            let got = gm[(row(&mixed.plant, out), col(&mixed.plant, "act.cmd"))];
            assert!(
                (got - expected).norm() <= 1e-10 * expected.norm().max(1e-300),
                "{out} at {f_hz} Hz: {got} vs {expected}"
            );
            let direct_a = ga[(row(&alone.plant, out), col(&alone.plant, "hub.fy"))];
            let direct_m = gm[(row(&mixed.plant, out), col(&mixed.plant, "hub.fy"))];
            assert!((direct_a - direct_m).norm() <= 1e-12 * direct_a.norm().max(1e-300));
        }
    }
}

#[test]
fn join_errors_name_the_signals() {
    let p = path();
    let text = std::fs::read_to_string(&p).unwrap();
    // A second actuator on the same force: driven twice.
    let twice = text.replace(
        "[[plant.subsystems]]\nname = \"flight\"",
        "[[plant.subsystems]]\nname = \"act2\"\n[plant.subsystems.servo]\ncommand = \"act2.cmd\"\noutput = \"hub.fx\"\noutput_quantity = \"force\"\nbandwidth_hz = 40.0\ndamping_ratio = 0.6\n\n[[plant.subsystems]]\nname = \"flight\"",
    );
    let e = load_scenario(&p, &twice).unwrap_err().to_string();
    assert!(e.contains("driven twice") && e.contains("hub.fx"), "{e}");
    // A displacement output named like a force input: quantities differ.
    let mismatch = text.replace(
        "output_quantity = \"force\"",
        "output_quantity = \"displacement\"",
    );
    let e = load_scenario(&p, &mismatch).unwrap_err().to_string();
    assert!(
        e.contains("hub.fx") && e.contains("displacement") && e.contains("force"),
        "{e}"
    );
    // A missing derivative is named.
    let missing = text.replace("m_q = -1.2 ", "");
    let e = load_scenario(&p, &missing).unwrap_err().to_string();
    assert!(
        e.contains("subsystem 'flight': derivative 'm_q' is missing"),
        "{e}"
    );
}

#[test]
fn flight_poles_are_reported_apart_and_stay_out_of_the_verdict() {
    let p = path();
    let text = std::fs::read_to_string(&p).unwrap();
    let model = load_scenario(&p, &text).unwrap();
    let out = rotorvib_assembly::run(
        &model,
        &rotorvib_assembly::RunOptions {
            parallelism: rotorvib_ss::Parallelism::Sequential,
        },
    )
    .unwrap();
    let st = out.summary.analyses[1].stability.as_ref().unwrap();
    // u, w, q, θ: four flight poles; these derivatives give an unstable phugoid (as a bare
    // helicopter has), which says nothing about the structure: the verdict stays stable.
    assert_eq!(st.flight_poles.len(), 4, "{:?}", st.flight_poles);
    assert!(
        st.flight_poles.iter().any(|p| p[0] > 0.0),
        "{:?}",
        st.flight_poles
    );
    assert!(st.stable && st.unstable_poles.is_empty());
    // The flight poles are the eigenvalues of the longitudinal matrix alone (the block is not
    // coupled here): their sum is its trace X_u + Z_w + M_q = −0.02 − 0.7 − 1.2.
    let trace: f64 = st.flight_poles.iter().map(|p| p[0]).sum();
    assert!((trace - (-1.92)).abs() < 1e-9, "{trace}");
    let h = &out.summary.analyses[0].records.as_ref().unwrap()[0];
    assert!(h.stability.stable);
}
