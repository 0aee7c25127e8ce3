//! The anisotropic mast absorber in a scenario: harmonic closure and Floquet stability, checked
//! against the time-invariant path where the two must agree (k_x = k_y), and against the
//! physics where they must not (k_x ≠ k_y).

use rotorvib_assembly::loops::{Layout, closed_loop_poles};
use rotorvib_assembly::run::RunOptions;
use rotorvib_assembly::{load_scenario, run};
use std::path::PathBuf;

fn scenario() -> (PathBuf, String) {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/scenarios/mva_periodic.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    (p, text)
}

fn options() -> RunOptions {
    RunOptions {
        parallelism: rotorvib_ss::Parallelism::Sequential,
    }
}

#[test]
fn equal_stiffnesses_reproduce_the_isotropic_absorber_and_its_poles() {
    let (p, text) = scenario();
    let model = load_scenario(&p, &text).unwrap();
    let out = run(&model, &options()).unwrap();
    let records = out.summary.analyses[0].records.as_ref().unwrap();
    for lc in ["inplane", "fx-0"] {
        let find = |set: &str| {
            records
                .iter()
                .find(|r| r.load_case == lc && r.devices == [set])
                .unwrap()
        };
        let (iso, equal) = (find("iso"), find("equal"));
        // Harmonic balance and K(ω) agree to rounding on every sensor.
        for (a, b) in iso.sensors.iter().zip(&equal.sensors) {
            assert!(
                (a.with_devices - b.with_devices).abs() <= 1e-10 * a.with_devices.max(1e-30),
                "{lc} {}: {} vs {}",
                a.channel,
                a.with_devices,
                b.with_devices
            );
        }
        let hb = equal.harmonic_balance.as_ref().unwrap();
        assert!(hb.converged && hb.harmonics >= 5, "{hb:?}");
        // One 20 kg absorber in both.
        assert!((iso.added_mass_kg - 20.0).abs() < 1e-12);
        assert!((equal.added_mass_kg - 20.0).abs() < 1e-12);
    }
    // Floquet multipliers of the time-invariant loop are e^{λT}, T = π/Ω: compare the largest
    // with the poles of the same loop closed through the isotropic absorber's realization.
    let iso_i = model
        .devices
        .iter()
        .position(|d| d.recipe.name == "iso")
        .unwrap();
    let dev = model.devices[iso_i]
        .recipe
        .build(model.rotor.omega_rad_s)
        .unwrap();
    let layout = Layout::new(&model, &[iso_i]);
    let omega = 5.0 * model.rotor.omega_rad_s;
    let (poles, _) = closed_loop_poles(&model, &layout, &[(iso_i, dev.as_ref())], omega).unwrap();
    let t = std::f64::consts::PI / model.rotor.omega_rad_s;
    let expected = poles
        .iter()
        .filter(|p| p.norm() >= model.rigid_body_threshold_rad_s)
        .map(|p| (p.re * t).exp())
        .fold(0.0f64, f64::max);
    let equal = records.iter().find(|r| r.devices == ["equal"]).unwrap();
    let mu = equal.stability.max_floquet_multiplier.unwrap();
    assert!(
        (mu - expected).abs() < 1e-6 * expected,
        "Floquet {mu} vs e^(max Re λ T) = {expected}"
    );
    assert!(equal.stability.stable && equal.stability.min_damping_ratio.is_none());
}

#[test]
fn unequal_stiffnesses_spread_the_response_and_depend_on_the_whirl_direction() {
    let (p, text) = scenario();
    let model = load_scenario(&p, &text).unwrap();
    let out = run(&model, &options()).unwrap();
    let records = out.summary.analyses[0].records.as_ref().unwrap();
    let get = |lc: &str, set: &str| {
        records
            .iter()
            .find(|r| r.load_case == lc && r.devices == [set])
            .unwrap()
    };
    // The anisotropy moves part of the response to ω ± 2Ω: the response at ω differs from the
    // isotropic absorber with the same mass.
    let (equal, split) = (get("inplane", "equal"), get("inplane", "split"));
    let rel = (equal.j - split.j).abs() / equal.j;
    assert!(rel > 1e-3, "anisotropy changed J by only {rel}");
    assert!(split.harmonic_balance.as_ref().unwrap().converged);
    assert!(split.stability.stable);
    assert!(split.stability.max_floquet_multiplier.unwrap() < 1.0);
}

#[test]
fn periodic_devices_are_refused_where_only_k_of_omega_is_defined() {
    let (p, text) = scenario();
    let bad = format!(
        "{text}\n[[analyses]]\nname = \"s\"\nkind = \"sweep\"\nfreq_hz = [10.0, 40.0]\ndevice_sets = [\"split\"]\n[[device_sets]]\nname = \"two\"\ndevices = [\"equal\", \"split\"]\n"
    );
    let e = load_scenario(&p, &bad).unwrap_err().to_string();
    assert!(
        e.contains("holds the periodic device 'split', which only harmonic analyses evaluate"),
        "{e}"
    );
    assert!(
        e.contains("at most one periodic device (anisotropic-mva) per set"),
        "{e}"
    );
}
