//! The rotor in multiblade coordinates: the Coleman transform, time invariance of the transformed
//! rotating-frame equations, the fixed-frame frequencies against their closed forms, which
//! coordinates load the hub, physical limits of the hub impedance, and ground resonance.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side, c64};
use rotorvib_cms::*;
use rotorvib_ss::Quantity;
use std::f64::consts::PI;

fn blade(flap_hz: f64, lag_hz: f64, xi_f: f64, xi_l: f64) -> BladeProperties {
    // A uniform 7 m blade of 10 kg/m hinged at 0.35 m: M_b = 70 kg, S_b = 245 kg·m,
    // I_b = 1143.33 kg·m².
    let (m, l) = (10.0, 7.0);
    BladeProperties {
        mass_kg: m * l,
        first_moment_kg_m: m * l * l / 2.0,
        inertia_kg_m2: m * l * l * l / 3.0,
        hinge_offset_m: 0.35,
        flap_freq_hz: flap_hz,
        lag_freq_hz: lag_hz,
        flap_damping_ratio: xi_f,
        lag_damping_ratio: xi_l,
    }
}

const OMEGA: f64 = 27.0;

fn config(blades: usize, hub: HubDofs, rotation: RotationSense) -> RotorConfig {
    RotorConfig {
        blades,
        blade: blade(
            1.05 * OMEGA / (2.0 * PI),
            0.7 * OMEGA / (2.0 * PI),
            0.03,
            0.08,
        ),
        rotor_speed_rad_s: OMEGA,
        rotation,
        hub_dofs: hub,
        blade_inertia_at_hub: BladeInertiaAtHub::Included,
    }
}

fn max_abs(a: &Mat<f64>) -> f64 {
    let mut m = 0.0f64;
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            m = m.max(a[(i, j)].abs());
        }
    }
    m
}

fn max_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    max_abs(&(a - b))
}

/// First-order A of `M q̈ + C q̇ + K q = 0`.
fn first_order(m: &Mat<f64>, c: &Mat<f64>, k: &Mat<f64>) -> Mat<f64> {
    let n = m.nrows();
    let llt = m.llt(Side::Lower).expect("mass positive definite");
    let mk = llt.solve(k);
    let mc = llt.solve(c);
    Mat::from_fn(2 * n, 2 * n, |i, j| {
        if i < n {
            if j == n + i { 1.0 } else { 0.0 }
        } else if j < n {
            -mk[(i - n, j)]
        } else {
            -mc[(i - n, j - n)]
        }
    })
}

fn sub(a: &Mat<f64>, idx: &[usize]) -> Mat<f64> {
    Mat::from_fn(idx.len(), idx.len(), |i, j| a[(idx[i], idx[j])])
}

/// Greedy nearest matching; returns the largest |analytic − computed| / |analytic|.
fn match_eigs(analytic: &[c64], computed: &[c64]) -> f64 {
    assert_eq!(analytic.len(), computed.len());
    let mut used = vec![false; computed.len()];
    let mut worst = 0.0f64;
    for a in analytic {
        let (mut best, mut bd) = (usize::MAX, f64::INFINITY);
        for (i, c) in computed.iter().enumerate() {
            if !used[i] && (a - c).norm() < bd {
                best = i;
                bd = (a - c).norm();
            }
        }
        used[best] = true;
        worst = worst.max(bd / a.norm().max(1.0));
    }
    worst
}

#[test]
fn coleman_transform_round_trips() {
    for nb in [3usize, 4, 5, 7] {
        for psi in [0.0, 0.4, 2.3, -5.1] {
            let ct = coleman_transform(nb, psi).unwrap();
            assert_eq!(ct.harmonics.len(), nb);
            let id1 = &ct.t_inv * &ct.t;
            let id2 = &ct.t * &ct.t_inv;
            let eye = Mat::<f64>::identity(nb, nb);
            let e1 = max_diff(&id1, &eye);
            let e2 = max_diff(&id2, &eye);
            assert!(
                e1 < 1e-14 && e2 < 1e-14,
                "N_b = {nb}, ψ = {psi}: {e1:e} {e2:e}"
            );
            // dT/dψ against a central difference.
            let h = 1e-6;
            let (tp, tm) = (
                coleman_transform(nb, psi + h).unwrap().t,
                coleman_transform(nb, psi - h).unwrap().t,
            );
            let fd = (tp - tm) * (0.5 / h);
            assert!(max_diff(&fd, &ct.dt_dpsi) < 1e-8);
        }
    }
    assert_eq!(
        multiblade_harmonics(6),
        vec![
            MultibladeHarmonic::Collective,
            MultibladeHarmonic::Cosine(1),
            MultibladeHarmonic::Sine(1),
            MultibladeHarmonic::Cosine(2),
            MultibladeHarmonic::Sine(2),
            MultibladeHarmonic::Differential
        ]
    );
}

