//! Built-in blocks: flight-mechanics eigenvalues against the textbook matrices and the classical
//! mode approximations, the rigid-body substitution against the free rigid body it replaces,
//! and the servo actuator against its closed forms.

use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, Side, c64};
use rotorvib_ss::blocks::*;
use rotorvib_ss::synth::SplitMix64;
use rotorvib_ss::*;

const G: f64 = 9.80665;

fn no_lateral_long(l: Longitudinal, trim: Trim) -> FlightModel {
    FlightModel {
        name: "fm".into(),
        trim,
        longitudinal: l,
        lateral: None,
        controls: vec![],
    }
}

/// An aircraft-like derivative set with well-separated short-period and phugoid modes.
fn aircraft_long() -> Longitudinal {
    Longitudinal {
        x_u: -0.01,
        x_w: 0.04,
        x_q: 0.0,
        z_u: -0.3,
        z_w: -1.2,
        z_q: 0.0,
        m_u: 0.0,
        m_w: -0.05,
        m_q: -1.5,
    }
}

fn lateral_set() -> Lateral {
    Lateral {
        y_v: -0.15,
        y_p: 0.3,
        y_r: 0.8,
        l_v: -0.04,
        l_p: -4.0,
        l_r: 0.6,
        n_v: 0.02,
        n_p: -0.1,
        n_r: -0.5,
    }
}

/// Determinant of a small complex matrix by Gaussian elimination with partial pivoting.
fn det(mut m: Vec<Vec<c64>>) -> c64 {
    let n = m.len();
    let mut d = c64::new(1.0, 0.0);
    for k in 0..n {
        let p = (k..n)
            .max_by(|&a, &b| m[a][k].norm().total_cmp(&m[b][k].norm()))
            .unwrap();
        if p != k {
            m.swap(p, k);
            d = -d;
        }
        let piv = m[k][k];
        d *= piv;
        if piv.norm() == 0.0 {
            return c64::new(0.0, 0.0);
        }
        for i in k + 1..n {
            let f = m[i][k] / piv;
            for j in k..n {
                let v = m[k][j];
                m[i][j] -= f * v;
            }
        }
    }
    d
}

/// |det(λI − A)| relative to the product of the row norms of λI − A (Hadamard's bound).
fn char_residual(a: &[Vec<f64>], lam: c64) -> f64 {
    let n = a.len();
    let m: Vec<Vec<c64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| c64::new(f64::from(i == j), 0.0) * lam - a[i][j])
                .collect()
        })
        .collect();
    let bound: f64 = m
        .iter()
        .map(|r| r.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt())
        .product();
    det(m).norm() / bound
}

#[test]
fn short_period_equals_the_analytic_2x2_roots_when_decoupled() {
    // With g = 0 and X_w = X_q = Z_u = M_u = 0, the 4×4 splits into u (λ = X_u), θ (λ = 0) and
    // the short period [[Z_w, Z_q + U], [M_w, M_q]].
    let l = Longitudinal {
        x_w: 0.0,
        z_u: 0.0,
        ..aircraft_long()
    };
    let u0 = 60.0;
    let sys = flight_block(&no_lateral_long(
        l,
        Trim {
            u0_m_s: u0,
            w0_m_s: 0.0,
            theta0_rad: 0.0,
            gravity_m_s2: 0.0,
        },
    ))
    .unwrap();
    let p = poles(&sys).unwrap();
    let tr = l.z_w + l.m_q;
    let dt = l.z_w * l.m_q - (l.z_q + u0) * l.m_w;
    let disc = c64::new(tr * tr - 4.0 * dt, 0.0).sqrt();
    let sp = [
        (c64::new(tr, 0.0) + disc) * 0.5,
        (c64::new(tr, 0.0) - disc) * 0.5,
    ];
    let want = [sp[0], sp[1], c64::new(l.x_u, 0.0), c64::new(0.0, 0.0)];
    let mut worst: f64 = 0.0;
    for w in want {
        let best = p
            .iter()
            .map(|&x| (x - w).norm())
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(best / w.norm().max(1.0));
    }
    println!("short period {sp:?}: worst eigenvalue error {worst:.3e}");
    assert!(worst < 1e-13);
}

