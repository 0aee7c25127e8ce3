//! Physics of the time-invariant presets and the network: antiresonances, Den Hartog's fixed
//! points, realizations against frequency formulas, validation.

use faer::linalg::solvers::Solve;
use faer::{Mat, c64};
use rotorvib_devices::*;

fn cx(re: f64, im: f64) -> c64 {
    c64::new(re, im)
}

/// K(ω) from a realization, condensed with faer's LU (independent of the crate's elimination).
fn condensed_from_realization(r: &Realization, w: f64) -> Mat<c64> {
    let n = r.m.nrows();
    let nt = r.n_terminals;
    let ni = n - nt;
    let d = Mat::from_fn(n, n, |i, j| {
        cx(r.k[(i, j)] - w * w * r.m[(i, j)], w * r.c[(i, j)])
    });
    let dtt = Mat::from_fn(nt, nt, |i, j| d[(i, j)]);
    if ni == 0 {
        return dtt;
    }
    let dti = Mat::from_fn(nt, ni, |i, j| d[(i, nt + j)]);
    let dit = Mat::from_fn(ni, nt, |i, j| d[(nt + i, j)]);
    let dii = Mat::from_fn(ni, ni, |i, j| d[(nt + i, nt + j)]);
    let x = dii.partial_piv_lu().solve(&dit);
    &dtt - &dti * &x
}

/// K(ω) from the state-space form: G(jω)·[I; jωI; −ω²I].
fn from_state_space(r: &Realization, w: f64) -> Mat<c64> {
    let ss = r.state_space().unwrap();
    let nt = r.n_terminals;
    let n = ss.n_states();
    let a = ss.a();
    let jwa = Mat::from_fn(n, n, |i, j| cx(-a[(i, j)], if i == j { w } else { 0.0 }));
    let bz = Mat::from_fn(n, 3 * nt, |i, j| cx(ss.b()[(i, j)], 0.0));
    let cz = Mat::from_fn(nt, n, |i, j| cx(ss.c()[(i, j)], 0.0));
    let g_states = if n > 0 {
        &cz * &jwa.partial_piv_lu().solve(&bz)
    } else {
        Mat::zeros(nt, 3 * nt)
    };
    let g = Mat::from_fn(nt, 3 * nt, |i, j| {
        g_states[(i, j)] + cx(ss.d()[(i, j)], 0.0)
    });
    let s = Mat::from_fn(3 * nt, nt, |i, j| {
        if i % nt != j {
            cx(0.0, 0.0)
        } else {
            match i / nt {
                0 => cx(1.0, 0.0),
                1 => cx(0.0, w),
                _ => cx(-w * w, 0.0),
            }
        }
    });
    &g * &s
}

fn max_rel_diff(a: &Mat<c64>, b: &Mat<c64>) -> f64 {
    let mut num = 0.0f64;
    let mut den = 0.0f64;
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            num = num.max((a[(i, j)] - b[(i, j)]).norm());
            den = den.max(a[(i, j)].norm());
        }
    }
    num / den
}

#[test]
fn msa_matches_eq_12_and_blocked_force_vanishes_at_eq_13() {
    let (mb, kb, ks) = (5.0, 2.0e5, 3.0e6);
    let msa = Msa::new(MsaConfig {
        beater_mass_kg: mb,
        spring: SpringProps::elastic(kb),
        axis: TerminalAxis::Along("strut axis".into()),
    })
    .unwrap();
    // Eq. 12 at an arbitrary frequency.
    let w = 123.4;
    let k = msa.dynamic_stiffness(w).unwrap();
    let r = kb * kb / (2.0 * kb - w * w * mb);
    assert!((k[(0, 0)].re - (kb - r)).abs() < 1e-9 * kb);
    assert!((k[(0, 1)].re + r).abs() < 1e-9 * kb);
    assert!((k[(1, 1)].re - (kb - r)).abs() < 1e-9 * kb);
    // Inertia makes K11 ≠ −K12.
    assert!((k[(0, 0)] + k[(0, 1)]).norm() > 1e-3 * kb);
    // Blocked end 2 with the strut k_s in parallel: F2 = (K21 − k_s) y1.
    let wt = msa_tuning_omega(kb, mb, ks).unwrap();
    let kt = msa.dynamic_stiffness(wt).unwrap();
    let f2 = kt[(1, 0)].re - ks;
    assert!(
        f2.abs() < 1e-8 * ks,
        "blocked force {f2} N/m at the tuning frequency"
    );
    // And not elsewhere.
    let k2 = msa.dynamic_stiffness(1.05 * wt).unwrap();
    assert!((k2[(1, 0)].re - ks).abs() > 0.1 * ks);
    // Tuning inverse.
    let kb2 = msa_tuning_kb(wt, mb, ks).unwrap();
    assert!((kb2 - kb).abs() < 1e-9 * kb);
    // Eq. 14 limit.
    let kb_rigid = msa_tuning_kb(100.0, 2.0, f64::INFINITY).unwrap();
    assert!((kb_rigid - 100.0 * 100.0 * 2.0 / 2.0).abs() < 1e-9);
    // The beater's motion is eq. 9.
    let y = [cx(1.0e-3, 0.0), cx(-2.0e-4, 1.0e-4)];
    let zb = msa.internal_motion(w, &y).unwrap();
    let zb9 = (y[0] + y[1]) * (kb / (2.0 * kb - w * w * mb));
    assert!((zb[0] - zb9).norm() < 1e-12 * zb9.norm());
    assert_eq!(msa.internal_outputs(), vec!["beater".to_string()]);
    assert_eq!(msa.added_mass_kg(), mb);
}

