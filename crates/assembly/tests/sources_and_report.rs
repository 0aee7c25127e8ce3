//! Errors keep their cause as a typed source (a structure file's matrix, the tuner's baseline),
//! and every analysis reaches the report as a typed item: the harmonic-control configurations
//! carry the figures of their records, and optimal control is never worse than none.

use faer::{c64, mat};
use rotorvib_assembly::run::report::ControlLine;
use rotorvib_assembly::run::{ReportItem, RunOptions};
use rotorvib_assembly::structure::{MatrixReadError, StructureError, read_matrix_source};
use rotorvib_assembly::tuning::*;
use rotorvib_assembly::{load_scenario, run};
use rotorvib_devices::{DeviceError, Element, Network, Role, SpringProps, Terminal, TerminalAxis};
use rotorvib_objective::{ParameterWeights, SensorWeights};
use rotorvib_ss::{Channel, FrequencyResponse, FrfOptions, Parallelism, Quantity, StateSpace};
use std::error::Error as _;
use std::path::{Path, PathBuf};

/// The innermost cause of an error's chain.
fn root<'a>(e: &'a (dyn std::error::Error + 'static)) -> &'a (dyn std::error::Error + 'static) {
    let mut cur = e;
    while let Some(next) = cur.source() {
        cur = next;
    }
    cur
}

#[test]
fn a_structure_matrix_that_cannot_be_read_keeps_the_readers_error() {
    let base = Path::new(env!("CARGO_TARGET_TMPDIR"));
    // A missing file: the operating system's error is the root of the chain.
    let e = read_matrix_source("no-such-folder/k.mtx", base).unwrap_err();
    let StructureError::Matrix {
        source_spec,
        source,
    } = &e
    else {
        panic!("{e:?}")
    };
    assert_eq!(source_spec, "no-such-folder/k.mtx");
    assert!(
        matches!(
            **source,
            MatrixReadError::Read(rotorvib_io::IoError::Read { .. })
        ),
        "{source:?}"
    );
    let os = root(&e)
        .downcast_ref::<std::io::Error>()
        .expect("the chain ends in the operating system's error");
    assert_eq!(os.kind(), std::io::ErrorKind::NotFound);
    // The message names the file once; the cause is reachable, not flattened into text.
    assert!(e.to_string().contains("k.mtx"), "{e}");
    assert!(e.source().is_some());
    // An unknown ending: the reference error of rotorvib-io, whole.
    let e = read_matrix_source("k.txt", base).unwrap_err();
    assert!(
        matches!(&e, StructureError::Matrix { source, .. }
            if matches!(**source, MatrixReadError::Reference(rotorvib_io::MatrixSourceError::UnknownFormat { .. }))),
        "{e:?}"
    );
    // A complex matrix where a real one is needed names the file.
    let file = base.join("complex_1x1.mtx");
    std::fs::write(
        &file,
        "%%MatrixMarket matrix array complex general\n1 1\n1.0 2.0\n",
    )
    .unwrap();
    let e = read_matrix_source("complex_1x1.mtx", base).unwrap_err();
    assert!(
        matches!(&e, StructureError::Matrix { source, .. }
            if matches!(&**source, MatrixReadError::Complex { path } if path == &file)),
        "{e:?}"
    );
}

#[test]
fn a_failing_baseline_keeps_the_fixtures_error_as_its_source() {
    // 1-DOF primary m = 1 kg, k = 1 N/m, c = 0.02 N s/m; at ω = 2 rad/s a fixture (an undamped
    // 1 kg body on a 4 N/m cushion) sits exactly on its internal resonance: J₀ is undefined.
    let sys = StateSpace::new(
        mat![[0.0, 1.0], [-1.0, -0.02]],
        mat![[0.0, 0.0], [1.0, 1.0]],
        mat![[1.0, 0.0], [1.0, 0.0]],
        mat![[0.0, 0.0], [0.0, 0.0]],
        vec![
            Channel::new("w", Quantity::Force),
            Channel::new("u", Quantity::Force),
        ],
        vec![
            Channel::new("z", Quantity::Displacement),
            Channel::new("y", Quantity::Displacement),
        ],
    )
    .unwrap();
    let frf = FrequencyResponse::prepare(&sys, &FrfOptions::auto()).unwrap();
    let part = LoopPartition::by_name(&sys, &["z"], &["y"], &["w"], &["u"]).unwrap();
    let omega = 2.0;
    let plant =
        PlantBlocks::evaluate(&sys, &frf, &part, &[omega], Parallelism::Sequential).unwrap();
    let body = Network::new(
        vec![Terminal::new("seat", TerminalAxis::Z)],
        vec!["body".into()],
        Role::Fixture,
        vec![
            Element::mass("body", 1, 1.0),
            Element::spring("cushion", 0, Some(1), SpringProps::elastic(4.0)),
        ],
    )
    .unwrap();
    let e = TuningProblem::new(TuningSetup {
        plant,
        objective: TuningObjective::SingleFrequency { omega_rad_s: omega },
        cases: vec![LoadCase {
            name: "unit".into(),
            weight: 1.0,
            load: vec![c64::new(1.0, 0.0)],
        }],
        devices: vec![AttachedDevice {
            name: "occupant".into(),
            device: Box::new(body),
            terminal_rows: vec![0],
            force_columns: vec![0],
        }],
        sensor_weights: SensorWeights::diagonal(&[1.0]).unwrap(),
        sensor_filters: Vec::new(),
        parameter_weights: ParameterWeights::zero(0),
        variables: Vec::new(),
        fixed_parameters: Vec::new(),
    })
    .unwrap_err();
    match &e {
        TuningError::Baseline {
            omega_rad_s,
            source,
        } => {
            assert_eq!(*omega_rad_s, omega);
            assert!(
                matches!(
                    **source,
                    TuningError::Device {
                        source: DeviceError::SingularInternal { .. },
                        ..
                    }
                ),
                "{source:?}"
            );
        }
        other => panic!("{other:?}"),
    }
    // The chain reaches the device's own error.
    assert!(root(&e).downcast_ref::<DeviceError>().is_some(), "{e}");
}

#[test]
fn harmonic_control_reaches_the_report_as_typed_lines() {
    let file =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/scenarios/control.toml");
    let text = "name = \"control\"\n[rotor]\nblades = 4\nrpm = 300.0\n[plant]\nkind = \"structure\"\nstructure = \"structures/two_mass_actuated.toml\"\n\
        [[load_cases]]\nname = \"hub\"\nforces = [{ channel = \"m1.fx\", amplitude = 100.0, phase_deg = 30.0 }]\n\
        [[sensors]]\nchannel = \"m1.ax\"\n[[sensors]]\nchannel = \"m2.ax\"\nweight = 2.0\n\
        [[actuators]]\nname = \"pair\"\nterminals = [{ motion = \"m1.ax\", force = \"m1.fx\" }, { motion = \"m2.ax\", force = \"m2.fx\" }]\nmax_force_n = 1.0\n\
        [[analyses]]\nname = \"ctl\"\nkind = \"harmonic_control\"\neffort_weight = 1e-4\n";
    let model = load_scenario(&file, text).unwrap_or_else(|e| panic!("{e}"));
    let out = run(
        &model,
        &RunOptions {
            parallelism: Parallelism::Sequential,
        },
    )
    .unwrap();
    let lines: Vec<&ControlLine> = out
        .report
        .iter()
        .filter_map(|r| match r {
            ReportItem::Control(c) => Some(c),
            _ => None,
        })
        .collect();
    let records = out.summary.analyses[0].control.as_ref().unwrap();
    assert_eq!(lines.len(), records.len());
    assert!(!lines.is_empty());
    for (l, r) in lines.iter().zip(records) {
        assert_eq!((l.analysis.as_str(), l.load_case.as_str()), ("ctl", "hub"));
        assert_eq!(l.pi_percent, r.pi_percent);
        assert_eq!(l.actuators, r.actuators);
        match (&l.forces_n, &r.control) {
            (Some(f), Some(c)) => {
                let expected: Vec<f64> = c.actuators.iter().map(|a| a.force_n).collect();
                assert_eq!(f, &expected);
                assert_eq!(l.limits_exceeded, c.limits_exceeded);
            }
            (None, None) => assert!(!l.limits_exceeded),
            other => panic!("{other:?}"),
        }
    }
    // Optimal control minimises J over u, and u = 0 is the passive loop: it is never worse.
    let controlled = lines.iter().find(|l| !l.actuators.is_empty()).unwrap();
    let passive = records.iter().find(|r| r.actuators.is_empty());
    if let Some(p) = passive {
        assert!(controlled.pi_percent <= p.pi_percent + 1e-9);
    }
    assert!(controlled.pi_percent < 0.0, "{}", controlled.pi_percent);
    // A 1 N limit lies far below the optimal force against a 100 N load: it is flagged.
    assert!(controlled.limits_exceeded);
}

#[test]
fn an_empty_terminal_axis_is_refused_at_its_place() {
    let file =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/scenarios/control.toml");
    let text = "name = \"axis\"\n[rotor]\nblades = 4\nrpm = 300.0\n[plant]\nkind = \"structure\"\nstructure = \"structures/two_mass_actuated.toml\"\n\
        [[devices]]\nname = \"tma1\"\npreset = \"tma\"\naxis = \" \"\nparams = { mass_kg = 1.0, stiffness_n_per_m = 1e4 }\nterminals = [{ motion = \"m2.ax\", force = \"m2.fx\" }]\n";
    let e = load_scenario(&file, text).unwrap_err().to_string();
    assert!(
        e.contains("device 'tma1': terminal axis ' ' is empty"),
        "{e}"
    );
    // At the axis key: line 11 of the text, column 8 (its value).
    assert!(e.contains(":11:8: device 'tma1': terminal axis"), "{e}");
}