#[test]
fn longitudinal_poles_solve_the_textbook_quartic_and_match_the_mode_approximations() {
    let l = aircraft_long();
    let (u0, w0, th) = (60.0, 2.0, 0.05);
    let sys = flight_block(&no_lateral_long(
        l,
        Trim {
            u0_m_s: u0,
            w0_m_s: w0,
            theta0_rad: th,
            gravity_m_s2: G,
        },
    ))
    .unwrap();
    // Padfield's longitudinal system matrix, typed in here.
    let a = vec![
        vec![l.x_u, l.x_w, l.x_q - w0, -G * th.cos()],
        vec![l.z_u, l.z_w, l.z_q + u0, -G * th.sin()],
        vec![l.m_u, l.m_w, l.m_q, 0.0],
        vec![0.0, 0.0, 1.0, 0.0],
    ];
    let p = poles(&sys).unwrap();
    let worst = p.iter().map(|&x| char_residual(&a, x)).fold(0.0, f64::max);
    println!("longitudinal quartic residual {worst:.3e}, poles {p:?}");
    assert!(worst < 1e-12);
    // Short-period and phugoid approximations (level trim).
    let sys0 = flight_block(&no_lateral_long(
        l,
        Trim {
            u0_m_s: u0,
            w0_m_s: 0.0,
            theta0_rad: 0.0,
            gravity_m_s2: G,
        },
    ))
    .unwrap();
    let p0 = poles(&sys0).unwrap();
    let mut wn: Vec<f64> = p0.iter().filter(|x| x.im > 0.0).map(|x| x.norm()).collect();
    wn.sort_by(f64::total_cmp);
    assert_eq!(wn.len(), 2, "{p0:?}");
    let w_sp = (l.z_w * l.m_q - u0 * l.m_w).sqrt();
    // Phugoid with the short period residualised (ẇ = q̇ = 0, M_u = 0): q = −Z_u u/κ with
    // κ = U − Z_w M_q/M_w, so ω_p² = −g Z_u/κ (Lanchester's −g Z_u/U when M_q Z_w ≪ U M_w).
    let kappa = u0 - l.z_w * l.m_q / l.m_w;
    let w_ph = (-G * l.z_u / kappa).sqrt();
    let (e_ph, e_sp) = ((wn[0] - w_ph).abs() / w_ph, (wn[1] - w_sp).abs() / w_sp);
    println!(
        "phugoid {:.4} rad/s vs residualised {w_ph:.4} ({:.2}%), short period {:.4} vs 2x2 {w_sp:.4} ({:.2}%)",
        wn[0],
        100.0 * e_ph,
        wn[1],
        100.0 * e_sp
    );
    assert!(e_ph < 0.01 && e_sp < 0.01);
}

#[test]
fn lateral_poles_solve_the_textbook_quintic_and_six_dof_is_the_union() {
    let (u0, w0, th) = (40.0, 1.5, 0.08);
    let la = lateral_set();
    let trim = Trim {
        u0_m_s: u0,
        w0_m_s: w0,
        theta0_rad: th,
        gravity_m_s2: G,
    };
    let model = FlightModel {
        lateral: Some(la),
        ..no_lateral_long(aircraft_long(), trim)
    };
    let sys = flight_block(&model).unwrap();
    assert_eq!(sys.n_states(), 9);
    // Padfield's lateral matrix over (v, p, r, φ, ψ).
    let lat = vec![
        vec![la.y_v, la.y_p + w0, la.y_r - u0, G * th.cos(), 0.0],
        vec![la.l_v, la.l_p, la.l_r, 0.0, 0.0],
        vec![la.n_v, la.n_p, la.n_r, 0.0, 0.0],
        vec![0.0, 1.0, th.tan(), 0.0, 0.0],
        vec![0.0, 0.0, 1.0 / th.cos(), 0.0, 0.0],
    ];
    let long = vec![
        vec![-0.01, 0.04, -w0, -G * th.cos()],
        vec![-0.3, -1.2, u0, -G * th.sin()],
        vec![0.0, -0.05, -1.5, 0.0],
        vec![0.0, 0.0, 1.0, 0.0],
    ];
    let p = poles(&sys).unwrap();
    let mut n_lat = 0;
    for &x in &p {
        let (rl, rg) = (char_residual(&lat, x), char_residual(&long, x));
        assert!(
            rl.min(rg) < 1e-12,
            "pole {x} solves neither: {rl:.2e} {rg:.2e}"
        );
        if rl < 1e-12 {
            n_lat += 1;
        }
    }
    assert!(n_lat >= 5, "{p:?}");
}