#[test]
fn davi_blocked_force_vanishes_at_eq_19_and_mass_matrix_is_symmetric() {
    let (m, lambda, ks) = (1.5, 4.0, 2.4e5);
    let davi = Davi::new(DaviConfig {
        beater_mass_kg: m,
        lever_ratio: lambda,
        axis: TerminalAxis::Z,
    })
    .unwrap();
    let real = davi.realization().unwrap();
    let mm = &real.m;
    assert_eq!(mm[(0, 1)], mm[(1, 0)]);
    assert!((mm[(0, 0)] - m * lambda * lambda).abs() < 1e-12);
    assert!((mm[(0, 1)] - m * lambda * (1.0 - lambda)).abs() < 1e-12);
    assert!((mm[(1, 1)] - m * (1.0 - lambda).powi(2)).abs() < 1e-12);
    // Total momentum of a rigid translation: 1ᵀM1 = m (the lever carries the mass with it).
    assert!((mm[(0, 0)] + 2.0 * mm[(0, 1)] + mm[(1, 1)] - m).abs() < 1e-12);
    // The paper's eq. 18 (entries (0,1) = −mλ², (1,0) = mλ²(e/l − 1)) is not the exact
    // kinematics: its (1,0) entry agrees with the built device, its (0,1) entry does not.
    let paper_01 = -m * lambda * lambda;
    let paper_10 = m * lambda * lambda * (1.0 / lambda - 1.0);
    assert!((mm[(1, 0)] - paper_10).abs() < 1e-12 * m);
    assert!((mm[(0, 1)] - paper_01).abs() > 0.1 * m);
    // Floor driven, seat blocked, seat spring in parallel: F_seat = (K_sf − k_s) z_f.
    let w = davi_antiresonance_omega(m, lambda, ks).unwrap();
    assert!((w - (ks / (m * lambda * (lambda - 1.0))).sqrt()).abs() < 1e-12 * w);
    let k = davi.dynamic_stiffness(w).unwrap();
    assert!((k[(0, 1)].re - ks).abs() < 1e-10 * ks);
    assert!((k[(1, 0)].re - ks).abs() < 1e-10 * ks);
    // Tuning inverses.
    assert!((davi_tuning_mass(w, lambda, ks).unwrap() - m).abs() < 1e-12 * m);
    assert!((davi_tuning_lever_ratio(w, m, ks).unwrap() - lambda).abs() < 1e-12 * lambda);
    // No antiresonance between the hinges.
    assert!(davi_antiresonance_omega(m, 0.5, ks).is_err());
    // Changing λ through the parameter interface moves the antiresonance accordingly.
    let mut d2 = davi.clone();
    d2.set_parameter("lever_ratio", 3.0).unwrap();
    let w3 = davi_antiresonance_omega(m, 3.0, ks).unwrap();
    let k3 = d2.dynamic_stiffness(w3).unwrap();
    assert!((k3[(0, 1)].re - ks).abs() < 1e-10 * ks);
}

