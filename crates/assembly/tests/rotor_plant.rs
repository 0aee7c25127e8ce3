//! `[plant.rotor]`: the rotor in multiblade coordinates coupled into the structure plant equals
//! the same rotor closed on the rotor-less plant as a hub impedance, f_A = K(ω) y (two independent
//! paths: state-space coupling of the second-order models against a frequency-domain loop).

use faer::{Mat, c64};
use rotorvib_assembly::load_scenario;
use rotorvib_cms::{
    BladeInertiaAtHub, BladeProperties, HubDofs, RotationSense, RotorConfig, RotorModel,
};
use rotorvib_ss::{FrequencyResponse, FrfOptions};
use std::path::PathBuf;

fn load(enabled: bool) -> rotorvib_assembly::Model {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/generic-5-blade-rotor.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    let text = text.replace(
        "[plant.rotor]\n",
        &format!("[plant.rotor]\nenabled = {enabled}\n"),
    );
    load_scenario(&p, &text).unwrap()
}

/// The scenario's rotor (generic-5-blade-rotor.toml, [plant.rotor]).
fn rotor() -> RotorModel {
    RotorModel::new(RotorConfig {
        blades: 5,
        blade: BladeProperties {
            mass_kg: 80.0,
            first_moment_kg_m: 264.0,
            inertia_kg_m2: 1161.6,
            hinge_offset_m: 0.3,
            flap_freq_hz: 5.2,
            lag_freq_hz: 1.4,
            flap_damping_ratio: 0.5,
            lag_damping_ratio: 0.15,
        },
        rotor_speed_rad_s: 10.0 * std::f64::consts::PI,
        rotation: RotationSense::CounterClockwiseFromAbove,
        hub_dofs: HubDofs::Translations,
        blade_inertia_at_hub: BladeInertiaAtHub::AlreadyInStructure,
    })
    .unwrap()
}

#[test]
fn the_coupled_rotor_equals_the_rotor_closed_as_a_hub_impedance() {
    let (off, on) = (load(false), load(true));
    assert_eq!(
        on.plant.n_states(),
        off.plant.n_states() + 6,
        "three hub-loading coordinates"
    );
    for extra in ["rotor.beta_0", "rotor.zeta_1c", "rotor.zeta_1s"] {
        assert!(
            on.plant.outputs().iter().any(|c| c.name == extra),
            "{extra}"
        );
    }
    let idx_out = |m: &rotorvib_assembly::Model, n: &str| {
        m.plant.outputs().iter().position(|c| c.name == n).unwrap()
    };
    let idx_in = |m: &rotorvib_assembly::Model, n: &str| {
        m.plant.inputs().iter().position(|c| c.name == n).unwrap()
    };
    let f_off = FrequencyResponse::prepare(&off.plant, &FrfOptions::auto()).unwrap();
    let f_on = FrequencyResponse::prepare(&on.plant, &FrfOptions::auto()).unwrap();
    let hub_y = ["hub.dx", "hub.dy", "hub.dz"].map(|n| idx_out(&off, n));
    let hub_u = ["hub.fx", "hub.fy", "hub.fz"].map(|n| idx_in(&off, n));
    let rm = rotor();
    let mut worst = 0.0f64;
    for freq_hz in [3.0, 12.5, 25.0, 41.0] {
        let w = 2.0 * std::f64::consts::PI * freq_hz;
        let (g_off, g_on) = (f_off.eval(w).unwrap(), f_on.eval(w).unwrap());
        let k = rm.dynamic_stiffness(w).unwrap();
        // (I + G_yu K) y = G_yw for every input column; z = G_zw − G_zu K y.
        let gyu = Mat::from_fn(3, 3, |i, j| g_off[(hub_y[i], hub_u[j])]);
        let lhs = Mat::from_fn(3, 3, |i, j| {
            let mut s = if i == j {
                c64::new(1.0, 0.0)
            } else {
                c64::new(0.0, 0.0)
            };
            for l in 0..3 {
                s += gyu[(i, l)] * k[(l, j)];
            }
            s
        });
        let lu = lhs.partial_piv_lu();
        for s in &off.sensors {
            let rotorvib_assembly::model::SensorChannel::Plant(output) = s.channel else {
                panic!("the rotor plant's sensors are plant outputs");
            };
            let name = &off.plant.outputs()[output].name;
            let o_on = idx_out(&on, name);
            for j in 0..off.plant.n_inputs() {
                let gyw = Mat::from_fn(3, 1, |i, _| g_off[(hub_y[i], j)]);
                let y = faer::linalg::solvers::Solve::solve(&lu, &gyw);
                let ky = &k * &y;
                let mut z = g_off[(output, j)];
                for l in 0..3 {
                    z -= g_off[(output, hub_u[l])] * ky[(l, 0)];
                }
                let r = g_on[(o_on, j)];
                let scale = z.norm().max(r.norm()).max(1e-30);
                worst = worst.max((z - r).norm() / scale);
            }
        }
    }
    assert!(worst < 1e-7, "coupled plant vs impedance loop: {worst:.2e}");
}

#[test]
fn rotor_errors_name_the_hub_channels() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/generic-5-blade-rotor.toml");
    let text = std::fs::read_to_string(&p).unwrap().replace(
        r#"hub_outputs = ["hub.dx", "hub.dy", "hub.dz"]"#,
        r#"hub_outputs = ["hub.dx", "hub.dy", "hub.az"]"#,
    );
    let e = load_scenario(&p, &text).unwrap_err().to_string();
    assert!(
        e.contains("'hub.az' is acceleration, expected displacement"),
        "{e}"
    );
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("blades = 5", "blades = 2");
    let e = load_scenario(&p, &text).unwrap_err().to_string();
    assert!(e.contains("a two-bladed rotor stays periodic"), "{e}");
}