#[test]
fn acceleration_outputs_are_the_kinematic_ones() {
    // a_z = ẇ − U q: check against the state derivative computed from A and B directly.
    let model = FlightModel {
        lateral: Some(lateral_set()),
        controls: vec![ControlDerivatives {
            channel: Channel::new("theta0", Quantity::Rotation),
            x: 0.5,
            y: 0.1,
            z: -40.0,
            l: 0.3,
            m: 2.0,
            n: -0.4,
        }],
        ..no_lateral_long(
            aircraft_long(),
            Trim {
                u0_m_s: 30.0,
                w0_m_s: 1.0,
                theta0_rad: 0.0,
                gravity_m_s2: G,
            },
        )
    };
    let sys = flight_block(&model).unwrap();
    let mut rng = SplitMix64::new(3);
    let x: Vec<f64> = (0..9).map(|_| rng.normal()).collect();
    let u: Vec<f64> = (0..sys.n_inputs()).map(|_| rng.normal()).collect();
    let xdot: Vec<f64> = (0..9)
        .map(|i| {
            (0..9).map(|j| sys.a()[(i, j)] * x[j]).sum::<f64>()
                + (0..u.len()).map(|j| sys.b()[(i, j)] * u[j]).sum::<f64>()
        })
        .collect();
    let y = |name: &str| {
        let o = sys.output_index(name).unwrap();
        (0..9).map(|j| sys.c()[(o, j)] * x[j]).sum::<f64>()
            + (0..u.len()).map(|j| sys.d()[(o, j)] * u[j]).sum::<f64>()
    };
    // x = [u, w, q, θ, v, p, r, φ, ψ]
    let (u0, w0) = (30.0, 1.0);
    assert!((y("fm.az") - (xdot[1] - u0 * x[2])).abs() < 1e-12);
    assert!((y("fm.ax") - (xdot[0] + w0 * x[2])).abs() < 1e-12);
    assert!((y("fm.ay") - (xdot[4] + u0 * x[6] - w0 * x[5])).abs() < 1e-12);
    assert!((y("fm.qdot") - xdot[2]).abs() < 1e-12);
    // The control's heave derivative reaches ẇ.
    let ci = sys.input_index("theta0").unwrap();
    assert_eq!(sys.b()[(1, ci)], -40.0);
}

/// A free-free modal plant: six rigid modes (ω = 0) and two elastic modes, three force inputs,
/// outputs [2 displacements, 1 velocity, 2 accelerations] built like rotorvib-cms's export.
/// Returns the plant, the rigid acceleration rows and the mass matrix and Ψ.
struct Free {
    plant: StateSpace,
    accel_rows: Mat<f64>,
    map: RigidModeMap,
    elastic: Vec<(f64, f64)>,
    shapes: Mat<f64>,
}