#[test]
fn live_follows_the_lever_law_with_the_port_liquid() {
    // 1.2 kg/L liquid, 0.3 m port of 2 cm², piston 20× the port area.
    let port = PortLiquid::Geometry {
        density_kg_per_m3: 1200.0,
        length_m: 0.3,
        area_m2: 2.0e-4,
    };
    let mt = port.mass_kg();
    assert!((mt - 0.072).abs() < 1e-12);
    let ks = 4.0e6;
    let live = Live::new(LiveConfig {
        port,
        area_ratio: 20.0,
        elastomer: Elastomer::Included(SpringProps::elastic(ks)),
        axis: TerminalAxis::Z,
    })
    .unwrap();
    let w = davi_antiresonance_omega(mt, 20.0, ks).unwrap();
    let k = live.dynamic_stiffness(w).unwrap();
    // With the elastomer inside the device the transmitted force itself vanishes.
    assert!(k[(0, 1)].norm() < 1e-9 * ks);
    assert!((live.added_mass_kg() - mt).abs() < 1e-15);
}

/// |X/X_st| of an undamped primary (M, K) carrying `tma`, by closing the device on it.
fn primary_amplitude(tma: &Tma, m: f64, k: f64, w: f64) -> f64 {
    let kd = tma.dynamic_stiffness(w).unwrap()[(0, 0)];
    (cx(k, 0.0) / (cx(k - w * w * m, 0.0) + kd)).norm()
}

#[test]
fn tma_reproduces_den_hartog_fixed_points_and_equal_heights() {
    let (m, k): (f64, f64) = (100.0, 1.0e5);
    let wp = (k / m).sqrt();
    let mu = 0.05;
    let opt = den_hartog_optimum(mu).unwrap();
    let ma = mu * m;
    for f in [0.9, opt.frequency_ratio] {
        let wa = f * wp;
        // Den Hartog: g⁴ − 2g²(1 + f² + μf²)/(2 + μ) + 2f²/(2 + μ) = 0, g = ω/ω_p.
        let b = 2.0 * (1.0 + f * f + mu * f * f) / (2.0 + mu);
        let c = 2.0 * f * f / (2.0 + mu);
        let disc = (b * b - 4.0 * c).sqrt();
        let g = [((b - disc) / 2.0).sqrt(), ((b + disc) / 2.0).sqrt()];
        let mut heights = [0.0; 2];
        for (p, gp) in g.iter().enumerate() {
            let w = gp * wp;
            // Independent of damping: the c → ∞ limit is the primary with the absorber mass locked on.
            let locked = 1.0 / (1.0 - gp * gp * (1.0 + mu)).abs();
            for zeta in [0.01, 0.05, 0.2, 1.0, 5.0] {
                let tma = Tma::new(TmaConfig {
                    mass_kg: ma,
                    spring: SpringProps::elastic(ma * wa * wa).with_viscous(2.0 * zeta * ma * wa),
                    axis: TerminalAxis::Z,
                })
                .unwrap();
                let x = primary_amplitude(&tma, m, k, w);
                assert!(
                    (x - locked).abs() < 1e-9 * locked,
                    "f = {f}, ζ = {zeta}: {x} vs {locked}"
                );
            }
            heights[p] = locked;
        }
        if f == opt.frequency_ratio {
            assert!((heights[0] - heights[1]).abs() < 1e-9 * heights[0]);
            assert!((heights[0] - (1.0 + 2.0 / mu).sqrt()).abs() < 1e-9 * heights[0]);
        } else {
            assert!((heights[0] - heights[1]).abs() > 0.1 * heights[0]);
        }
    }
    // The Den Hartog constructor places the absorber at f·ω_p with ζ_opt.
    let tma = Tma::den_hartog(m, wp, mu, TerminalAxis::Z).unwrap();
    let p = tma.parameters();
    let get = |n: &str| p.iter().find(|q| q.name == n).unwrap().value;
    assert!((get("mass_kg") - ma).abs() < 1e-12);
    let wa = (get("stiffness_n_per_m") / ma).sqrt();
    assert!((wa - opt.frequency_ratio * wp).abs() < 1e-9 * wp);
    // Den Hartog refers ζ to the primary: c_a = 2ζ m_a ω_p.
    assert!((get("damping_n_s_per_m") / (2.0 * ma * wp) - opt.damping_ratio).abs() < 1e-12);
}

