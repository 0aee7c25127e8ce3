//! Hub pendulum absorbers from a scenario: tuned in the rotating frame to (N_b ∓ 1)/rev, they
//! act at N_b/rev in the fixed frame on one whirl direction each, and their tuning follows the
//! rotor speed.

use rotorvib_assembly::run::RunOptions;
use rotorvib_assembly::{load_scenario, run};
use std::path::PathBuf;

#[test]
fn pendulums_tuned_to_nb_minus_and_plus_one_block_forward_and_backward_whirl() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/scenarios/hub_pendulums.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    let model = load_scenario(&p, &text).unwrap();
    let out = run(
        &model,
        &RunOptions {
            parallelism: rotorvib_ss::Parallelism::Sequential,
        },
    )
    .unwrap();
    let nb = out.summary.analyses[0].records.as_ref().unwrap();
    let pi = |lc: &str, set: &str| {
        nb.iter()
            .find(|r| r.load_case == lc && r.devices.join("+") == set)
            .unwrap()
            .pi_percent
    };
    // (N_b − 1)/rev: forward whirl blocked, backward barely touched; (N_b + 1)/rev the reverse.
    assert!(pi("forward", "p4") < -99.0, "{}", pi("forward", "p4"));
    assert!(pi("backward", "p4") > -20.0, "{}", pi("backward", "p4"));
    assert!(pi("backward", "p6") < -90.0, "{}", pi("backward", "p6"));
    assert!(pi("forward", "p6") > -20.0, "{}", pi("forward", "p6"));
    for lc in ["forward", "backward"] {
        assert!(pi(lc, "p4+p6") < -90.0, "{lc}: {}", pi(lc, "p4+p6"));
    }
    // Each set adds its five 10 kg bobs.
    let r = nb.iter().find(|r| r.devices.join("+") == "p4+p6").unwrap();
    assert!((r.added_mass_kg - 100.0).abs() < 1e-9);
    // Over Ω₀ ± 5 % the load moves with N_bΩ and the pendulums' frequency with Ω: the blocking
    // holds at every speed, which no fixed-frequency absorber does.
    let rpm = out.summary.analyses[1].rpm.as_ref().unwrap();
    for rec in rpm
        .iter()
        .filter(|r| r.devices == "p4" && r.load_case == "forward")
    {
        assert!(
            rec.pi_percent < -99.0,
            "{} rpm: {}",
            rec.rpm,
            rec.pi_percent
        );
    }
}