fn free_body(seed: u64) -> Free {
    let mut rng = SplitMix64::new(seed);
    // Rigid-body mass matrix at the CG: m = 2000 kg, inertias with a product I_xz.
    let mut mrb = Mat::<f64>::zeros(6, 6);
    for i in 0..3 {
        mrb[(i, i)] = 2000.0;
    }
    mrb[(3, 3)] = 1500.0;
    mrb[(4, 4)] = 6000.0;
    mrb[(5, 5)] = 5000.0;
    mrb[(3, 5)] = 300.0;
    mrb[(5, 3)] = 300.0;
    // Ψ = L⁻ᵀ Q (M = L Lᵀ, Q orthogonal) gives Ψᵀ M Ψ = I.
    let l = mrb.llt(Side::Lower).unwrap().L().to_owned();
    let q = Mat::<f64>::from_fn(6, 6, |_, _| rng.normal())
        .qr()
        .compute_Q();
    let linv = l.partial_piv_lu().inverse();
    let psi = Mat::<f64>::from_fn(6, 6, |i, j| (0..6).map(|k| linv[(k, i)] * q[(k, j)]).sum());
    let map = RigidModeMap::from_shapes_at_cg(psi, &mrb).unwrap();
    let elastic = vec![
        (2.0 * std::f64::consts::PI * 5.0, 0.02),
        (2.0 * std::f64::consts::PI * 9.0, 0.03),
    ];
    let nm = 8;
    let n = 2 * nm;
    let mut a = Mat::<f64>::zeros(n, n);
    for k in 0..nm {
        a[(2 * k, 2 * k + 1)] = 1.0;
        if k >= 6 {
            let (w, z) = elastic[k - 6];
            a[(2 * k + 1, 2 * k)] = -w * w;
            a[(2 * k + 1, 2 * k + 1)] = -2.0 * z * w;
        }
    }
    let m = 3;
    let phig = Mat::<f64>::from_fn(nm, m, |_, _| rng.normal() * 0.03);
    let mut b = Mat::<f64>::zeros(n, m);
    for k in 0..nm {
        for j in 0..m {
            b[(2 * k + 1, j)] = phig[(k, j)];
        }
    }
    let shapes = Mat::<f64>::from_fn(5, nm, |_, _| rng.normal() * 0.03);
    let mut c = Mat::<f64>::zeros(5, n);
    let mut d = Mat::<f64>::zeros(5, m);
    let mut accel_rows = Mat::<f64>::zeros(5, 6);
    for k in 0..nm {
        c[(0, 2 * k)] = shapes[(0, k)];
        c[(1, 2 * k)] = shapes[(1, k)];
        c[(2, 2 * k + 1)] = shapes[(2, k)];
        for o in 3..5 {
            c[(o, 2 * k)] = shapes[(o, k)] * a[(2 * k + 1, 2 * k)];
            c[(o, 2 * k + 1)] = shapes[(o, k)] * a[(2 * k + 1, 2 * k + 1)];
            for j in 0..m {
                d[(o, j)] += shapes[(o, k)] * phig[(k, j)];
            }
            if k < 6 {
                accel_rows[(o, k)] = shapes[(o, k)];
            }
        }
    }
    let plant = StateSpace::new(
        a,
        b,
        c,
        d,
        vec![
            Channel::new("hub.fx", Quantity::Force),
            Channel::new("hub.fz", Quantity::Force),
            Channel::new("tail.fy", Quantity::Force),
        ],
        vec![
            Channel::new("s1.dz", Quantity::Displacement),
            Channel::new("s2.dx", Quantity::Displacement),
            Channel::new("s3.vz", Quantity::Velocity),
            Channel::new("ckpt.az", Quantity::Acceleration),
            Channel::new("ckpt.ay", Quantity::Acceleration),
        ],
    )
    .unwrap();
    Free {
        plant,
        accel_rows,
        map,
        elastic,
        shapes,
    }
}

fn frf(sys: &StateSpace, w: f64) -> Mat<c64> {
    FrequencyResponse::prepare(sys, &FrfOptions::forced(FrfPath::DenseLu))
        .unwrap()
        .eval(w)
        .unwrap()
}

fn zero_flight() -> FlightModel {
    FlightModel {
        name: "fm".into(),
        trim: Trim {
            u0_m_s: 0.0,
            w0_m_s: 0.0,
            theta0_rad: 0.0,
            gravity_m_s2: 0.0,
        },
        longitudinal: Longitudinal {
            x_u: 0.0,
            x_w: 0.0,
            x_q: 0.0,
            z_u: 0.0,
            z_w: 0.0,
            z_q: 0.0,
            m_u: 0.0,
            m_w: 0.0,
            m_q: 0.0,
        },
        lateral: Some(Lateral {
            y_v: 0.0,
            y_p: 0.0,
            y_r: 0.0,
            l_v: 0.0,
            l_p: 0.0,
            l_r: 0.0,
            n_v: 0.0,
            n_p: 0.0,
            n_r: 0.0,
        }),
        controls: vec![],
    }
}