#[test]
fn isotropic_mva_is_two_independent_absorbers() {
    let (m, k) = (20.0, 20.0 * 157.0f64.powi(2));
    let mva = IsotropicMva::new(IsotropicMvaConfig {
        mass_kg: m,
        stiffness_n_per_m: k,
        rotating_damping_n_s_per_m: 0.0,
        rotor_speed_rad_s: 31.4,
    })
    .unwrap();
    for w in [10.0, 100.0, 150.0, 170.0, 400.0] {
        let kk = mva.dynamic_stiffness(w).unwrap();
        let one = -w * w * m * k / (k - w * w * m);
        assert!((kk[(0, 0)].re - one).abs() < 1e-9 * one.abs());
        assert!((kk[(1, 1)].re - one).abs() < 1e-9 * one.abs());
        assert!(kk[(0, 1)].norm() < 1e-12 * one.abs() && kk[(1, 0)].norm() < 1e-12 * one.abs());
    }
    // A damped beam at Ω = 0 is two damped TMAs; rotating it couples x and y.
    let mut damped = IsotropicMva::new(IsotropicMvaConfig {
        mass_kg: m,
        stiffness_n_per_m: k,
        rotating_damping_n_s_per_m: 300.0,
        rotor_speed_rad_s: 0.0,
    })
    .unwrap();
    let tma = Tma::new(TmaConfig {
        mass_kg: m,
        spring: SpringProps::elastic(k).with_viscous(300.0),
        axis: TerminalAxis::X,
    })
    .unwrap();
    let w = 140.0;
    let a = damped.dynamic_stiffness(w).unwrap();
    let t = tma.dynamic_stiffness(w).unwrap()[(0, 0)];
    assert!((a[(0, 0)] - t).norm() < 1e-10 * t.norm() && (a[(1, 1)] - t).norm() < 1e-10 * t.norm());
    assert!(a[(0, 1)].norm() < 1e-12 * t.norm());
    damped.set_parameter("rotor_speed_rad_s", 31.4).unwrap();
    let b = damped.dynamic_stiffness(w).unwrap();
    assert!(b[(0, 1)].norm() > 1e-3 * t.norm());
    // Skew coupling: K_xy = −K_yx (the circulatory term).
    assert!((b[(0, 1)] + b[(1, 0)]).norm() < 1e-10 * t.norm());
}

fn lever_network() -> Network {
    // A generic network: two terminals, two internal DOFs, a lever mass, springs to ground.
    Network::new(
        vec![
            Terminal::new("a", TerminalAxis::Z),
            Terminal::new("b", TerminalAxis::Z),
        ],
        vec!["p".into(), "q".into()],
        Role::Treatment,
        vec![
            Element::spring(
                "s1",
                0,
                Some(2),
                SpringProps::elastic(1.0e4).with_viscous(12.0),
            ),
            Element::spring("s2", 2, Some(3), SpringProps::elastic(3.0e4)),
            Element::spring(
                "s3",
                3,
                Some(1),
                SpringProps::elastic(2.0e4).with_viscous(5.0),
            ),
            Element::spring("s4", 3, None, SpringProps::elastic(5.0e3)),
            Element::damper("d1", 2, None, 7.0),
            Element::mass("m_p", 2, 1.5),
            Element::mass("m_q", 3, 0.7),
            Element::constrained_mass("lever", 2.0, vec![(0, 0.3), (2, 0.7), (1, -0.2)]),
        ],
    )
    .unwrap()
}

#[test]
fn realizations_give_the_same_dynamic_stiffness_as_the_frequency_formulas() {
    let devices: Vec<Box<dyn Device>> = vec![
        Box::new(
            Msa::new(MsaConfig {
                beater_mass_kg: 5.0,
                spring: SpringProps::elastic(2.0e5).with_viscous(40.0),
                axis: TerminalAxis::Z,
            })
            .unwrap(),
        ),
        Box::new(
            Davi::new(DaviConfig {
                beater_mass_kg: 1.0,
                lever_ratio: 3.5,
                axis: TerminalAxis::Z,
            })
            .unwrap(),
        ),
        Box::new(
            Tma::new(TmaConfig {
                mass_kg: 2.0,
                spring: SpringProps::elastic(8.0e3).with_viscous(9.0),
                axis: TerminalAxis::Z,
            })
            .unwrap(),
        ),
        Box::new(
            IsotropicMva::new(IsotropicMvaConfig {
                mass_kg: 20.0,
                stiffness_n_per_m: 4.9e5,
                rotating_damping_n_s_per_m: 150.0,
                rotor_speed_rad_s: 31.4,
            })
            .unwrap(),
        ),
        Box::new(
            Live::new(LiveConfig {
                port: PortLiquid::Mass { mass_kg: 0.1 },
                area_ratio: 15.0,
                elastomer: Elastomer::Included(SpringProps::elastic(3.0e6).with_viscous(100.0)),
                axis: TerminalAxis::Z,
            })
            .unwrap(),
        ),
        Box::new(lever_network()),
    ];
    let mut worst = 0.0f64;
    for dev in &devices {
        let r = dev.realization().unwrap();
        assert!(r.equivalent_at_omega_rad_s.is_none());
        for w in [3.0, 47.0, 158.0, 900.0] {
            let k = dev.dynamic_stiffness(w).unwrap();
            let e1 = max_rel_diff(&k, &condensed_from_realization(&r, w));
            let internal_mass_ok = r.n_terminals == r.m.nrows()
                || (r.n_terminals..r.m.nrows()).all(|i| r.m[(i, i)] > 0.0);
            let e2 = if internal_mass_ok {
                max_rel_diff(&k, &from_state_space(&r, w))
            } else {
                0.0
            };
            worst = worst.max(e1).max(e2);
            assert!(
                e1 < 1e-11 && e2 < 1e-9,
                "{dev:?} at {w} rad/s: {e1:e}, {e2:e}"
            );
        }
    }
    println!("worst relative difference realization vs formula: {worst:e}");
}

