//! Tuning engine speed on the case: a 1000-state synthetic structural plant (the modes of
//! `rotorvib_ss::synth::structural`, modal form, 1–100 Hz, 0.5–3 % damping, with collocated
//! mechanical input and output maps, see [`plant`]), four MSAs
//! (8 terminals) plus an isotropic mast absorber (2 terminals), 30 performance sensors, six hub
//! loads in one load case, N_b = 5 at Ω₀ = 31.416 rad/s (25 Hz).
//!
//! 1. `single_frequency_evaluation`: one J evaluation at N_b/rev on cached blocks (set five
//!    parameters, five K(ω), the 10 × 10 loop LU, z, J) on one core. Goal ≥ 2·10⁵/s.
//! 2. `robust_tuning_whole`: the whole robust tuning, Ω ∈ Ω₀(1 ± 5 %) on 11 speeds, worst case:
//!    plant preparation and evaluation at the 11 load frequencies, problem set-up, and a
//!    3-start Nelder–Mead over the four MSA spring stiffnesses and the MVA stiffness. Goal < 1 s.
//!
//! Run: `cargo bench --bench tuning` (a short check:
//! `cargo bench --bench tuning -- --warm-up-time 1 --measurement-time 2`). docs/tuning.md holds
//! the measured medians.

use criterion::{Criterion, criterion_group, criterion_main};
use faer::{Mat, c64};
use rotorvib_assembly::tuning::{
    AttachedDevice, LoadCase, LoopPartition, PlantBlocks, RotorSpeedBand, TuningConfig,
    TuningObjective, TuningProblem, TuningSetup, TuningVariable, VariableScale,
};
use rotorvib_devices::{
    IsotropicMva, IsotropicMvaConfig, Msa, MsaConfig, SpringProps, TerminalAxis,
};
use rotorvib_objective::optimize::{GridSpacing, MultiStartConfig, NelderMeadConfig, ScalarConfig};
use rotorvib_objective::{BandStatistic, ParameterWeights, SensorWeights};
use rotorvib_ss::synth::{SplitMix64, StructuralSpec, structural};
use rotorvib_ss::{Channel, FrequencyResponse, FrfOptions, Parallelism, Quantity, StateSpace};
use std::hint::black_box;
use std::time::Duration;

const NZ: usize = 30;
const NY: usize = 10;
const NW: usize = 6;
const ROTOR_RAD_S: f64 = 31.415_926_535_897_93;
const BLADES: f64 = 5.0;

/// The modes of `synth::structural` (its modal A, left block-diagonal) with mechanical,
/// collocated input and output maps, so that the plant is a structure: for mode k with block
/// `[[σ, ω_d], [−ω_d, σ]]`, a force input enters the second state with `φ_k/√ω_d` and a
/// displacement output reads the first with `φ_k/√ω_d`, giving
/// `G(s) = Σ_k φ_k φ_kᵀ / ((s − σ_k)² + ω_dk²)` (unit modal masses, reciprocal, passive). Each
/// device terminal uses the same φ for its force input and its motion output.
fn plant() -> StateSpace {
    let n = 1000;
    let base = structural(&StructuralSpec {
        n_states: n,
        n_inputs: 1,
        n_outputs: 1,
        freq_range_hz: (1.0, 100.0),
        damping_range: (0.005, 0.03),
        dense: false,
        seed: 20_261_213,
    })
    .expect("an even state count");
    let a = base.a().clone();
    let mut rng = SplitMix64::new(99);
    // Mode shapes at the 6 load points, the 10 device terminals and the 30 sensors.
    let phi_w = Mat::<f64>::from_fn(n / 2, NW, |_, _| rng.normal());
    let phi_t = Mat::<f64>::from_fn(n / 2, NY, |_, _| rng.normal());
    let phi_z = Mat::<f64>::from_fn(n / 2, NZ, |_, _| rng.normal());
    let b = Mat::<f64>::from_fn(n, NW + NY, |i, j| {
        if i % 2 == 0 {
            return 0.0;
        }
        let k = i / 2;
        let s = 1.0 / a[(2 * k, 2 * k + 1)].sqrt();
        if j < NW {
            phi_w[(k, j)] * s
        } else {
            phi_t[(k, j - NW)] * s
        }
    });
    let c = Mat::<f64>::from_fn(NZ + NY, n, |i, j| {
        if j % 2 == 1 {
            return 0.0;
        }
        let k = j / 2;
        let s = 1.0 / a[(2 * k, 2 * k + 1)].sqrt();
        if i < NZ {
            phi_z[(k, i)] * s
        } else {
            phi_t[(k, i - NZ)] * s
        }
    });
    StateSpace::new(
        a,
        b,
        c,
        Mat::zeros(NZ + NY, NW + NY),
        Channel::numbered("f", NW + NY, Quantity::Force),
        Channel::numbered("x", NZ + NY, Quantity::Displacement),
    )
    .expect("valid plant")
}

fn partition() -> LoopPartition {
    LoopPartition {
        z_outputs: (0..NZ).collect(),
        y_outputs: (NZ..NZ + NY).collect(),
        w_inputs: (0..NW).collect(),
        u_inputs: (NW..NW + NY).collect(),
    }
}