#[test]
fn substitution_with_zero_derivatives_reproduces_the_free_body() {
    // No aerodynamics, no gravity, no trim speed: the flight block is the free rigid body, so
    // the substituted plant must have the same transfer function as the modal plant.
    let f = free_body(7);
    let sub = substitute_rigid_body(
        &f.plant,
        &RigidSubstitution {
            flight: zero_flight(),
            map: f.map.clone(),
            rigid_threshold_rad_s: 0.06,
            rigid_accel_rows: f.accel_rows.clone(),
        },
    )
    .unwrap();
    assert_eq!(sub.plant.n_states(), f.plant.n_states());
    let mut rng = SplitMix64::new(1);
    let mut worst: f64 = 0.0;
    for _ in 0..6 {
        let w = 10f64.powf(rng.range(-0.5, 2.0));
        let g0 = frf(&f.plant, w);
        let g1 = frf(&sub.plant, w);
        for i in 0..5 {
            for j in 0..3 {
                let e = (g1[(i, j)] - g0[(i, j)]).norm() / g0[(i, j)].norm();
                worst = worst.max(e);
            }
        }
    }
    println!("zero-derivative substitution vs free modal plant: {worst:.3e}");
    assert!(worst < 1e-9);
}

#[test]
fn substitution_keeps_elastic_poles_and_gives_exactly_the_flight_poles() {
    let f = free_body(8);
    let flight = FlightModel {
        name: "fm".into(),
        trim: Trim {
            u0_m_s: 40.0,
            w0_m_s: 1.0,
            theta0_rad: 0.05,
            gravity_m_s2: G,
        },
        longitudinal: aircraft_long(),
        lateral: Some(lateral_set()),
        controls: vec![ControlDerivatives {
            channel: Channel::new("theta1s", Quantity::Rotation),
            x: -9.0,
            y: 0.0,
            z: 1.0,
            l: 0.0,
            m: -15.0,
            n: 0.0,
        }],
    };
    let sub = substitute_rigid_body(
        &f.plant,
        &RigidSubstitution {
            flight: flight.clone(),
            map: f.map.clone(),
            rigid_threshold_rad_s: 0.06,
            rigid_accel_rows: f.accel_rows.clone(),
        },
    )
    .unwrap();
    let block = flight_block(&flight).unwrap();
    // Exactly block-diagonal: the flight block's A, the position kinematics, the elastic blocks.
    let a = sub.plant.a();
    for i in 0..16 {
        for j in 0..16 {
            let v = a[(i, j)];
            if i < 9 && j < 9 {
                assert_eq!(v, block.a()[(i, j)]);
            } else if i >= 12 && j >= 12 {
                assert_eq!(v, f.plant.a()[(i, j)]);
            } else if (i < 12) != (j < 12) {
                assert_eq!(v, 0.0, "coupling entry ({i}, {j})");
            }
        }
    }
    let mut want = poles(&block).unwrap();
    want.extend([c64::new(0.0, 0.0); 3]); // the three CG position integrators
    for &(w, z) in &f.elastic {
        let wd = w * (1.0 - z * z).sqrt();
        want.push(c64::new(-z * w, wd));
        want.push(c64::new(-z * w, -wd));
    }
    let got = poles(&sub.plant).unwrap();
    assert_eq!(got.len(), want.len());
    let mut used = vec![false; got.len()];
    let mut worst: f64 = 0.0;
    for w in &want {
        let (k, e) = got
            .iter()
            .enumerate()
            .filter(|(k, _)| !used[*k])
            .map(|(k, g)| (k, (g - w).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        used[k] = true;
        // Repeated zero poles (ψ and the positions) form Jordan blocks: allow √ε spread there.
        let tol = if w.norm() == 0.0 {
            1e-6
        } else {
            1e-10 * w.norm().max(1.0)
        };
        assert!(e < tol, "pole {w} missing (nearest off by {e:.2e})");
        if w.norm() > 0.0 {
            worst = worst.max(e / w.norm().max(1.0));
        }
    }
    println!("substituted poles vs flight block ∪ elastic: worst relative error {worst:.3e}");
    let rep = classify_flight_poles(&sub.plant, sub.flight_states.clone(), 0.06).unwrap();
    assert_eq!(rep.flight.len(), 12);
    assert_eq!(rep.other.len(), 4);
    for o in &rep.other {
        assert!(o.natural_freq_hz > 4.0, "{o:?}");
    }
    assert!(
        rep.participation.iter().all(|&p| p == 0.0 || p == 1.0),
        "{:?}",
        rep.participation
    );
    // The control reaches the cockpit accelerometer through the rigid modal accelerations only.
    let j = sub.plant.input_index("theta1s").unwrap();
    let o = sub.plant.output_index("ckpt.az").unwrap();
    let psi_inv = f.map.to_modal();
    // ν̇ forcing of the control: (u̇, v̇, ẇ, ṗ, q̇, ṙ) = (X, Y, Z, L, M, N).
    let nud = [-9.0, 0.0, 1.0, 0.0, -15.0, 0.0];
    let want_d: f64 = (0..6)
        .map(|k| f.accel_rows[(3, k)] * (0..6).map(|i| psi_inv[(k, i)] * nud[i]).sum::<f64>())
        .sum();
    assert!((sub.plant.d()[(o, j)] - want_d).abs() < 1e-12 * want_d.abs().max(1e-12));
}

#[test]
fn substitution_refuses_plants_without_six_leading_rigid_modes() {
    let f = free_body(9);
    let sub = RigidSubstitution {
        flight: zero_flight(),
        map: f.map.clone(),
        rigid_threshold_rad_s: 1e-9,
        rigid_accel_rows: f.accel_rows.clone(),
    };
    // With a threshold below every |ω| only modes with ω = 0 exactly count: still six, so the
    // twelve flight states replace exactly the twelve rigid modal states and every elastic state
    // is kept.
    let ok = substitute_rigid_body(&f.plant, &sub).unwrap();
    assert_eq!(ok.flight_states, 0..12);
    assert_eq!(ok.elastic_states, 12..f.plant.n_states());
    assert_eq!(ok.plant.n_states(), f.plant.n_states());
    let sub_hi = RigidSubstitution {
        rigid_threshold_rad_s: 40.0,
        ..sub.clone()
    };
    let err = substitute_rigid_body(&f.plant, &sub_hi).unwrap_err();
    assert!(
        matches!(
            err,
            BlockError::RigidModeCount {
                found: 7,
                total: 7,
                ..
            }
        ),
        "{err}"
    );
    let long_only = RigidSubstitution {
        flight: FlightModel {
            lateral: None,
            ..zero_flight()
        },
        ..sub
    };
    assert!(matches!(
        substitute_rigid_body(&f.plant, &long_only),
        Err(BlockError::Incomplete { .. })
    ));
}

#[test]
fn rigid_map_checks_mass_normalisation_and_moves_shapes_to_the_cg() {
    let mut m = Mat::<f64>::zeros(6, 6);
    for i in 0..6 {
        m[(i, i)] = if i < 3 { 100.0 } else { 20.0 };
    }
    let psi = Mat::<f64>::from_fn(
        6,
        6,
        |i, j| {
            if i == j { 1.0 / m[(i, i)].sqrt() } else { 0.0 }
        },
    );
    // Twice the normalised shapes: Ψᵀ M Ψ = 4 I.
    let bad = Mat::<f64>::from_fn(6, 6, |i, j| 2.0 * psi[(i, j)]);
    assert!(matches!(
        RigidModeMap::from_shapes_at_cg(bad, &m),
        Err(BlockError::NotMassNormalised { row: 1, col: 1, .. })
    ));
    // Node at r = (1, 2, 3) m from the CG, structural axes x aft, z up: R = diag(−1, 1, −1).
    let r = [1.0, 2.0, 3.0];
    let rot = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]];
    // Shapes at the node (structural axes) of a body whose CG motion in body axes is Ψ.
    let mut node = Mat::<f64>::zeros(6, 6);
    for j in 0..6 {
        // Body → structural (Rᵀ = R here).
        let tcg: Vec<f64> = (0..3).map(|i| rot[i][i] * psi[(i, j)]).collect();
        let th: Vec<f64> = (0..3).map(|i| rot[i][i] * psi[(3 + i, j)]).collect();
        let cr = [
            th[1] * r[2] - th[2] * r[1],
            th[2] * r[0] - th[0] * r[2],
            th[0] * r[1] - th[1] * r[0],
        ];
        for i in 0..3 {
            node[(i, j)] = tcg[i] + cr[i];
            node[(3 + i, j)] = th[i];
        }
    }
    let back = RigidModeMap::shapes_at_cg(&node, r, rot).unwrap();
    for i in 0..6 {
        for j in 0..6 {
            assert!((back[(i, j)] - psi[(i, j)]).abs() < 1e-15);
        }
    }
    let map = RigidModeMap::from_shapes_at_cg(back, &m).unwrap();
    assert!((map.to_modal()[(0, 0)] - 10.0).abs() < 1e-12);
    let not_rot = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]];
    assert!(RigidModeMap::shapes_at_cg(&node, r, not_rot).is_err());
}