#[test]
fn loss_factor_has_no_causal_realization_and_an_equivalent_at_one_frequency() {
    let live = Live::new(LiveConfig {
        port: PortLiquid::Mass { mass_kg: 0.1 },
        area_ratio: 15.0,
        elastomer: Elastomer::Included(SpringProps::elastic(3.0e6).with_loss_factor(0.08)),
        axis: TerminalAxis::Z,
    })
    .unwrap();
    match live.realization() {
        Err(DeviceError::NoCausalRealization {
            element,
            loss_factor,
        }) => {
            assert_eq!(element, "elastomer");
            assert_eq!(loss_factor, 0.08);
        }
        other => panic!("expected NoCausalRealization, got {other:?}"),
    }
    let w = 150.0;
    let eq = live.realization_at(w).unwrap();
    assert_eq!(eq.equivalent_at_omega_rad_s, Some(w));
    let k = live.dynamic_stiffness(w).unwrap();
    assert!(max_rel_diff(&k, &condensed_from_realization(&eq, w)) < 1e-12);
    // Hysteretic damping: Im K is ηk at every ω > 0, viscous equivalent only at ω.
    let k2 = live.dynamic_stiffness(2.0 * w).unwrap();
    assert!((k2[(0, 0)].im - 0.08 * 3.0e6).abs() < 1e-6);
    let e2 = condensed_from_realization(&eq, 2.0 * w);
    assert!((e2[(0, 0)].im - 2.0 * 0.08 * 3.0e6).abs() < 1e-6);
    // K(−ω) = conj K(ω) for the hysteretic spring too.
    let km = live.dynamic_stiffness(-w).unwrap();
    assert!((km[(0, 1)] - k[(0, 1)].conj()).norm() < 1e-9);
}

#[test]
fn network_validation_names_the_element() {
    let t = || vec![Terminal::new("t", TerminalAxis::Z)];
    let e = Network::new(
        t(),
        vec![],
        Role::Treatment,
        vec![Element::mass("heavy", 0, -1.0)],
    )
    .unwrap_err();
    assert!(matches!(&e, DeviceError::Negative { element, .. } if element == "heavy"));
    assert!(e.to_string().starts_with("element 'heavy'"));
    let e = Network::new(
        t(),
        vec![],
        Role::Treatment,
        vec![Element::spring(
            "far",
            0,
            Some(3),
            SpringProps::elastic(1.0),
        )],
    )
    .unwrap_err();
    assert!(matches!(
        e,
        DeviceError::DofOutOfRange {
            dof: 3,
            n_dofs: 1,
            ..
        }
    ));
    let e = Network::new(
        t(),
        vec![],
        Role::Treatment,
        vec![Element::damper("loop", 0, Some(0), 1.0)],
    )
    .unwrap_err();
    assert!(matches!(e, DeviceError::SameDof { .. }));
    let e = Network::new(
        t(),
        vec![],
        Role::Treatment,
        vec![Element::mass("x", 0, 1.0), Element::mass("x", 0, 2.0)],
    )
    .unwrap_err();
    assert!(matches!(e, DeviceError::DuplicateElement { .. }));
    let e = Network::new(
        t(),
        vec![],
        Role::Treatment,
        vec![Element::constrained_mass("l", 1.0, vec![])],
    )
    .unwrap_err();
    assert!(matches!(e, DeviceError::EmptyLever { .. }));
    let e = Network::new(
        t(),
        vec![],
        Role::Treatment,
        vec![Element::spring(
            "nan",
            0,
            None,
            SpringProps::elastic(f64::NAN),
        )],
    )
    .unwrap_err();
    assert!(matches!(e, DeviceError::NonFinite { .. }));
    assert!(matches!(
        Network::new(vec![], vec![], Role::Fixture, vec![]),
        Err(DeviceError::NoTerminals)
    ));
}