#[test]
fn one_and_two_bladed_rotors_are_refused() {
    for nb in [0usize, 1, 2] {
        let err = RotorModel::new(config(
            nb,
            HubDofs::Translations,
            RotationSense::CounterClockwiseFromAbove,
        ))
        .unwrap_err();
        assert_eq!(err, RotorError::TooFewBlades { blades: nb });
        assert!(
            err.to_string()
                .contains("a two-bladed rotor stays periodic in multiblade coordinates"),
            "{err}"
        );
    }
}

#[test]
fn bad_parameters_are_typed_errors() {
    let mut cfg = config(
        4,
        HubDofs::Translations,
        RotationSense::CounterClockwiseFromAbove,
    );
    cfg.blade.flap_freq_hz = 0.9 * OMEGA / (2.0 * PI);
    let e = RotorModel::new(cfg.clone()).unwrap_err();
    assert!(
        matches!(
            e,
            RotorError::BadParameter {
                name: "blade.flap_freq_hz",
                ..
            }
        ),
        "{e}"
    );
    cfg.blade.flap_freq_hz = 1.05 * OMEGA / (2.0 * PI);
    cfg.blade.first_moment_kg_m = 1e4;
    let e = RotorModel::new(cfg.clone()).unwrap_err();
    assert!(matches!(
        e,
        RotorError::BadParameter {
            name: "blade.first_moment_kg_m",
            ..
        }
    ));
    cfg.blade.first_moment_kg_m = 245.0;
    cfg.rotor_speed_rad_s = f64::NAN;
    assert!(RotorModel::new(cfg).is_err());
}

/// The transformed rotating-frame equations do not depend on ψ and equal the closed form.
#[test]
fn isotropic_rotor_is_time_invariant_in_multiblade_coordinates() {
    let mut worst = 0.0f64;
    for nb in [3usize, 4, 5, 6] {
        for hub in [HubDofs::Translations, HubDofs::TranslationsAndTilt] {
            for rot in [
                RotationSense::CounterClockwiseFromAbove,
                RotationSense::ClockwiseFromAbove,
            ] {
                for inertia in [
                    BladeInertiaAtHub::Included,
                    BladeInertiaAtHub::AlreadyInStructure,
                ] {
                    let mut cfg = config(nb, hub, rot);
                    cfg.blade_inertia_at_hub = inertia;
                    let r = RotorModel::new(cfg).unwrap();
                    let cf = r.matrices();
                    let scale = [max_abs(&cf.m), max_abs(&cf.c), max_abs(&cf.k)];
                    for psi in [0.0, 0.37, 1.9, 4.4] {
                        let mb = r.multiblade_from_rotating(psi);
                        for (i, (a, b)) in [(&mb.m, &cf.m), (&mb.c, &cf.c), (&mb.k, &cf.k)]
                            .into_iter()
                            .enumerate()
                        {
                            let e = max_diff(a, b) / scale[i];
                            worst = worst.max(e);
                            assert!(
                                e < 1e-13,
                                "N_b = {nb}, {hub:?}, {rot:?}, {inertia:?}, ψ = {psi}, matrix {i}: {e:e}"
                            );
                        }
                    }
                    // The rotating-frame matrices themselves are periodic, not constant.
                    let (r0, r1) = (
                        r.rotating_frame_matrices(0.0),
                        r.rotating_frame_matrices(0.5),
                    );
                    assert!(max_diff(&r0.m, &r1.m) > 1e-3 * max_abs(&r0.m));
                }
            }
        }
    }
    eprintln!("largest relative ψ-dependence / closed-form mismatch: {worst:e}");
}