fn servo(zeta: f64, bw: ActuatorBandwidth, gain: f64) -> StateSpace {
    servo_actuator(&ServoActuator {
        command: Channel::new("act.cmd", Quantity::Signal),
        output: Channel::new("act.pos", Quantity::Displacement),
        bandwidth: bw,
        damping_ratio: zeta,
        gain,
    })
    .unwrap()
}

#[test]
fn servo_dc_gain_resonance_and_half_power_bandwidth_match_closed_forms() {
    let (k, f_hz, zeta) = (0.02, 12.0, 0.3);
    let wa = 2.0 * std::f64::consts::PI * f_hz;
    let sys = servo(zeta, ActuatorBandwidth::Hz(f_hz), k);
    let fr = FrequencyResponse::prepare(&sys, &FrfOptions::auto()).unwrap();
    let g0 = fr.eval(0.0).unwrap()[(0, 0)];
    assert!((g0 - c64::new(k, 0.0)).norm() < 1e-15 * k);
    // Resonance: |G| = K/(2ζ√(1−ζ²)) at ω_r = ω_a√(1 − 2ζ²), and it is a maximum.
    let wr = wa * (1.0 - 2.0 * zeta * zeta).sqrt();
    let peak = k / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
    let gr = fr.eval(wr).unwrap()[(0, 0)].norm();
    assert!((gr - peak).abs() < 1e-13 * peak, "{gr} vs {peak}");
    for s in [0.999, 1.001] {
        assert!(fr.eval(wr * s).unwrap()[(0, 0)].norm() < gr);
    }
    // −3 dB: |G| = K/√2 at ω_b = ω_a √(1 − 2ζ² + √((1 − 2ζ²)² + 1)).
    let q = 1.0 - 2.0 * zeta * zeta;
    let wb = wa * (q + (q * q + 1.0).sqrt()).sqrt();
    let gb = fr.eval(wb).unwrap()[(0, 0)].norm();
    println!(
        "servo: DC {:.3e} err, peak {gr:.6} vs {peak:.6}, -3 dB at {wb:.4} rad/s: |G|/K = {:.15}",
        (g0.re - k).abs(),
        gb / k
    );
    assert!((gb - k / 2f64.sqrt()).abs() < 1e-13 * k);
    // Same actuator given in rad/s.
    let sys2 = servo(zeta, ActuatorBandwidth::RadPerS(wa), k);
    assert_eq!(sys2.a()[(1, 0)], sys.a()[(1, 0)]);
    assert!(
        servo_actuator(&ServoActuator {
            command: Channel::new("c", Quantity::Signal),
            output: Channel::new("y", Quantity::Force),
            bandwidth: ActuatorBandwidth::Hz(-1.0),
            damping_ratio: 0.5,
            gain: 1.0,
        })
        .is_err()
    );
}

