//! Tuning engine against closed forms: the MSA's antiresonance with a known strut stiffness, Den
//! Hartog's minimax absorber, the undamped absorber at one frequency, robust versus nominal
//! tuning over a rotor-speed band, and the baseline (fixtures in J₀, treatments out).

use faer::{Mat, c64};
use rotorvib_assembly::tuning::*;
use rotorvib_devices::{
    DeviceError, Element, Msa, MsaConfig, Network, Role, SpringProps, Terminal, TerminalAxis, Tma,
    TmaConfig, den_hartog_optimum, msa_tuning_kb,
};
use rotorvib_objective::optimize::{GridSpacing, MultiStartConfig, NelderMeadConfig, ScalarConfig};
use rotorvib_objective::{BandStatistic, ParameterWeights, SensorWeights};
use rotorvib_ss::{
    Channel, FrequencyResponse, FrfOptions, LoopBlocks, Parallelism, Quantity, StateSpace,
};
use std::f64::consts::PI;

fn cfg(starts: usize) -> TuningConfig {
    TuningConfig {
        multi_start: MultiStartConfig {
            starts,
            seed: 2026,
            local: NelderMeadConfig::default(),
        },
        scalar: ScalarConfig {
            grid_points: 41,
            spacing: GridSpacing::Linear,
            x_tolerance: 1e-12,
            max_evaluations: 1000,
        },
    }
}

fn unit_load() -> Vec<LoadCase> {
    vec![LoadCase {
        name: "unit".into(),
        weight: 1.0,
        load: vec![c64::new(1.0, 0.0)],
    }]
}

/// Two masses joined by a strut spring k_s (undamped); mass 1 on a damped ground spring.
/// Inputs `[w (force on 1), u1 (force on 1), u2 (force on 2)]`; outputs `[z = x2 (displacement),
/// y1 = a1, y2 = a2 (accelerations)]`, so the engine must convert the terminal rows.
struct TwoMass {
    m1: f64,
    m2: f64,
    kg: f64,
    cg: f64,
    ks: f64,
}

impl TwoMass {
    fn plant(&self) -> StateSpace {
        let (m1, m2, kg, cg, ks) = (self.m1, self.m2, self.kg, self.cg, self.ks);
        // x = [x1, x2, v1, v2]; acceleration rows a = M⁻¹(f − Kx − Cv).
        let acc = [
            [-(kg + ks) / m1, ks / m1, -cg / m1, 0.0],
            [ks / m2, -ks / m2, 0.0, 0.0],
        ];
        let a = Mat::<f64>::from_fn(4, 4, |i, j| match i {
            0 | 1 => {
                if j == i + 2 {
                    1.0
                } else {
                    0.0
                }
            }
            _ => acc[i - 2][j],
        });
        let inj = [[1.0 / m1, 1.0 / m1, 0.0], [0.0, 0.0, 1.0 / m2]];
        let b = Mat::<f64>::from_fn(4, 3, |i, j| if i >= 2 { inj[i - 2][j] } else { 0.0 });
        let c = Mat::<f64>::from_fn(3, 4, |i, j| match i {
            0 => f64::from(j == 1),
            _ => acc[i - 1][j],
        });
        let d = Mat::<f64>::from_fn(3, 3, |i, j| if i >= 1 { inj[i - 1][j] } else { 0.0 });
        StateSpace::new(
            a,
            b,
            c,
            d,
            vec![
                Channel::new("w", Quantity::Force),
                Channel::new("u1", Quantity::Force),
                Channel::new("u2", Quantity::Force),
            ],
            vec![
                Channel::new("x2", Quantity::Displacement),
                Channel::new("a1", Quantity::Acceleration),
                Channel::new("a2", Quantity::Acceleration),
            ],
        )
        .unwrap()
    }

    fn blocks(&self, omegas: &[f64]) -> PlantBlocks {
        let sys = self.plant();
        let frf = FrequencyResponse::prepare(&sys, &FrfOptions::auto()).unwrap();
        let part =
            LoopPartition::by_name(&sys, &["x2"], &["a1", "a2"], &["w"], &["u1", "u2"]).unwrap();
        PlantBlocks::evaluate(&sys, &frf, &part, omegas, Parallelism::Sequential).unwrap()
    }
}