/// With the hub fixed, collective and differential modes stay at the rotating frequency and
/// cyclic order-n modes appear at ν ± nΩ: s_fixed = s_rot ± jnΩ exactly, damping included.
#[test]
fn hub_fixed_fixed_frame_frequencies_match_closed_forms() {
    for nb in [3usize, 4, 5, 6] {
        let r = RotorModel::new(config(
            nb,
            HubDofs::TranslationsAndTilt,
            RotationSense::CounterClockwiseFromAbove,
        ))
        .unwrap();
        let m = r.matrices();
        let nh = r.hub_dofs().len();
        let idx: Vec<usize> = (nh..m.m.nrows()).collect();
        let a = first_order(&sub(&m.m, &idx), &sub(&m.c, &idx), &sub(&m.k, &idx));
        let computed = a.eigenvalues().unwrap();
        let (nu_f, nu_l) = r.rotating_frequencies_rad_s();
        let b = &r.config().blade;
        let mut analytic = Vec::new();
        for (nu, xi) in [(nu_f, b.flap_damping_ratio), (nu_l, b.lag_damping_ratio)] {
            let s = c64::new(-xi * nu, nu * (1.0 - xi * xi).sqrt());
            for h in multiblade_harmonics(nb) {
                let n = h.order() as f64;
                match h {
                    MultibladeHarmonic::Sine(_) => {} // counted with its cosine
                    MultibladeHarmonic::Cosine(_) => {
                        for sr in [s, s.conj()] {
                            analytic.push(sr + c64::new(0.0, n * OMEGA));
                            analytic.push(sr - c64::new(0.0, n * OMEGA));
                        }
                    }
                    _ => {
                        analytic.push(s);
                        analytic.push(s.conj());
                    }
                }
            }
        }
        let err = match_eigs(&analytic, &computed);
        eprintln!("N_b = {nb}: largest relative eigenvalue error {err:e}");
        assert!(err < 1e-10, "N_b = {nb}: {err:e}");
        // The lag cyclic pair explicitly: regressive |ν_ζ − Ω| and progressive ν_ζ + Ω.
        let nd = nu_l * (1.0 - b.lag_damping_ratio.powi(2)).sqrt();
        for target in [(nd - OMEGA).abs(), nd + OMEGA] {
            let hit = computed
                .iter()
                .map(|l| (l.im.abs() - target).abs())
                .fold(f64::INFINITY, f64::min);
            assert!(
                hit < 1e-9 * target,
                "lag cyclic at {target} rad/s: miss {hit:e}"
            );
        }
    }
}

/// Only β_0, β_1c, β_1s, ζ_1c, ζ_1s couple to the hub; the differential and reactionless rows are
/// zero in the closed form and in the transformed rotating-frame equations.
#[test]
fn only_collective_and_cyclic_coordinates_load_the_hub() {
    for nb in [4usize, 5, 6, 7] {
        let r = RotorModel::new(config(
            nb,
            HubDofs::TranslationsAndTilt,
            RotationSense::ClockwiseFromAbove,
        ))
        .unwrap();
        let nh = r.hub_dofs().len();
        let expected: Vec<&str> = vec!["beta_0", "beta_1c", "beta_1s", "zeta_1c", "zeta_1s"];
        let loading: Vec<&str> = r
            .coordinates()
            .iter()
            .filter(|q| q.loads_hub)
            .map(|q| q.name.as_str())
            .collect();
        assert_eq!(loading, expected);
        let cf = r.matrices();
        let mb = r.multiblade_from_rotating(1.234);
        for (j, q) in r.coordinates().iter().enumerate() {
            let col = nh + j;
            let mut coupling = 0.0f64;
            let mut coupling_num = 0.0f64;
            for mat in 0..3 {
                let (a, b) = match mat {
                    0 => (&cf.m, &mb.m),
                    1 => (&cf.c, &mb.c),
                    _ => (&cf.k, &mb.k),
                };
                for h in 0..nh {
                    coupling = coupling.max(a[(h, col)].abs()).max(a[(col, h)].abs());
                    coupling_num = coupling_num.max(b[(h, col)].abs()).max(b[(col, h)].abs());
                }
            }
            let scale = max_abs(&cf.m).max(max_abs(&cf.c)).max(max_abs(&cf.k));
            if q.loads_hub {
                assert!(
                    coupling > 1e-3 * max_abs(&cf.m),
                    "{} should load the hub",
                    q.name
                );
            } else {
                assert_eq!(coupling, 0.0, "{} loads the hub in the closed form", q.name);
                assert!(coupling_num < 1e-13 * scale, "{}: {coupling_num:e}", q.name);
            }
        }
    }
}

/// A blade hinged on the axis (e = 0) without a flap spring transmits no moment: the hub tilt sees
/// nothing, however it moves.
#[test]
fn centrally_hinged_rotor_transmits_no_hub_moment() {
    let mut cfg = config(
        4,
        HubDofs::TranslationsAndTilt,
        RotationSense::CounterClockwiseFromAbove,
    );
    cfg.blade.hinge_offset_m = 0.0;
    cfg.blade.flap_freq_hz = OMEGA / (2.0 * PI);
    cfg.blade.flap_damping_ratio = 0.0;
    let r = RotorModel::new(cfg).unwrap();
    assert!(r.hinge_stiffness_n_m_per_rad().0.abs() < 1e-9);
    let i0 = r.config().blade.inertia_kg_m2;
    for w in [0.7 * OMEGA, 1.3 * OMEGA, 3.1 * OMEGA] {
        let k = r.dynamic_stiffness(w).unwrap();
        let scale = 4.0 * i0 * w * w;
        for i in 3..5 {
            for j in 0..5 {
                assert!(
                    k[(i, j)].norm() < 1e-10 * scale,
                    "K[{i},{j}] = {}",
                    k[(i, j)]
                );
                assert!(k[(j, i)].norm() < 1e-10 * scale);
            }
        }
    }
}