#[test]
fn undamped_internal_resonance_is_an_error_naming_omega() {
    let tma = Tma::new(TmaConfig {
        mass_kg: 2.0,
        spring: SpringProps::elastic(800.0),
        axis: TerminalAxis::Z,
    })
    .unwrap();
    let w = 20.0;
    match tma.dynamic_stiffness(w) {
        Err(DeviceError::SingularInternal { omega_rad_s, dof }) => {
            assert_eq!(omega_rad_s, w);
            assert_eq!(dof, "absorber");
        }
        other => panic!("expected SingularInternal, got {other:?}"),
    }
    // 1e-9 away it is finite and huge, as it should be.
    let k = tma.dynamic_stiffness(w * (1.0 + 1e-9)).unwrap()[(0, 0)];
    assert!(k.re.is_finite() && k.re.abs() > 1e9);
    // An internal DOF with nothing attached is singular at every frequency.
    let dangling = Network::new(
        vec![Terminal::new("t", TerminalAxis::Z)],
        vec!["loose".into()],
        Role::Treatment,
        vec![Element::mass("m", 0, 1.0)],
    )
    .unwrap();
    assert!(matches!(
        dangling.dynamic_stiffness(5.0),
        Err(DeviceError::SingularInternal { .. })
    ));
}

#[test]
fn parameters_change_the_device_and_are_checked() {
    let mut msa = Msa::new(MsaConfig {
        beater_mass_kg: 5.0,
        spring: SpringProps::elastic(2.0e5),
        axis: TerminalAxis::Z,
    })
    .unwrap();
    msa.set_parameter("spring_stiffness_n_per_m", 3.0e5)
        .unwrap();
    msa.set_parameter("beater_mass_kg", 4.0).unwrap();
    let fresh = Msa::new(MsaConfig {
        beater_mass_kg: 4.0,
        spring: SpringProps::elastic(3.0e5),
        axis: TerminalAxis::Z,
    })
    .unwrap();
    let w = 77.0;
    assert!(
        max_rel_diff(
            &msa.dynamic_stiffness(w).unwrap(),
            &fresh.dynamic_stiffness(w).unwrap()
        ) < 1e-15
    );
    assert!(matches!(
        msa.set_parameter("beater_mass_kg", 0.0),
        Err(DeviceError::OutOfBounds { .. })
    ));
    assert!(matches!(
        msa.set_parameter("k_b", 1.0),
        Err(DeviceError::UnknownParameter { .. })
    ));
    let tunable: Vec<_> = msa
        .parameters()
        .into_iter()
        .filter(|p| p.tunable)
        .map(|p| p.name)
        .collect();
    assert!(
        tunable.contains(&"beater_mass_kg".to_string())
            && tunable.contains(&"spring_stiffness_n_per_m".to_string())
    );
    // Buffer shape is checked, not assumed.
    let mut small = Mat::<c64>::zeros(1, 1);
    assert!(matches!(
        msa.dynamic_stiffness_into(w, small.as_mut()),
        Err(DeviceError::BufferShape { .. })
    ));
    // A network parameter by element name.
    let mut net = lever_network().with_tunable(&["lever.mass_kg"]).unwrap();
    net.set_parameter("lever.mass_kg", 3.0).unwrap();
    assert!(
        net.parameters()
            .iter()
            .any(|p| p.name == "lever.mass_kg" && p.value == 3.0 && p.tunable)
    );
    assert!((net.added_mass_kg() - (1.5 + 0.7 + 3.0)).abs() < 1e-15);
}

/// A small deterministic generator (64-bit LCG) so the test needs no extra dependency.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.next() * n as f64) as usize).min(n - 1)
    }
}

