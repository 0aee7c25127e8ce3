//! `[plant.flight]`: a flight-mechanics block in place of the default helicopter's free
//! rigid-body modes (scenarios/generic-5-blade-flight.toml).

use rotorvib_assembly::load_scenario;
use std::path::PathBuf;

fn load(name: &str) -> rotorvib_assembly::Model {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/{name}"));
    let text = std::fs::read_to_string(&p).unwrap();
    load_scenario(&p, &text).unwrap()
}

#[test]
fn the_flight_block_replaces_the_rigid_modes_and_leaves_the_elastic_ones() {
    let (free, flight) = (
        load("generic-5-blade.toml"),
        load("generic-5-blade-flight.toml"),
    );
    // 12 rigid modal states out, 9 flight states (u w q θ v p r φ ψ) and 3 CG positions in.
    assert_eq!(flight.plant.n_states(), free.plant.n_states());
    assert_eq!(flight.flight_states.len(), 1);
    assert_eq!(flight.flight_states[0].len(), 12);
    let thr = free.rigid_body_threshold_rad_s;
    let elastic = |m: &rotorvib_assembly::Model, skip_flight: bool| {
        let all = rotorvib_ss::poles(&m.plant).unwrap();
        let fl = if skip_flight {
            rotorvib_assembly::loops::flight_poles(m, &m.plant).unwrap()
        } else {
            Vec::new()
        };
        let mut v: Vec<_> = all
            .into_iter()
            .filter(|p| {
                p.norm() >= thr
                    && !fl
                        .iter()
                        .any(|f| (f - p).norm() <= 1e-8 * p.norm().max(1.0))
            })
            .collect();
        v.sort_by(|a, b| a.im.total_cmp(&b.im).then(a.re.total_cmp(&b.re)));
        v
    };
    let (e0, e1) = (elastic(&free, false), elastic(&flight, true));
    assert_eq!(e0.len(), e1.len());
    for (a, b) in e0.iter().zip(&e1) {
        assert!((a - b).norm() <= 1e-8 * a.norm(), "{a} vs {b}");
    }
    // The flight poles: their sum is the trace of the flight block's A,
    // X_u + Z_w + M_q + Y_v + L_p + N_r = −0.02 − 0.8 − 1.5 − 0.1 − 6.0 − 0.8.
    let fl = rotorvib_assembly::loops::flight_poles(&flight, &flight.plant).unwrap();
    assert_eq!(fl.len(), 12);
    let trace: f64 = fl.iter().map(|p| p.re).sum();
    assert!((trace + 9.22).abs() < 1e-6, "{trace}");
}

#[test]
fn flight_needs_a_free_structure_and_six_motions_of_one_point() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/generic-5-blade-flight.toml");
    let text = std::fs::read_to_string(&p).unwrap().replace(
        r#"reference_outputs = ["hub.dx", "hub.dy", "hub.dz", "hub.rx", "hub.ry", "hub.rz"]"#,
        r#"reference_outputs = ["hub.dx", "hub.dy", "hub.az", "hub.rx", "hub.ry", "hub.rz"]"#,
    );
    let e = load_scenario(&p, &text).unwrap_err().to_string();
    assert!(e.contains("'hub.az' is not the displacement"), "{e}");
}

#[test]
fn servo_actuators_drive_the_flight_block_by_signal_name() {
    let (flight, servo) = (
        load("generic-5-blade-flight.toml"),
        load("generic-5-blade-flight-servo.toml"),
    );
    assert_eq!(
        servo.plant.n_states(),
        flight.plant.n_states() + 4,
        "two 2nd-order servos"
    );
    let inputs: Vec<&str> = servo
        .plant
        .inputs()
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert!(
        inputs.contains(&"coll.cmd") && inputs.contains(&"lon.cmd"),
        "{inputs:?}"
    );
    assert!(!inputs.contains(&"collective") && !inputs.contains(&"longitudinal"));
    // The nested structure's flight states are found inside the interconnect: 12 flight poles,
    // the same as without the servos (the servos feed the block, the block does not feed them).
    let fl = rotorvib_assembly::loops::flight_poles(&servo, &servo.plant).unwrap();
    assert_eq!(fl.len(), 12);
    let trace: f64 = fl.iter().map(|p| p.re).sum();
    assert!((trace + 9.22).abs() < 1e-6, "{trace}");
    // The servo poles: −ζω_a ± jω_a√(1 − ζ²), ω_a = 2π·8 rad/s, ζ = 0.7, twice.
    let wa = 2.0 * std::f64::consts::PI * 8.0;
    let target = faer::c64::new(-0.7 * wa, wa * (1.0f64 - 0.49).sqrt());
    let poles = rotorvib_ss::poles(&servo.plant).unwrap();
    let near = poles
        .iter()
        .filter(|p| (**p - target).norm() < 1e-6 * wa)
        .count();
    assert_eq!(near, 2, "servo poles");
}