/// Rigid blades (very stiff hinges): the rotor is a rigid spinning disc at the hub, a mass
/// N_b M_b and the diametral inertia J_d = N_b I_0/2 with the gyroscopic moment J_z Ω, J_z = 2 J_d.
#[test]
fn stiff_blades_make_a_rigid_gyroscope() {
    let mut cfg = config(
        3,
        HubDofs::TranslationsAndTilt,
        RotationSense::CounterClockwiseFromAbove,
    );
    cfg.blade.flap_freq_hz = 2e3 * OMEGA / (2.0 * PI);
    cfg.blade.lag_freq_hz = 2e3 * OMEGA / (2.0 * PI);
    let r = RotorModel::new(cfg).unwrap();
    let b = &r.config().blade;
    let e = b.hinge_offset_m;
    let i0 = b.inertia_kg_m2 + 2.0 * e * b.first_moment_kg_m + e * e * b.mass_kg;
    let mr = 3.0 * b.mass_kg;
    let (jd, jz) = (1.5 * i0, 3.0 * i0);
    for w in [5.0, 40.0, 120.0] {
        let k = r.dynamic_stiffness(w).unwrap();
        let expect = |i: usize, j: usize| -> c64 {
            match (i, j) {
                (0, 0) | (1, 1) | (2, 2) => c64::new(-w * w * mr, 0.0),
                (3, 3) | (4, 4) => c64::new(-w * w * jd, 0.0),
                (3, 4) => c64::new(0.0, w * jz * OMEGA),
                (4, 3) => c64::new(0.0, -w * jz * OMEGA),
                _ => c64::new(0.0, 0.0),
            }
        };
        let scale = (w * w * jd).max(w * jz * OMEGA);
        for i in 0..5 {
            for j in 0..5 {
                let s = if i < 3 && j < 3 { w * w * mr } else { scale };
                let err = (k[(i, j)] - expect(i, j)).norm() / s;
                assert!(
                    err < 1e-4,
                    "ω = {w}: K[{i},{j}] = {} vs {}: {err:e}",
                    k[(i, j)],
                    expect(i, j)
                );
            }
        }
    }
}

/// The hub impedance is isotropic (K_xx = K_yy, K_xy = −K_yx) and the state-space form reproduces
/// the condensed dynamic stiffness.
#[test]
fn impedance_state_space_matches_dynamic_stiffness() {
    let r = RotorModel::new(config(
        5,
        HubDofs::TranslationsAndTilt,
        RotationSense::ClockwiseFromAbove,
    ))
    .unwrap();
    let names = RotorChannelNames {
        hub_prefix: "node7".into(),
        rotor_prefix: "rotor".into(),
    };
    let ss = r.hub_impedance_state_space(&names).unwrap();
    assert_eq!(ss.n_inputs(), 15);
    assert_eq!(ss.n_outputs(), 5 + 5);
    assert_eq!(ss.inputs()[3].name, "node7.rx");
    assert_eq!(ss.inputs()[14].name, "node7.ary");
    assert_eq!(ss.outputs()[4].name, "node7.my");
    assert_eq!(ss.outputs()[9].name, "rotor.zeta_1s");
    let n = ss.n_states();
    for w in [3.0, 21.0, 55.0, 140.0] {
        // G(jω) = C (jωI − A)⁻¹ B + D
        let a = Mat::from_fn(n, n, |i, j| {
            c64::new(-ss.a()[(i, j)], if i == j { w } else { 0.0 })
        });
        let b = Mat::from_fn(n, 15, |i, j| c64::new(ss.b()[(i, j)], 0.0));
        let x = a.partial_piv_lu().solve(&b);
        let kd = r.dynamic_stiffness(w).unwrap();
        let q = r
            .internal_motion(
                w,
                &[
                    c64::new(0.3, 0.1),
                    c64::new(-0.2, 0.0),
                    c64::new(0.1, 0.5),
                    c64::new(0.0, 0.02),
                    c64::new(0.01, 0.0),
                ],
            )
            .unwrap();
        let mut worst = 0.0f64;
        let mut scale = 0.0f64;
        for i in 0..5 {
            for j in 0..5 {
                let mut g = [c64::new(0.0, 0.0); 3];
                for (p, gp) in g.iter_mut().enumerate() {
                    let col = p * 5 + j;
                    let mut s = c64::new(ss.d()[(i, col)], 0.0);
                    for l in 0..n {
                        s += ss.c()[(i, l)] * x[(l, col)];
                    }
                    *gp = s;
                }
                let jw = c64::new(0.0, w);
                let kss = g[0] + g[1] * jw + g[2] * jw * jw;
                worst = worst.max((kss - kd[(i, j)]).norm());
                scale = scale.max(kd[(i, j)].norm());
            }
        }
        assert!(worst < 1e-9 * scale, "ω = {w}: {worst:e} of {scale:e}");
        // Isotropy.
        assert!((kd[(0, 0)] - kd[(1, 1)]).norm() < 1e-10 * scale);
        assert!((kd[(0, 1)] + kd[(1, 0)]).norm() < 1e-10 * scale);
        assert!((kd[(3, 3)] - kd[(4, 4)]).norm() < 1e-10 * scale);
        assert_eq!(q.len(), 5);
    }
}