#[test]
fn random_networks_condense_like_a_dense_solve_on_every_scratch_path() {
    let mut rng = Lcg(0x5eed);
    // Sizes cover the 16-, 64-, 144-entry stack scratch and the heap fallback.
    for (case, n_int) in [1usize, 2, 4, 6, 9, 14].into_iter().enumerate() {
        let nt = 2;
        let n = nt + n_int;
        let mut elements = Vec::new();
        // A chain through all DOFs keeps every internal DOF connected, plus random extras.
        for i in 0..n - 1 {
            let k = 1.0e3 + 1.0e5 * rng.next();
            elements.push(Element::spring(
                format!("chain{i}"),
                i,
                Some(i + 1),
                SpringProps::elastic(k).with_viscous(10.0 * rng.next()),
            ));
        }
        for i in nt..n {
            elements.push(Element::mass(format!("m{i}"), i, 0.1 + 5.0 * rng.next()));
        }
        for e in 0..n {
            let a = rng.below(n);
            let b = rng.below(n);
            if a != b {
                elements.push(Element::spring(
                    format!("x{e}"),
                    a,
                    Some(b),
                    SpringProps::elastic(5.0e4 * rng.next()).with_loss_factor(0.05 * rng.next()),
                ));
            }
        }
        elements.push(Element::spring(
            "ground",
            n - 1,
            None,
            SpringProps::elastic(2.0e4),
        ));
        elements.push(Element::constrained_mass(
            "lever",
            1.0 + rng.next(),
            vec![(0, 0.4), (nt, 0.6), (n - 1, -0.3)],
        ));
        let net = Network::new(
            vec![
                Terminal::new("a", TerminalAxis::Z),
                Terminal::new("b", TerminalAxis::Z),
            ],
            (0..n_int).map(|i| format!("i{i}")).collect(),
            Role::Treatment,
            elements,
        )
        .unwrap();
        for _ in 0..5 {
            let w = 1.0 + 400.0 * rng.next();
            // Reference: the equivalent-viscous realization at this ω (c = ηk/ω reproduces the
            // loss factors exactly at ω), condensed with faer's LU.
            let eq = net.realization_at(w).unwrap();
            let reference = condensed_from_realization(&eq, w);
            let k = net.dynamic_stiffness(w).unwrap();
            let e = max_rel_diff(&reference, &k);
            assert!(e < 1e-10, "case {case} ({n} DOFs) at {w}: {e:e}");
            // Reciprocity: a passive network without gyroscopic or circulatory elements has K = Kᵀ.
            assert!((k[(0, 1)] - k[(1, 0)]).norm() < 1e-10 * k[(0, 0)].norm());
            // Internal motion solves D_ii x_i = −D_it y.
            let y = [cx(1.0, 0.5), cx(-0.3, 0.2)];
            let xi = net.internal_motion(w, &y).unwrap();
            let d = |i: usize, j: usize| cx(eq.k[(i, j)] - w * w * eq.m[(i, j)], w * eq.c[(i, j)]);
            for i in nt..n {
                let res: c64 = (0..nt).map(|j| d(i, j) * y[j]).sum::<c64>()
                    + (nt..n).map(|j| d(i, j) * xi[j - nt]).sum::<c64>();
                let scale: f64 = (0..n).map(|j| d(i, j).norm()).sum();
                assert!(
                    res.norm() < 1e-10 * scale,
                    "residual {} at DOF {i}",
                    res.norm()
                );
            }
        }
    }
}

/// Minimal parameters for each registry preset (its required ones, plausible values).
fn minimal(name: &str) -> Vec<(String, f64)> {
    let v: &[(&str, f64)] = match name {
        "msa" => &[("beater_mass_kg", 2.0), ("spring_stiffness_n_per_m", 1e5)],
        "davi" => &[("beater_mass_kg", 1.5), ("lever_ratio", 4.0)],
        "tma" => &[("mass_kg", 1.0), ("stiffness_n_per_m", 4e4)],
        "live" => &[("port_liquid_mass_kg", 0.3), ("area_ratio", 12.0)],
        "mva" => &[("mass_kg", 20.0), ("stiffness_n_per_m", 5e5)],
        "anisotropic-mva" => &[
            ("mass_kg", 20.0),
            ("stiffness_x_n_per_m", 5e5),
            ("stiffness_y_n_per_m", 6e5),
        ],
        "hub-pendulums" => &[
            ("pendulums", 5.0),
            ("bob_mass_kg", 2.0),
            ("pivot_radius_m", 0.3),
            ("tuned_order_per_rev", 4.0),
        ],
        _ => &[],
    };
    v.iter().map(|(k, x)| (k.to_string(), *x)).collect()
}