const STRUT: TwoMass = TwoMass {
    m1: 10.0,
    m2: 20.0,
    kg: 1.0e6,
    cg: 200.0,
    ks: 2.0e6,
};

fn msa_device(k_b: f64, m_b: f64) -> AttachedDevice {
    AttachedDevice {
        name: "msa".into(),
        device: Box::new(
            Msa::new(MsaConfig {
                beater_mass_kg: m_b,
                spring: SpringProps::elastic(k_b),
                axis: TerminalAxis::Along("strut".into()),
            })
            .unwrap(),
        ),
        terminal_rows: vec![0, 1],
        force_columns: vec![0, 1],
    }
}

#[test]
fn msa_tuning_finds_closed_form_antiresonance_with_known_strut_stiffness() {
    let omega0 = 2.0 * PI * 25.0;
    let m_b = 2.0;
    let exact = msa_tuning_kb(omega0, m_b, STRUT.ks).unwrap();
    // Start from the rigid-strut formula (eq. 14), which ignores k_s: the tuner must correct it.
    let start = msa_tuning_kb(omega0, m_b, f64::INFINITY).unwrap();
    assert!((start / exact - 1.0).abs() > 5e-3);
    let objective = TuningObjective::SingleFrequency {
        omega_rad_s: omega0,
    };
    let mut p = TuningProblem::new(TuningSetup {
        plant: STRUT.blocks(&objective.omegas_rad_s().unwrap()),
        objective,
        cases: unit_load(),
        devices: vec![msa_device(start, m_b)],
        sensor_weights: SensorWeights::diagonal(&[1.0e12]).unwrap(),
        sensor_filters: Vec::new(),
        fixed_parameters: Vec::new(),
        parameter_weights: ParameterWeights::zero(1),
        variables: vec![TuningVariable {
            device: 0,
            parameter: "spring_stiffness_n_per_m".into(),
            lower: 0.3 * exact,
            upper: 3.0 * exact,
            start: None,
            scale: VariableScale::Logarithmic,
        }],
    })
    .unwrap();
    let r = p.tune(&cfg(1)).unwrap();
    let k = r.parameters()[0].value;
    let rel = (k / exact - 1.0).abs();
    println!(
        "msa: k_b = {k} (exact {exact}, rel {rel:.2e}), PI = {} %, evals {}",
        r.pi_percent, r.evaluations
    );
    assert!(rel < 1e-6, "k_b {k} vs {exact}: {rel:e}");
    assert_eq!(r.parameters()[0].unit, "N/m");
    assert_eq!(r.parameters()[0].start, start);
    assert!(r.pi_percent < -99.9999, "PI {}", r.pi_percent);
    assert!(r.converged && r.failed_evaluations == 0);
    assert_eq!(r.method, SearchMethod::ScalarBrent);
    assert!((r.added_mass_kg - m_b).abs() < 1e-12);
    // The devices are left at the optimum, for the stability analysis.
    let kb_dev = p.devices()[0]
        .device
        .parameters()
        .into_iter()
        .find(|q| q.name == "spring_stiffness_n_per_m")
        .unwrap()
        .value;
    assert_eq!(kb_dev, k);
}