/// A very stiff lag hinge makes the rotor a lumped mass in-plane, and the collective flap with a
/// stiff flap hinge one vertically.
#[test]
fn stiff_lag_rotor_is_a_lumped_mass_in_plane() {
    let mut cfg = config(
        4,
        HubDofs::Translations,
        RotationSense::CounterClockwiseFromAbove,
    );
    cfg.blade.lag_freq_hz = 1e3 * OMEGA / (2.0 * PI);
    let r = RotorModel::new(cfg).unwrap();
    let mr = 4.0 * r.config().blade.mass_kg;
    let k = r.dynamic_stiffness(30.0).unwrap();
    assert!((k[(0, 0)].re + 900.0 * mr).abs() < 1e-4 * 900.0 * mr);
    // A soft lag hinge does not: at ω above the regressive lag the in-plane apparent mass differs.
    let soft = RotorModel::new(config(
        4,
        HubDofs::Translations,
        RotationSense::CounterClockwiseFromAbove,
    ))
    .unwrap();
    let ks = soft.dynamic_stiffness(30.0).unwrap();
    assert!((ks[(0, 0)].re + 900.0 * mr).abs() > 0.05 * 900.0 * mr);
}

/// The rotor frequencies follow Ω with fixed hinge springs.
#[test]
fn frequencies_follow_rotor_speed() {
    let r = RotorModel::new(config(
        4,
        HubDofs::Translations,
        RotationSense::CounterClockwiseFromAbove,
    ))
    .unwrap();
    let (kf, kl) = r.hinge_stiffness_n_m_per_rad();
    let b = r.config().blade.clone();
    let r2 = r.with_rotor_speed(1.2 * OMEGA).unwrap();
    let (nf, nl) = r2.rotating_frequencies_rad_s();
    let w2 = (1.2 * OMEGA).powi(2);
    let es = b.hinge_offset_m * b.first_moment_kg_m;
    let ef = ((kf + w2 * (b.inertia_kg_m2 + es)) / b.inertia_kg_m2).sqrt();
    let el = ((kl + w2 * es) / b.inertia_kg_m2).sqrt();
    assert!((nf - ef).abs() < 1e-12 * ef && (nl - el).abs() < 1e-12 * el);
    assert!((r2.config().blade.flap_freq_hz * 2.0 * PI - ef).abs() < 1e-10);
    // Rebuilding from the updated config gives the same model.
    let r3 = RotorModel::new(r2.config().clone()).unwrap();
    assert!(max_diff(&r3.matrices().k, &r2.matrices().k) < 1e-9 * max_abs(&r2.matrices().k));
    assert!(max_diff(&r3.matrices().c, &r2.matrices().c) < 1e-9 * max_abs(&r2.matrices().c));
}