#[test]
fn registry_descriptors_match_the_devices_they_build() {
    let axis = TerminalAxis::Along("strut1".into());
    for d in device_presets().iter().filter(|d| d.name != "network") {
        let params = minimal(d.name);
        let input = PresetInput::new(&params, &axis, 31.4);
        let built = d
            .build(&input)
            .unwrap_or_else(|e| panic!("{}: {e}", d.name));
        let (device_params, n_terminals) = match &built {
            BuiltPreset::Frequency(dev) => (dev.parameters(), dev.terminals().len()),
            BuiltPreset::Periodic(dev) => (dev.parameters(), dev.terminals().len()),
        };
        assert_eq!(built.as_device().is_none(), d.periodic, "{}", d.name);
        assert_eq!(n_terminals, d.terminals.len(), "{}: terminals", d.name);
        // The tunable parameters the device offers are exactly those the descriptor marks, with
        // the same unit, and the given values arrive in the device.
        let mut offered: Vec<&str> = device_params
            .iter()
            .filter(|p| p.tunable)
            .map(|p| p.name.as_str())
            .collect();
        let mut described: Vec<&str> = d
            .parameters
            .iter()
            .filter(|p| p.tunable)
            .map(|p| p.name)
            .collect();
        offered.sort_unstable();
        described.sort_unstable();
        assert_eq!(offered, described, "{}: tunable parameters", d.name);
        for p in device_params.iter().filter(|p| p.tunable) {
            let desc = d.parameter(&p.name).unwrap();
            assert_eq!(desc.unit, p.unit, "{}.{}", d.name, p.name);
            if let Some(v) = input.get(&p.name) {
                assert_eq!(p.value, v, "{}.{}", d.name, p.name);
            }
        }
        // A missing required key, an unknown key and an out-of-range value are refused.
        let first_required = d
            .parameters
            .iter()
            .find(|p| p.presence == Presence::Required)
            .unwrap();
        let without: Vec<(String, f64)> = params
            .iter()
            .filter(|(k, _)| k != first_required.name)
            .cloned()
            .collect();
        assert!(matches!(
            d.build(&PresetInput::new(&without, &axis, 31.4)),
            Err(PresetError::Missing { .. })
        ));
        let mut extra = params.clone();
        extra.push(("no_such_key".into(), 1.0));
        assert!(matches!(
            d.build(&PresetInput::new(&extra, &axis, 31.4)),
            Err(PresetError::UnknownParameter { .. })
        ));
        let mut negative = params.clone();
        negative.push((first_required.name.into(), -1.0));
        assert!(matches!(
            d.build(&PresetInput::new(&negative, &axis, 31.4)),
            Err(PresetError::OutOfRange { .. })
        ));
    }
}

#[test]
fn hub_pendulums_take_a_length_or_an_order_not_both() {
    let axis = TerminalAxis::Z;
    let d = find_preset(device_presets(), "hub-pendulums").unwrap();
    let mut both = minimal("hub-pendulums");
    both.push(("length_m".into(), 0.02));
    assert!(matches!(
        d.build(&PresetInput::new(&both, &axis, 31.4)),
        Err(PresetError::Both { .. })
    ));
    // The order sets L: out of plane ω = Ω√(1 + R/L), so order 4 gives R/L = 15.
    let built = d
        .build(&PresetInput::new(&minimal("hub-pendulums"), &axis, 31.4))
        .unwrap();
    let length = built
        .as_device()
        .unwrap()
        .parameters()
        .into_iter()
        .find(|p| p.name == "length_m")
        .unwrap()
        .value;
    assert!((length - 0.3 / 15.0).abs() < 1e-12, "L = {length}");
}

#[test]
fn every_given_value_arrives_in_the_built_device_from_one_write() {
    // Every optional tunable parameter given too, at a value none of the defaults has: the
    // builders write each value once, into the configuration, and the device must hold it.
    let axis = TerminalAxis::Along("strut1".into());
    for d in device_presets().iter().filter(|d| d.name != "network") {
        let mut params = minimal(d.name);
        for (k, p) in d.parameters.iter().enumerate() {
            if p.tunable && matches!(p.presence, Presence::Default(_)) {
                params.push((p.name.to_string(), 0.37 + 0.01 * k as f64));
            }
        }
        // A later value for a key counts: the first stiffness-like entry given twice.
        if let Some((k, v)) = params.first().cloned() {
            params.insert(0, (k, v * 3.0));
        }
        let input = PresetInput::new(&params, &axis, 31.4);
        let built = d
            .build(&input)
            .unwrap_or_else(|e| panic!("{}: {e}", d.name));
        let device_params = match &built {
            BuiltPreset::Frequency(dev) => dev.parameters(),
            BuiltPreset::Periodic(dev) => dev.parameters(),
        };
        let mut seen = 0;
        for p in device_params.iter().filter(|p| p.tunable) {
            if let Some(v) = input.get(&p.name) {
                assert_eq!(p.value, v, "{}.{}", d.name, p.name);
                seen += 1;
            }
        }
        assert!(seen >= 1, "{}: no given tunable value compared", d.name);
    }
}