/// Beater masses 5 % and the mast absorber 10 % of a unit modal mass, tuned by the rigid-strut
/// formula k_b = ω²m_b/2 and by k = mω² at N_b/rev as starts.
fn devices() -> (Vec<AttachedDevice>, Vec<TuningVariable>) {
    let omega0 = BLADES * ROTOR_RAD_S;
    let m_b = 0.05;
    let k0 = 0.5 * omega0 * omega0 * m_b;
    let mut devs = Vec::new();
    let mut vars = Vec::new();
    for i in 0..4 {
        devs.push(AttachedDevice {
            name: format!("msa{}", i + 1),
            device: Box::new(
                Msa::new(MsaConfig {
                    beater_mass_kg: m_b,
                    spring: SpringProps::elastic(k0).with_viscous(0.01 * k0 / omega0),
                    axis: TerminalAxis::Along(format!("strut{}", i + 1)),
                })
                .expect("valid MSA"),
            ),
            terminal_rows: vec![2 * i, 2 * i + 1],
            force_columns: vec![2 * i, 2 * i + 1],
        });
        vars.push(TuningVariable {
            device: i,
            parameter: "spring_stiffness_n_per_m".into(),
            lower: 0.5 * k0,
            upper: 2.0 * k0,
            start: None,
            scale: VariableScale::Logarithmic,
        });
    }
    let m_a = 0.1;
    let k_a = m_a * omega0 * omega0;
    devs.push(AttachedDevice {
        name: "mva".into(),
        device: Box::new(
            IsotropicMva::new(IsotropicMvaConfig {
                mass_kg: m_a,
                stiffness_n_per_m: k_a,
                rotating_damping_n_s_per_m: 2.0 * 0.02 * m_a * omega0,
                rotor_speed_rad_s: ROTOR_RAD_S,
            })
            .expect("valid MVA"),
        ),
        terminal_rows: vec![8, 9],
        force_columns: vec![8, 9],
    });
    vars.push(TuningVariable {
        device: 4,
        parameter: "stiffness_n_per_m".into(),
        lower: 0.5 * k_a,
        upper: 2.0 * k_a,
        start: None,
        scale: VariableScale::Logarithmic,
    });
    (devs, vars)
}

fn load() -> Vec<LoadCase> {
    let mut rng = SplitMix64::new(7);
    vec![LoadCase {
        name: "hub".into(),
        weight: 1.0,
        load: (0..NW)
            .map(|_| c64::new(rng.normal(), rng.normal()))
            .collect(),
    }]
}

fn problem(sys: &StateSpace, frf: &FrequencyResponse, objective: TuningObjective) -> TuningProblem {
    let plant = PlantBlocks::evaluate(
        sys,
        frf,
        &partition(),
        &objective.omegas_rad_s().expect("valid objective"),
        Parallelism::Sequential,
    )
    .expect("plant evaluates");
    let (devices, variables) = devices();
    TuningProblem::new(TuningSetup {
        plant,
        objective,
        cases: load(),
        devices,
        sensor_weights: SensorWeights::diagonal(&[1.0; NZ]).expect("valid weights"),
        sensor_filters: Vec::new(),
        fixed_parameters: Vec::new(),
        parameter_weights: ParameterWeights::zero(variables.len()),
        variables,
    })
    .expect("valid problem")
}

fn robust() -> TuningObjective {
    TuningObjective::RotorSpeed(RotorSpeedBand {
        nominal_rad_s: ROTOR_RAD_S,
        relative_halfwidth: 0.05,
        harmonic: BLADES,
        samples: 11,
        statistic: BandStatistic::WorstCase,
    })
}

fn config() -> TuningConfig {
    TuningConfig {
        multi_start: MultiStartConfig {
            starts: 3,
            seed: 2026,
            local: NelderMeadConfig {
                x_tolerance: 1e-7,
                ..NelderMeadConfig::default()
            },
        },
        scalar: ScalarConfig {
            grid_points: 41,
            spacing: GridSpacing::Logarithmic,
            x_tolerance: 1e-10,
            max_evaluations: 500,
        },
    }
}

fn bench(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let sys = plant();
    let frf = FrequencyResponse::prepare(&sys, &FrfOptions::auto()).expect("prepared");

    let mut single = problem(
        &sys,
        &frf,
        TuningObjective::SingleFrequency {
            omega_rad_s: BLADES * ROTOR_RAD_S,
        },
    );
    let x0 = single.start();
    let x1 = single
        .at(&x0.values().iter().map(|v| v * 1.01).collect::<Vec<_>>())
        .expect("inside the bounds");
    let e = single.evaluate(&x0).expect("evaluates");
    eprintln!(
        "single frequency: J = {:.4e}, J0 = {:.4e}, PI = {:.2} %",
        e.j, e.j0, e.pi_percent
    );
    let mut group = c.benchmark_group("tuning");
    let mut flip = false;
    group.bench_function("single_frequency_evaluation", |b| {
        b.iter(|| {
            flip = !flip;
            let x = if flip { &x0 } else { &x1 };
            black_box(single.evaluate(black_box(x)).expect("evaluates"))
        })
    });

    let report = {
        let mut p = problem(&sys, &frf, robust());
        p.tune(&config()).expect("tunes")
    };
    eprintln!(
        "robust tuning: J = {:.4e}, J0 = {:.4e}, PI = {:.2} %, evaluations {}, failed {}, converged {}",
        report.j,
        report.j0,
        report.pi_percent,
        report.evaluations,
        report.failed_evaluations,
        report.converged
    );
    group.sample_size(10);
    group.bench_function("robust_tuning_whole", |b| {
        b.iter(|| {
            let frf = FrequencyResponse::prepare(&sys, &FrfOptions::auto()).expect("prepared");
            let mut p = problem(&sys, &frf, robust());
            black_box(p.tune(&config()).expect("tunes"))
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(5));
    targets = bench
}
criterion_main!(benches);