#[test]
fn engine_matches_independent_loop_closure() {
    // The scatter + hand-written LU against rotorvib-ss's LoopBlocks::close on the same blocks,
    // with an MSA and an occupant-like fixture sharing terminal 2.
    let omega = 2.0 * PI * 23.0;
    let plant = STRUT.blocks(&[omega]);
    let blocks = acceleration_to_displacement(&plant.blocks()[0], omega);
    let msa = msa_device(3.0e4, 2.0);
    let occ = occupant();
    let k_msa = msa.device.dynamic_stiffness(omega).unwrap();
    let k_occ = occ.device.dynamic_stiffness(omega).unwrap();
    let mut ktot = Mat::<c64>::zeros(2, 2);
    for a in 0..2 {
        for b in 0..2 {
            ktot[(a, b)] += k_msa[(a, b)];
        }
    }
    ktot[(1, 1)] += k_occ[(0, 0)];
    // Two load cases with weights: J = Σ_c w_c |z_c|².
    let w1 = [c64::new(3.0, -1.0)];
    let w2 = [c64::new(-0.5, 2.0)];
    let z1 = blocks.close(ktot.as_ref(), &w1, omega).unwrap().z[0];
    let z2 = blocks.close(ktot.as_ref(), &w2, omega).unwrap().z[0];
    let mut p = TuningProblem::new(TuningSetup {
        plant,
        objective: TuningObjective::SingleFrequency { omega_rad_s: omega },
        cases: vec![
            LoadCase {
                name: "c1".into(),
                weight: 1.0,
                load: w1.to_vec(),
            },
            LoadCase {
                name: "c2".into(),
                weight: 0.25,
                load: w2.to_vec(),
            },
        ],
        devices: vec![msa, occ],
        sensor_weights: SensorWeights::diagonal(&[1.0]).unwrap(),
        sensor_filters: Vec::new(),
        fixed_parameters: Vec::new(),
        parameter_weights: ParameterWeights::zero(0),
        variables: vec![],
    })
    .unwrap();
    let z = p.closed_response(0).unwrap();
    assert!((z[0] - z1).norm() <= 1e-12 * z1.norm(), "{} vs {z1}", z[0]);
    assert!((z[1] - z2).norm() <= 1e-12 * z2.norm(), "{} vs {z2}", z[1]);
    let e = p.evaluate(&p.start()).unwrap();
    let expected = z1.norm_sqr() + 0.25 * z2.norm_sqr();
    assert!((e.j - expected).abs() <= 1e-12 * expected);
}

/// A seated-occupant-like fixture on mass 2: m_o = 80 kg on k_o, c_o.
fn occupant() -> AttachedDevice {
    let net = Network::new(
        vec![Terminal::new("seat", TerminalAxis::Z)],
        vec!["body".into()],
        Role::Fixture,
        vec![
            Element::mass("body", 1, 80.0),
            Element::spring(
                "cushion",
                0,
                Some(1),
                SpringProps::elastic(8.0e5).with_viscous(2.0e3),
            ),
        ],
    )
    .unwrap();
    AttachedDevice {
        name: "occupant".into(),
        device: Box::new(net),
        terminal_rows: vec![1],
        force_columns: vec![1],
    }
}

#[test]
fn baseline_keeps_fixtures_and_removing_treatments_gives_pi_zero() {
    let omega = 2.0 * PI * 25.0;
    let w = [c64::new(1.0, 0.5)];
    let case = || {
        vec![LoadCase {
            name: "hub".into(),
            weight: 0.7,
            load: w.to_vec(),
        }]
    };
    let objective = TuningObjective::SingleFrequency { omega_rad_s: omega };
    let weights = SensorWeights::diagonal(&[1.0e10]).unwrap();
    let mut with = TuningProblem::new(TuningSetup {
        plant: STRUT.blocks(&[omega]),
        objective: objective.clone(),
        cases: case(),
        devices: vec![msa_device(2.0e4, 2.0), occupant()],
        sensor_weights: weights.clone(),
        sensor_filters: Vec::new(),
        fixed_parameters: Vec::new(),
        parameter_weights: ParameterWeights::zero(1),
        variables: vec![TuningVariable {
            device: 0,
            parameter: "spring_stiffness_n_per_m".into(),
            lower: 1.0e4,
            upper: 1.0e5,
            start: None,
            scale: VariableScale::Logarithmic,
        }],
    })
    .unwrap();
    // J₀ with the occupant in the loop, computed independently by rotorvib-ss.
    let blocks = acceleration_to_displacement(&STRUT.blocks(&[omega]).blocks()[0], omega);
    let mut kocc = Mat::<c64>::zeros(2, 2);
    kocc[(1, 1)] = occupant().device.dynamic_stiffness(omega).unwrap()[(0, 0)];
    let z_occ = blocks.close(kocc.as_ref(), &w, omega).unwrap().z[0];
    let j0_direct = 0.7 * 1.0e10 * z_occ.norm_sqr();
    assert!((with.j0() - j0_direct).abs() <= 1e-12 * j0_direct);
    // The occupant matters: the bare-plant baseline differs clearly.
    let bare = 0.7 * 1.0e10 * (blocks.gzw[(0, 0)] * w[0]).norm_sqr();
    assert!(
        (bare / j0_direct - 1.0).abs() > 0.05,
        "{bare} vs {j0_direct}"
    );
    // Treatments removed: J = J₀, PI = 0 exactly.
    let e = with.evaluate_without_treatments().unwrap();
    assert_eq!(e.j, e.j0);
    assert_eq!(e.pi_percent, 0.0);
    // The same through a separate problem holding the fixture only.
    let mut fixture_only = TuningProblem::new(TuningSetup {
        plant: STRUT.blocks(&[omega]),
        objective,
        cases: case(),
        devices: vec![occupant()],
        sensor_weights: weights,
        sensor_filters: Vec::new(),
        fixed_parameters: Vec::new(),
        parameter_weights: ParameterWeights::zero(0),
        variables: vec![],
    })
    .unwrap();
    let e2 = fixture_only.evaluate(&fixture_only.start()).unwrap();
    assert_eq!(e2.pi_percent, 0.0);
    assert!((e2.j - with.j0()).abs() <= 1e-14 * e2.j);
    // Fixtures are not added mass.
    assert_eq!(fixture_only.added_mass_kg(), 0.0);
    assert!((with.added_mass_kg() - 2.0).abs() < 1e-12);
    // With the treatment in, J differs from J₀.
    let e3 = with.evaluate(&with.at(&[2.0e4]).unwrap()).unwrap();
    assert!(e3.pi_percent.abs() > 1.0);
}