#[test]
fn structural_loads_reach_the_flight_outputs_through_the_rigid_mass_matrix() {
    // Independent path: the flight block's response to its external accelerations, driven by
    // the generalised load per inertia Ψ Φ_rᵀ g u = Ψ B_r u, must equal the substituted plant's
    // flight outputs from the structural inputs.
    let f = free_body(10);
    let flight = FlightModel {
        name: "fm".into(),
        trim: Trim {
            u0_m_s: 35.0,
            w0_m_s: 0.5,
            theta0_rad: 0.03,
            gravity_m_s2: G,
        },
        longitudinal: aircraft_long(),
        lateral: Some(lateral_set()),
        controls: vec![],
    };
    let sub = substitute_rigid_body(
        &f.plant,
        &RigidSubstitution {
            flight: flight.clone(),
            map: f.map.clone(),
            rigid_threshold_rad_s: 0.06,
            rigid_accel_rows: f.accel_rows.clone(),
        },
    )
    .unwrap();
    let block = flight_block(&flight).unwrap();
    let psi = f.map.to_body();
    // B_r: the η̇ rows of the rigid modes; Ψ B_r in the order (ax, ay, az, pdot, qdot, rdot).
    let psi_br = Mat::<f64>::from_fn(6, 3, |i, j| {
        (0..6)
            .map(|k| psi[(i, k)] * f.plant.b()[(2 * k + 1, j)])
            .sum()
    });
    let ext: Vec<usize> = [
        "ax_ext", "ay_ext", "az_ext", "pdot_ext", "qdot_ext", "rdot_ext",
    ]
    .iter()
    .map(|s| block.input_index(&format!("fm.{s}")).unwrap())
    .collect();
    let mut worst: f64 = 0.0;
    for w in [0.05, 0.3, 2.0, 15.0] {
        let gb = frf(&block, w);
        let gs = frf(&sub.plant, w);
        for (o, ch) in block.outputs().iter().enumerate() {
            let so = sub.plant.output_index(&ch.name).unwrap();
            for j in 0..3 {
                let want: c64 = (0..6).map(|k| gb[(o, ext[k])] * psi_br[(k, j)]).sum();
                let e = (gs[(so, j)] - want).norm() / want.norm().max(1e-300);
                worst = worst.max(e);
            }
        }
    }
    println!("flight outputs from structural loads vs block x Psi B_r: {worst:.3e}");
    assert!(worst < 1e-9);
}