/// Ground resonance: an undamped soft-in-plane articulated rotor (ν_ζ = 0.3Ω) on an undamped
/// soft hub is unstable where the regressive lag frequency Ω − ν_ζ meets the hub's in-plane
/// frequency, and stable well below; lag and hub damping stabilise it.
#[test]
fn ground_resonance_coalescence() {
    let mut cfg = config(
        4,
        HubDofs::Translations,
        RotationSense::CounterClockwiseFromAbove,
    );
    let b = &cfg.blade;
    // Articulated lag hinge at an offset that gives ν_ζ = 0.3Ω: e S_b / I_b = 0.09.
    cfg.blade.hinge_offset_m = 0.09 * b.inertia_kg_m2 / b.first_moment_kg_m;
    cfg.blade.lag_freq_hz = 0.3 * OMEGA / (2.0 * PI);
    cfg.blade.lag_damping_ratio = 0.0;
    cfg.blade.flap_damping_ratio = 0.0;
    let r0 = RotorModel::new(cfg).unwrap();
    assert!(r0.hinge_stiffness_n_m_per_rad().1.abs() < 1e-6);
    let mh = 2000.0;
    let rotor_mass = 4.0 * r0.config().blade.mass_kg;
    let w_hub = 10.0; // rad/s, with the rotor mass on the hub
    let kh = w_hub * w_hub * (mh + rotor_mass);
    let m = Mat::from_fn(3, 3, |i, j| if i == j { mh } else { 0.0 });
    let k = Mat::from_fn(3, 3, |i, j| if i == j { kh } else { 0.0 });
    let max_re = |omega: f64, hub_c: f64, lag_xi: f64| {
        let mut rc = r0.with_rotor_speed(omega).unwrap().config().clone();
        rc.blade.lag_damping_ratio = lag_xi;
        let r = RotorModel::new(rc).unwrap();
        let c = Mat::from_fn(3, 3, |i, j| if i == j { hub_c } else { 0.0 });
        let s = r.couple_to_structure(&m, &c, &k, &[0, 1, 2]).unwrap();
        let a = first_order(&s.m, &s.c, &s.k);
        a.eigenvalues()
            .unwrap()
            .iter()
            .map(|l| l.re)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    // Regressive lag Ω − ν_ζ = 0.7Ω meets ω_hub near Ω = ω_hub/0.7.
    let mut peak = f64::NEG_INFINITY;
    let mut at = 0.0;
    for i in 0..41 {
        let om = w_hub / 0.7 * (0.8 + 0.01 * i as f64);
        let g = max_re(om, 0.0, 0.0);
        if g > peak {
            peak = g;
            at = om;
        }
    }
    eprintln!(
        "ground resonance: largest growth rate {peak:.4} 1/s at Ω = {at:.3} rad/s (Ω·0.7 = {:.3})",
        0.7 * at
    );
    assert!(peak > 0.05, "no instability found: {peak}");
    assert!((0.7 * at - w_hub).abs() < 0.2 * w_hub);
    // Well below the coalescence the undamped system is neutrally stable.
    let low = max_re(0.4 * w_hub / 0.7, 0.0, 0.0);
    assert!(low.abs() < 1e-6, "{low}");
    // Damping on both hub and lag stabilises it.
    let mut last = peak;
    for (zeta_hub, xi_lag) in [(0.05, 0.1), (0.1, 0.3), (0.2, 0.6), (0.3, 1.0)] {
        let g = max_re(at, 2.0 * zeta_hub * w_hub * (mh + rotor_mass), xi_lag);
        eprintln!("  hub ζ = {zeta_hub}, lag ξ = {xi_lag}: growth rate {g:.4} 1/s");
        assert!(g < last, "more damping, faster growth: {g} after {last}");
        last = g;
    }
    assert!(last < 0.0, "heavily damped rotor still unstable: {last}");
}

#[test]
fn couple_to_structure_rejects_bad_indices() {
    let r = RotorModel::new(config(
        3,
        HubDofs::Translations,
        RotationSense::CounterClockwiseFromAbove,
    ))
    .unwrap();
    let m = Mat::<f64>::identity(4, 4);
    let z = Mat::<f64>::zeros(4, 4);
    assert!(matches!(
        r.couple_to_structure(&m, &z, &m, &[0, 1, 9]),
        Err(RotorError::HubIndex { index: 9, .. })
    ));
    assert!(matches!(
        r.couple_to_structure(&m, &z, &m, &[0, 1, 1]),
        Err(RotorError::HubIndex { .. })
    ));
    assert!(matches!(
        r.couple_to_structure(&m, &z, &m, &[0, 1]),
        Err(RotorError::Dimension { .. })
    ));
    let s = r.couple_to_structure(&m, &z, &m, &[3, 1, 0]).unwrap();
    assert_eq!(s.m.nrows(), 4 + 3);
    assert_eq!(s.dofs[4], "beta_0");
}

/// Coupling the rotor to a modal structure and exporting the state space gives the same hub
/// response as closing the device loop on the bare structure, y = (I + G_s K_rotor)⁻¹ G_s f
/// (the device convention of docs/theory.md, f = f_H − f_A).
#[test]
fn coupled_structure_equals_device_loop_closure() {
    let r = RotorModel::new(config(
        4,
        HubDofs::TranslationsAndTilt,
        RotationSense::ClockwiseFromAbove,
    ))
    .unwrap();
    // A 4-mode structure, M = I, with hub mode shapes Φ_h (5 × 4): hub = Φ_h η.
    let om = [9.0, 17.0, 26.0, 41.0];
    let zeta = 0.02;
    let m = Mat::<f64>::identity(4, 4);
    let k = Mat::from_fn(4, 4, |i, j| if i == j { om[i] * om[i] } else { 0.0 });
    let c = Mat::from_fn(4, 4, |i, j| if i == j { 2.0 * zeta * om[i] } else { 0.0 });
    let phi = Mat::from_fn(5, 4, |i, j| {
        0.02 * (1.0 + i as f64) * ((j + 1) as f64 * (0.7 + i as f64)).cos()
    });
    let s = r.couple_to_structure_map(&m, &c, &k, &phi).unwrap();
    assert_eq!(s.m.nrows(), 4 + 5);
    let n = s.m.nrows();
    let w_row = |i: usize| {
        (0..n)
            .map(|j| if j < 4 { phi[(i, j)] } else { 0.0 })
            .collect::<Vec<_>>()
    };
    let hub = ["x", "y", "z", "rx", "ry"];
    let inputs: Vec<DofLoad> = (0..5)
        .map(|i| DofLoad {
            name: format!(
                "hub.{}{}",
                if i < 3 { "f" } else { "m" },
                &hub[i][hub[i].len() - 1..]
            ),
            quantity: if i < 3 {
                Quantity::Force
            } else {
                Quantity::Moment
            },
            weights: w_row(i),
        })
        .collect();
    let mut outputs: Vec<DofOutput> = (0..5)
        .map(|i| DofOutput {
            name: format!("hub.d{}", hub[i]),
            quantity: if i < 3 {
                Quantity::Displacement
            } else {
                Quantity::Rotation
            },
            weights: w_row(i),
        })
        .collect();
    outputs.push(DofOutput {
        name: "rotor.zeta_1c".into(),
        quantity: Quantity::Rotation,
        weights: s.unit_weights("zeta_1c").unwrap(),
    });
    outputs.push(DofOutput {
        name: "hub.ax".into(),
        quantity: Quantity::Acceleration,
        weights: w_row(0),
    });
    let ss = s.state_space(&inputs, &outputs).unwrap();
    let ns = ss.n_states();
    let mut worst = 0.0f64;
    for w in [4.0, 12.5, 23.0, 60.0] {
        let a = Mat::from_fn(ns, ns, |i, j| {
            c64::new(-ss.a()[(i, j)], if i == j { w } else { 0.0 })
        });
        let b = Mat::from_fn(ns, 5, |i, j| c64::new(ss.b()[(i, j)], 0.0));
        let x = a.partial_piv_lu().solve(&b);
        let g = |o: usize, i: usize| {
            let mut v = c64::new(ss.d()[(o, i)], 0.0);
            for l in 0..ns {
                v += ss.c()[(o, l)] * x[(l, i)];
            }
            v
        };
        // Device loop on the bare structure.
        let dyn_s = Mat::from_fn(4, 4, |i, j| {
            c64::new(k[(i, j)] - w * w * m[(i, j)], w * c[(i, j)])
        });
        let pc = Mat::from_fn(4, 5, |i, j| c64::new(phi[(j, i)], 0.0));
        let gs_inner = dyn_s.partial_piv_lu().solve(&pc);
        let gs = Mat::from_fn(5, 5, |i, j| {
            (0..4)
                .map(|l| c64::new(phi[(i, l)], 0.0) * gs_inner[(l, j)])
                .sum::<c64>()
        });
        let kr = r.dynamic_stiffness(w).unwrap();
        let lhs = Mat::<c64>::identity(5, 5) + &gs * &kr;
        let gcl = lhs.partial_piv_lu().solve(&gs);
        let scale = (0..5)
            .flat_map(|i| (0..5).map(move |j| (i, j)))
            .map(|(i, j)| gcl[(i, j)].norm())
            .fold(0.0, f64::max);
        for i in 0..5 {
            for j in 0..5 {
                let e = (g(i, j) - gcl[(i, j)]).norm() / scale;
                worst = worst.max(e);
                assert!(
                    e < 1e-9,
                    "ω = {w}: G[{i},{j}] {} vs {}",
                    g(i, j),
                    gcl[(i, j)]
                );
            }
        }
        // The acceleration output is −ω² times the displacement one.
        for j in 0..5 {
            assert!(
                (g(6, j) + w * w * g(0, j)).norm() < 1e-9 * (w * w * g(0, j)).norm().max(1e-30)
            );
        }
        // The lag coordinate output agrees with the rotor's internal motion for the hub motion.
        let y: Vec<c64> = (0..5).map(|i| g(i, 0)).collect();
        let q = r.internal_motion(w, &y).unwrap();
        assert!((g(5, 0) - q[3]).norm() < 1e-9 * q[3].norm());
    }
    eprintln!("coupled state space vs device-loop closure: largest relative difference {worst:e}");
    // Errors.
    assert!(matches!(
        s.state_space(
            &inputs,
            &[DofOutput {
                name: "bad".into(),
                quantity: Quantity::Force,
                weights: w_row(0)
            }]
        ),
        Err(RotorError::Channel { .. })
    ));
    // A rotor whose blade inertia is left to the structure has no hub mass of its own.
    let mut cfg = config(4, HubDofs::Translations, RotationSense::ClockwiseFromAbove);
    cfg.blade_inertia_at_hub = BladeInertiaAtHub::AlreadyInStructure;
    let bare = RotorModel::new(cfg).unwrap();
    assert!(matches!(
        bare.matrices().state_space(&[], &[]),
        Err(RotorError::MassNotDefinite { .. })
    ));
}

/// Attaching the rotor to an exported modal plant gives the closed loop of docs/theory.md,
/// z = G_zw w − G_zu K (I + G_yu K)⁻¹ G_yw w, with the rotor's K(ω) at the hub channels.
#[test]
fn attach_to_modal_plant_equals_design_closure() {
    let mut model = Model {
        nodes: vec![Node::new(1, [0.0; 3])],
        ..Default::default()
    };
    model.bushings.push(Bushing::diagonal(
        1,
        1,
        None,
        [2.0e6, 3.0e6, 5.0e6, 0.0, 0.0, 0.0],
        BushingLocation::NodeA,
    ));
    model.masses.push(LumpedMass::point(1, 1, 800.0));
    let sys = System::single(model.build("hub").unwrap());
    let mut outs: Vec<OutputSpec> = ['x', 'y', 'z']
        .iter()
        .map(|&a| OutputSpec::node_translation("hub", 1, a, Measure::Displacement).unwrap())
        .collect();
    outs.push(OutputSpec::node_translation("hub", 1, 'z', Measure::Acceleration).unwrap());
    outs.push(OutputSpec::node_translation("hub", 1, 'x', Measure::Velocity).unwrap());
    let ins: Vec<InputSpec> = ['x', 'y', 'z']
        .iter()
        .map(|&a| InputSpec::node_force("hub", 1, a).unwrap())
        .collect();
    let cfg = ExportConfig {
        cutoff_hz: 1e3,
        damping: Damping::Uniform(0.03),
        rigid_threshold_hz: 1e-3,
        residual_vectors: false,
        error_freq_hz: Vec::new(),
    };
    let plant = export_state_space(&sys, &outs, &ins, &cfg).unwrap();
    let rotor = RotorModel::new(config(
        4,
        HubDofs::Translations,
        RotationSense::CounterClockwiseFromAbove,
    ))
    .unwrap();
    let with = rotor
        .attach_to_modal_plant(&plant, &["node1.dx", "node1.dy", "node1.dz"], "rotor")
        .unwrap();
    assert_eq!(with.n_outputs(), 5 + 3);
    assert_eq!(with.outputs()[3].name, "node1.az");
    assert_eq!(with.outputs()[7].name, "rotor.zeta_1s");
    assert_eq!(with.inputs()[2].name, "node1.fz");
    let frf = |ss: &rotorvib_ss::StateSpace, w: f64| {
        let n = ss.n_states();
        let a = Mat::from_fn(n, n, |i, j| {
            c64::new(-ss.a()[(i, j)], if i == j { w } else { 0.0 })
        });
        let b = Mat::from_fn(n, ss.n_inputs(), |i, j| c64::new(ss.b()[(i, j)], 0.0));
        let x = a.partial_piv_lu().solve(&b);
        Mat::from_fn(ss.n_outputs(), ss.n_inputs(), |o, j| {
            let mut v = c64::new(ss.d()[(o, j)], 0.0);
            for l in 0..n {
                v += ss.c()[(o, l)] * x[(l, j)];
            }
            v
        })
    };
    let mut worst = 0.0f64;
    for w in [8.0, 30.0, 49.0, 77.0, 150.0] {
        let g = frf(&plant.state_space, w); // 5 × 3: z = all outputs, w = u = the hub forces
        let gyu = Mat::from_fn(3, 3, |i, j| g[(i, j)]);
        let k = rotor.dynamic_stiffness(w).unwrap();
        let lhs = Mat::<c64>::identity(3, 3) + &gyu * &k;
        let y = lhs.partial_piv_lu().solve(&gyu); // (I + G_yu K)⁻¹ G_yw
        let zcl = &g - &g * &k * &y;
        let gw = frf(&with, w);
        for o in 0..5 {
            let scale = (0..3).map(|j| zcl[(o, j)].norm()).fold(0.0, f64::max);
            for j in 0..3 {
                let e = (gw[(o, j)] - zcl[(o, j)]).norm() / scale;
                worst = worst.max(e);
                assert!(
                    e < 1e-9,
                    "ω = {w}, {}: {} vs {}",
                    with.outputs()[o].name,
                    gw[(o, j)],
                    zcl[(o, j)]
                );
            }
        }
    }
    eprintln!("attached plant vs device-loop closure: largest relative difference {worst:e}");
    // A wrong hub channel is named.
    let e = rotor
        .attach_to_modal_plant(&plant, &["node1.dx", "node1.az", "node1.dz"], "rotor")
        .unwrap_err();
    assert!(e.to_string().contains("node1.az"), "{e}");
}