/// 1-DOF primary M, K, C with load and device on the same mass; outputs z = y = x.
fn primary(m: f64, omega_p: f64, c: f64) -> (StateSpace, FrequencyResponse, LoopPartition) {
    let k = m * omega_p * omega_p;
    let sys = StateSpace::new(
        Mat::from_fn(2, 2, |i, j| [[0.0, 1.0], [-k / m, -c / m]][i][j]),
        Mat::from_fn(2, 2, |i, _| if i == 1 { 1.0 / m } else { 0.0 }),
        Mat::from_fn(2, 2, |_, j| f64::from(j == 0)),
        Mat::zeros(2, 2),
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
    (sys, frf, part)
}

fn tma(m_a: f64, k_a: f64, c_a: f64) -> AttachedDevice {
    AttachedDevice {
        name: "tma".into(),
        device: Box::new(
            Tma::new(TmaConfig {
                mass_kg: m_a,
                spring: SpringProps::elastic(k_a).with_viscous(c_a),
                axis: TerminalAxis::Z,
            })
            .unwrap(),
        ),
        terminal_rows: vec![0],
        force_columns: vec![0],
    }
}

fn tma_variables(k: (f64, f64, f64), c: (f64, f64, f64)) -> Vec<TuningVariable> {
    vec![
        TuningVariable {
            device: 0,
            parameter: "stiffness_n_per_m".into(),
            lower: k.0,
            upper: k.1,
            start: Some(k.2),
            scale: VariableScale::Logarithmic,
        },
        TuningVariable {
            device: 0,
            parameter: "damping_n_s_per_m".into(),
            lower: c.0,
            upper: c.1,
            start: Some(c.2),
            scale: VariableScale::Linear,
        },
    ]
}

#[test]
fn band_objective_finds_den_hartog_optimum() {
    let (m, mu) = (100.0, 0.05);
    let omega_p = 2.0 * PI * 20.0;
    let k = m * omega_p * omega_p;
    let m_a = mu * m;
    let (sys, frf, part) = primary(m, omega_p, 0.0);
    // r ∈ [0.5, 1.5] on 2000 points: r = 1 (the undamped primary's pole) is not a sample.
    let n = 2000;
    let omegas: Vec<f64> = (0..n)
        .map(|i| omega_p * (0.5 + i as f64 / (n - 1) as f64))
        .collect();
    let plant = PlantBlocks::evaluate(&sys, &frf, &part, &omegas, Parallelism::Sequential).unwrap();
    let ka0 = m_a * omega_p * omega_p;
    let cc = 2.0 * m_a * omega_p; // Den Hartog's ζ = c_a/(2 m_a ω_p)
    let mut p = TuningProblem::new(TuningSetup {
        plant,
        objective: TuningObjective::Band {
            omegas_rad_s: omegas,
            statistic: BandStatistic::WorstCase,
        },
        cases: unit_load(),
        devices: vec![tma(m_a, ka0, 0.05 * cc)],
        // J = |X/X_st|² for a unit force.
        sensor_weights: SensorWeights::diagonal(&[k * k]).unwrap(),
        sensor_filters: Vec::new(),
        fixed_parameters: Vec::new(),
        parameter_weights: ParameterWeights::zero(2),
        // The naive tuning (f, ζ) = (1, 0.05) as the start, f ∈ [0.8, 1.1], ζ ∈ [0.02, 0.4].
        variables: tma_variables(
            (0.64 * ka0, 1.21 * ka0, ka0),
            (0.02 * cc, 0.4 * cc, 0.05 * cc),
        ),
    })
    .unwrap();
    let r = p.tune(&cfg(4)).unwrap();
    let f = (r.parameters()[0].value / m_a).sqrt() / omega_p;
    let zeta = r.parameters()[1].value / cc;
    let dh = den_hartog_optimum(mu).unwrap();
    let df = f / dh.frequency_ratio - 1.0;
    let dz = zeta / dh.damping_ratio - 1.0;
    println!(
        "den hartog: f = {f:.7} ({:.7}, {:+.4} %), zeta = {zeta:.6} ({:.6}, {:+.3} %), peak {:.6}, evals {}, failed {}",
        dh.frequency_ratio,
        df * 100.0,
        dh.damping_ratio,
        dz * 100.0,
        r.j.sqrt(),
        r.evaluations,
        r.failed_evaluations
    );
    assert!(
        df.abs() < 1e-3,
        "frequency ratio {f} vs {}",
        dh.frequency_ratio
    );
    assert!(
        dz.abs() < 1e-2,
        "damping ratio {zeta} vs {}",
        dh.damping_ratio
    );
    // No tuning beats the fixed-point height √(1 + 2/μ); the optimum is close to it.
    let fixed = (1.0 + 2.0 / mu).sqrt();
    assert!(r.j.sqrt() > fixed * (1.0 - 1e-4) && r.j.sqrt() < fixed * 1.002);
    assert_eq!(r.parameters()[1].unit, "N s/m");
}

#[test]
fn single_frequency_objective_gives_undamped_absorber() {
    let (m, m_a) = (100.0, 5.0);
    let omega_p = 2.0 * PI * 20.0;
    let omega0 = 2.0 * PI * 25.0;
    let (sys, frf, part) = primary(m, omega_p, 0.0);
    let objective = TuningObjective::SingleFrequency {
        omega_rad_s: omega0,
    };
    let plant = PlantBlocks::evaluate(
        &sys,
        &frf,
        &part,
        &objective.omegas_rad_s().unwrap(),
        Parallelism::Sequential,
    )
    .unwrap();
    let exact = m_a * omega0 * omega0;
    let mut p = TuningProblem::new(TuningSetup {
        plant,
        objective,
        cases: unit_load(),
        devices: vec![tma(m_a, exact, 0.0)],
        sensor_weights: SensorWeights::diagonal(&[1.0]).unwrap(),
        sensor_filters: Vec::new(),
        fixed_parameters: Vec::new(),
        parameter_weights: ParameterWeights::zero(2),
        variables: tma_variables((0.5 * exact, 2.0 * exact, 0.8 * exact), (0.0, 200.0, 50.0)),
    })
    .unwrap();
    let r = p.tune(&cfg(1)).unwrap();
    let rel = (r.parameters()[0].value / exact - 1.0).abs();
    let zeta_a = r.parameters()[1].value / (2.0 * m_a * omega0);
    println!(
        "single frequency: k_a rel {rel:.2e}, zeta_a {zeta_a:.2e}, PI {} %, evals {}, converged {}",
        r.pi_percent, r.evaluations, r.converged
    );
    assert!(rel < 1e-6, "k_a {} vs {exact}", r.parameters()[0].value);
    assert!(zeta_a < 1e-6, "absorber damping ratio {zeta_a}");
    assert!(r.pi_percent < -99.999);
    assert!(r.converged);
}

#[test]
fn robust_tuning_is_never_worse_on_the_worst_case() {
    let (m, m_a) = (100.0, 2.0);
    let omega_p = 2.0 * PI * 15.0;
    let (sys, frf, part) = primary(m, omega_p, 2.0 * 0.02 * m * omega_p);
    let rotor = 2.0 * PI * 5.0;
    let blades = 5.0;
    let omega0 = blades * rotor;
    let robust = TuningObjective::RotorSpeed(RotorSpeedBand {
        nominal_rad_s: rotor,
        relative_halfwidth: 0.05,
        harmonic: blades,
        samples: 11,
        statistic: BandStatistic::WorstCase,
    });
    let nominal = TuningObjective::SingleFrequency {
        omega_rad_s: omega0,
    };
    // One plant evaluation serves both objectives.
    let mut omegas = robust.omegas_rad_s().unwrap();
    omegas.push(omega0);
    omegas.sort_by(f64::total_cmp);
    let plant = PlantBlocks::evaluate(&sys, &frf, &part, &omegas, Parallelism::Sequential).unwrap();
    let ka = m_a * omega0 * omega0;
    let cc = 2.0 * m_a * omega0;
    let setup = |objective: TuningObjective| TuningSetup {
        plant: plant.clone(),
        objective,
        cases: unit_load(),
        devices: vec![tma(m_a, ka, 0.1 * cc)],
        sensor_weights: SensorWeights::diagonal(&[(m * omega_p * omega_p).powi(2)]).unwrap(),
        sensor_filters: Vec::new(),
        fixed_parameters: Vec::new(),
        parameter_weights: ParameterWeights::zero(2),
        variables: tma_variables((0.7 * ka, 1.4 * ka, ka), (0.0, 0.3 * cc, 0.1 * cc)),
    };
    let mut pn = TuningProblem::new(setup(nominal)).unwrap();
    let rn = pn.tune(&cfg(3)).unwrap();
    let mut pr = TuningProblem::new(setup(robust)).unwrap();
    let rr = pr.tune(&cfg(3)).unwrap();
    // The two problems tune the same device parameters: their typed optima are interchangeable.
    let (xn, xr) = (rn.optimum.clone(), rr.optimum.clone());
    assert!(xn.same_slots(&xr));
    let worst_nominal = pr.evaluate(&xn).unwrap().j;
    let worst_robust = pr.evaluate(&xr).unwrap().j;
    let at_nominal_robust = pn.evaluate(&xr).unwrap().j;
    let at_nominal_nominal = pn.evaluate(&xn).unwrap().j;
    println!(
        "robust: worst case nominal-tuned {worst_nominal:.4e}, robust-tuned {worst_robust:.4e}; at Ω₀ {at_nominal_nominal:.3e} vs {at_nominal_robust:.3e}; evals {}",
        rr.evaluations
    );
    assert!(worst_robust <= worst_nominal);
    // The undamped nominal absorber leaves a coupled resonance inside the band: the robust one
    // is far better there, and (the price) worse at the nominal speed.
    assert!(worst_robust < 0.1 * worst_nominal);
    assert!(at_nominal_nominal <= at_nominal_robust);
    assert!((rr.j - worst_robust).abs() <= 1e-12 * worst_robust);
}

#[test]
fn singular_device_during_search_is_counted_not_fatal() {
    // m = 1 kg primary (k = 1 N/m, c = 0.1 N s/m), absorber m_a = 1 kg at ω = 2 rad/s: the grid
    // k ∈ {2, 3, 4, 5, 6} N/m hits k_a = m_a ω² = 4 exactly, an undamped internal resonance.
    let (sys, frf, part) = primary(1.0, 1.0, 0.1);
    let omega = 2.0;
    let plant =
        PlantBlocks::evaluate(&sys, &frf, &part, &[omega], Parallelism::Sequential).unwrap();
    let mut p = TuningProblem::new(TuningSetup {
        plant,
        objective: TuningObjective::SingleFrequency { omega_rad_s: omega },
        cases: unit_load(),
        devices: vec![tma(1.0, 3.0, 0.0)],
        sensor_weights: SensorWeights::diagonal(&[1.0]).unwrap(),
        sensor_filters: Vec::new(),
        fixed_parameters: Vec::new(),
        parameter_weights: ParameterWeights::zero(1),
        variables: vec![TuningVariable {
            device: 0,
            parameter: "stiffness_n_per_m".into(),
            lower: 2.0,
            upper: 6.0,
            start: None,
            scale: VariableScale::Linear,
        }],
    })
    .unwrap();
    match p.evaluate(&p.at(&[4.0]).unwrap()) {
        Err(TuningError::Device {
            source: DeviceError::SingularInternal { .. },
            ..
        }) => {}
        other => panic!("expected a singular device, got {other:?}"),
    }
    let mut c = cfg(1);
    c.scalar.grid_points = 5;
    let r = p.tune(&c).unwrap();
    assert!(r.failed_evaluations >= 1);
    assert!(r.last_failure.as_deref().unwrap().contains("tma"));
    // The blocked mass: x = 0 at k_a = 4 N/m, approached from both sides.
    assert!(
        (r.parameters()[0].value - 4.0).abs() < 1e-6,
        "{}",
        r.parameters()[0].value
    );
}

#[test]
fn invalid_setups_are_typed_errors() {
    let (sys, frf, part) = primary(1.0, 1.0, 0.1);
    let plant = PlantBlocks::evaluate(&sys, &frf, &part, &[2.0], Parallelism::Sequential).unwrap();
    let base = |variables: Vec<TuningVariable>, omega: f64| TuningSetup {
        plant: plant.clone(),
        objective: TuningObjective::SingleFrequency { omega_rad_s: omega },
        cases: unit_load(),
        devices: vec![tma(1.0, 3.0, 0.0)],
        sensor_weights: SensorWeights::diagonal(&[1.0]).unwrap(),
        sensor_filters: Vec::new(),
        fixed_parameters: Vec::new(),
        parameter_weights: ParameterWeights::zero(variables.len()),
        variables,
    };
    let var = |name: &str, lower: f64, upper: f64| TuningVariable {
        device: 0,
        parameter: name.into(),
        lower,
        upper,
        start: None,
        scale: VariableScale::Logarithmic,
    };
    let e = TuningProblem::new(base(vec![var("loss_factor", 0.01, 0.1)], 2.0)).unwrap_err();
    assert!(e.to_string().contains("not tunable"), "{e}");
    let e = TuningProblem::new(base(vec![var("stiffness_n_per_m", -1.0, 5.0)], 2.0)).unwrap_err();
    assert!(e.to_string().contains("physical range"), "{e}");
    let e = TuningProblem::new(base(vec![var("stifness", 1.0, 5.0)], 2.0)).unwrap_err();
    assert!(e.to_string().contains("no such parameter"), "{e}");
    let e = TuningProblem::new(base(vec![], 3.0)).unwrap_err();
    assert!(matches!(e, TuningError::MissingFrequency { .. }), "{e}");
    // A pole-free but plant-pole frequency is refused when the plant is evaluated.
    let (sys0, frf0, part0) = primary(1.0, 1.0, 0.0);
    assert!(matches!(
        PlantBlocks::evaluate(&sys0, &frf0, &part0, &[1.0], Parallelism::Sequential),
        Err(TuningError::Plant(_))
    ));
    // Blocks with a wrong shape.
    let b = LoopBlocks {
        gzw: Mat::zeros(1, 1),
        gzu: Mat::zeros(1, 2),
        gyw: Mat::zeros(1, 1),
        gyu: Mat::zeros(1, 1),
    };
    assert!(PlantBlocks::from_blocks(vec![1.0], vec![b], vec![Quantity::Displacement]).is_err());
}

/// The strut's terminal rows measure acceleration: as displacement they are `1/(jω)² = −1/ω²`
/// times the acceleration rows (an independent statement of the kernel's conversion).
fn acceleration_to_displacement(b: &LoopBlocks, omega: f64) -> LoopBlocks {
    let f = -1.0 / (omega * omega);
    let mut out = b.clone();
    for i in 0..out.gyu.nrows() {
        for j in 0..out.gyu.ncols() {
            out.gyu[(i, j)] *= f;
        }
        for j in 0..out.gyw.ncols() {
            out.gyw[(i, j)] *= f;
        }
    }
    out
}

/// A constant dynamic stiffness on one terminal: a test device for loops the physics would not
/// build on purpose.
#[derive(Debug)]
struct ConstantStiffness {
    k: c64,
    terminals: Vec<Terminal>,
}

impl rotorvib_devices::Device for ConstantStiffness {
    fn dynamic_stiffness_into(
        &self,
        _omega_rad_s: f64,
        mut out: faer::MatMut<'_, c64>,
    ) -> Result<(), DeviceError> {
        out[(0, 0)] = self.k;
        Ok(())
    }
    fn terminals(&self) -> &[Terminal] {
        &self.terminals
    }
    fn parameters(&self) -> Vec<rotorvib_devices::Parameter> {
        Vec::new()
    }
    fn set_parameter(&mut self, name: &str, _value: f64) -> Result<(), DeviceError> {
        Err(DeviceError::UnknownParameter {
            name: name.to_string(),
            known: String::new(),
        })
    }
    fn added_mass_kg(&self) -> f64 {
        0.0
    }
    fn role(&self) -> Role {
        Role::Treatment
    }
}

#[test]
fn the_tuner_refuses_a_single_channel_loop_that_cancels() {
    // G = 1/4 on every block at ω = 12 rad/s and K = −4(1 + ε): 1 + G_yu K = −ε, a loop whose
    // own condition number is 1 but which cancels to rounding. The tuner closes it with
    // rotorvib-ss's kernel and must refuse it as that kernel does.
    let omega = 12.0;
    let g = |_, _| c64::new(0.25, 0.0);
    let blocks = LoopBlocks {
        gzw: Mat::from_fn(1, 1, g),
        gzu: Mat::from_fn(1, 1, g),
        gyw: Mat::from_fn(1, 1, g),
        gyu: Mat::from_fn(1, 1, g),
    };
    let problem = |k: c64| {
        TuningProblem::new(TuningSetup {
            plant: PlantBlocks::from_blocks(
                vec![omega],
                vec![blocks.clone()],
                vec![Quantity::Displacement],
            )
            .unwrap(),
            objective: TuningObjective::SingleFrequency { omega_rad_s: omega },
            cases: vec![LoadCase {
                name: "w".into(),
                weight: 1.0,
                load: vec![c64::new(1.0, 0.0)],
            }],
            devices: vec![AttachedDevice {
                name: "k".into(),
                device: Box::new(ConstantStiffness {
                    k,
                    terminals: vec![Terminal::new("a", TerminalAxis::Z)],
                }),
                terminal_rows: vec![0],
                force_columns: vec![0],
            }],
            sensor_weights: SensorWeights::diagonal(&[1.0]).unwrap(),
            sensor_filters: Vec::new(),
            fixed_parameters: Vec::new(),
            parameter_weights: ParameterWeights::zero(0),
            variables: vec![],
        })
        .unwrap()
    };
    let mut cancelling = problem(c64::new(-4.0 * (1.0 + f64::EPSILON), 0.0));
    match cancelling.evaluate(&cancelling.start()) {
        Err(TuningError::Loop(rotorvib_ss::SsError::IllPosedLoop { omega_rad_s, rcond })) => {
            assert_eq!(omega_rad_s, omega);
            assert!(rcond < rotorvib_ss::ILL_POSED_RCOND, "rcond {rcond}");
        }
        other => panic!("expected an ill-posed loop, got {other:?}"),
    }
    // A loop 1e-6 from cancelling is valid: z = G w − G K y with y = G w/(1 + G K).
    let k = c64::new(-4.0 * (1.0 - 1e-6), 0.0);
    let mut near = problem(k);
    let e = near.evaluate(&near.start()).unwrap();
    let gw = c64::new(0.25, 0.0);
    let y = gw / (c64::new(1.0, 0.0) + gw * k);
    let z = gw - gw * k * y;
    assert!(
        (e.j - z.norm_sqr()).abs() <= 1e-6 * z.norm_sqr(),
        "{} vs {}",
        e.j,
        z.norm_sqr()
    );
}