#[test]
fn rigid_acceleration_rows_are_read_from_displacement_twins() {
    let f = free_body(12);
    // Add displacement twins of the two accelerometers (same shape rows on η).
    let (a, b, c, d, i, mut o) = f.plant.clone().into_parts();
    let n = a.nrows();
    let c2 = Mat::<f64>::from_fn(7, n, |r, j| {
        if r < 5 {
            c[(r, j)]
        } else if j % 2 == 0 {
            f.shapes[(r - 2, j / 2)]
        } else {
            0.0
        }
    });
    let d2 = Mat::<f64>::from_fn(7, 3, |r, j| if r < 5 { d[(r, j)] } else { 0.0 });
    o.push(Channel::new("ckpt.dz", Quantity::Displacement));
    o.push(Channel::new("ckpt.dy", Quantity::Displacement));
    let plant = StateSpace::new(a, b, c2, d2, i, o).unwrap();
    let rows = rigid_accel_rows(&plant, &[("ckpt.az", "ckpt.dz"), ("ckpt.ay", "ckpt.dy")]).unwrap();
    for r in 0..5 {
        for k in 0..6 {
            assert_eq!(rows[(r, k)], f.accel_rows[(r, k)]);
        }
    }
    assert!(rows.as_ref().subrows(5, 2).norm_max() == 0.0);
    // A missing twin and a wrong pairing are errors.
    assert!(rigid_accel_rows(&plant, &[("ckpt.az", "ckpt.dz")]).is_err());
    assert!(rigid_accel_rows(&plant, &[("ckpt.az", "s3.vz"), ("ckpt.ay", "ckpt.dy")]).is_err());
}
