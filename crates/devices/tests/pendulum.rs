//! Hub-mounted centrifugal pendulums: the rotating-frame tuning against the exact kinematics, the
//! fixed-frame antiresonance at N_bΩ of sets tuned to (N_b ∓ 1)Ω, its dependence on Ω, and the
//! device against an independent Coleman transform of the rotating-frame pendulum equations.

use faer::linalg::solvers::Solve;
use faer::{Mat, c64};
use rotorvib_devices::*;
use std::f64::consts::PI;

const OMEGA: f64 = 31.416; // 300 rpm
const NB: usize = 5; // blades of the rotor whose N_b/rev is to be absorbed

fn set(
    pendulums: usize,
    plane: PendulumPlane,
    order: f64,
    damping: f64,
    spin: SpinDirection,
) -> HubPendulumSet {
    let r = 0.4;
    HubPendulumSet::new(HubPendulumConfig {
        pendulums,
        plane,
        bob_mass_kg: 2.5,
        pivot_radius_m: r,
        length_m: pendulum_length_m(plane, order, r).unwrap(),
        pivot_damping_n_m_s_per_rad: damping,
        rotor_speed_rad_s: OMEGA,
        spin,
    })
    .unwrap()
}

/// Linearised stiffness and mass of a one-DOF Lagrangian `l(q, q̇)` at rest, by central
/// differences: `k = −∂²l/∂q²`, `m = ∂²l/∂q̇²`.
fn linearise(l: impl Fn(f64, f64) -> f64) -> (f64, f64) {
    // l is exactly quadratic in q̇, so a unit step is exact there; in q the step trades the
    // O(h²) truncation against rounding.
    let h = 1e-3;
    let k = -(l(h, 0.0) - 2.0 * l(0.0, 0.0) + l(-h, 0.0)) / (h * h);
    let m = l(0.0, 1.0) - 2.0 * l(0.0, 0.0) + l(0.0, -1.0);
    (k, m)
}

/// The tuning frequencies from the exact point-mass kinematics in the rotating frame (velocity
/// `ω × r + ṙ_rel`), linearised numerically, against Ω√(R/L) and Ω√(1 + R/L).
#[test]
fn tuning_frequencies_match_the_exact_kinematics() {
    let (m, r) = (2.5, 0.4);
    for l in [0.4 / 16.0, 0.4 / 36.0, 0.1, 0.37] {
        let in_plane = |phi: f64, dphi: f64| {
            // r = (R + L cos φ, −L sin φ): φ positive against the rotation.
            let (s, c) = phi.sin_cos();
            let vx = -l * s * dphi - OMEGA * (-l * s);
            let vy = -l * c * dphi + OMEGA * (r + l * c);
            0.5 * m * (vx * vx + vy * vy)
        };
        let (k, mm) = linearise(in_plane);
        let exact = (k / mm).sqrt();
        let closed = in_plane_pendulum_omega(OMEGA, r, l);
        eprintln!(
            "in plane, L = {l:.5} m: exact-kinematics relative error {:.2e}",
            (exact - closed).abs() / closed
        );
        assert!(
            (exact - closed).abs() < 1e-6 * closed,
            "in plane L = {l}: {exact} vs {closed}"
        );
        let out_of_plane = |th: f64, dth: f64| {
            let (s, c) = th.sin_cos();
            let vx = -l * s * dth;
            let vy = OMEGA * (r + l * c);
            let vz = l * c * dth;
            0.5 * m * (vx * vx + vy * vy + vz * vz)
        };
        let (k, mm) = linearise(out_of_plane);
        let exact = (k / mm).sqrt();
        let closed = out_of_plane_pendulum_omega(OMEGA, r, l);
        eprintln!(
            "out of plane, L = {l:.5} m: exact-kinematics relative error {:.2e}",
            (exact - closed).abs() / closed
        );
        assert!(
            (exact - closed).abs() < 1e-6 * closed,
            "out of plane L = {l}: {exact} vs {closed}"
        );
    }
    // The device reports the same, and the length formula inverts it.
    let s = set(
        4,
        PendulumPlane::InPlane,
        4.0,
        0.0,
        SpinDirection::CounterClockwiseFromAbove,
    );
    assert!((s.rotating_frequency_rad_s() - 4.0 * OMEGA).abs() < 1e-10 * OMEGA);
    let s = set(
        4,
        PendulumPlane::OutOfPlane,
        5.0,
        0.0,
        SpinDirection::CounterClockwiseFromAbove,
    );
    assert!((s.rotating_frequency_rad_s() - 5.0 * OMEGA).abs() < 1e-10 * OMEGA);
    assert!(pendulum_length_m(PendulumPlane::OutOfPlane, 1.0, 0.4).is_err());
    assert!(pendulum_length_m(PendulumPlane::InPlane, -2.0, 0.4).is_err());
}

/// Hub response to a force phasor `f` at ω for a hub of mass `mh` on springs `kh` in every
/// terminal direction with the device attached, from the uncondensed [hub; pendulum] system.
fn hub_response(dev: &HubPendulumSet, mh: f64, kh: f64, w: f64, f: &[c64]) -> Vec<c64> {
    let re = dev.realization().unwrap();
    let n = re.m.nrows();
    let nt = re.n_terminals;
    let d = Mat::from_fn(n, n, |i, j| {
        let mut v = c64::new(re.k[(i, j)] - w * w * re.m[(i, j)], w * re.c[(i, j)]);
        if i == j && i < nt {
            v += c64::new(kh - w * w * mh, 0.0);
        }
        v
    });
    let rhs = Mat::from_fn(n, 1, |i, _| if i < nt { f[i] } else { c64::new(0.0, 0.0) });
    let x = d.partial_piv_lu().solve(&rhs);
    (0..nt).map(|i| x[(i, 0)]).collect()
}

fn norm(v: &[c64]) -> f64 {
    v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt()
}

/// A set tuned to (N_b − 1)Ω in the rotating frame blocks the forward-whirling N_b/rev hub motion,
/// one tuned to (N_b + 1)Ω the backward-whirling one; each leaves the other whirl alone.
#[test]
fn in_plane_sets_antiresonate_at_nb_per_rev() {
    let (mh, kh) = (150.0, 150.0 * (2.0 * PI * 4.0f64).powi(2));
    let w = NB as f64 * OMEGA;
    for spin in [
        SpinDirection::CounterClockwiseFromAbove,
        SpinDirection::ClockwiseFromAbove,
    ] {
        // Forward whirl (with the rotor): x = cos ωt, y = ± sin ωt.
        let sgn = if spin == SpinDirection::CounterClockwiseFromAbove {
            1.0
        } else {
            -1.0
        };
        let forward = [c64::new(1.0, 0.0), c64::new(0.0, -sgn)];
        let backward = [c64::new(1.0, 0.0), c64::new(0.0, sgn)];
        let bare = 1.0 / (kh - w * w * mh).abs() * 2f64.sqrt();
        for (pendulums, order, blocked, passed) in [
            (NB, NB as f64 - 1.0, forward, backward),
            (NB, NB as f64 + 1.0, backward, forward),
            (3, NB as f64 - 1.0, forward, backward),
            (4, NB as f64 + 1.0, backward, forward),
        ] {
            let dev = set(pendulums, PendulumPlane::InPlane, order, 0.0, spin);
            let (fw, bw) = dev.fixed_frame_frequencies_rad_s();
            let target = if order < NB as f64 { fw } else { bw };
            assert!((target - w).abs() < 1e-9 * w);
            let y_b = norm(&hub_response(&dev, mh, kh, w, &blocked));
            let y_p = norm(&hub_response(&dev, mh, kh, w, &passed));
            eprintln!(
                "{spin:?}, {pendulums} pendulums at {order}/rev: blocked whirl |y| = {y_b:.3e} m/N, other whirl {y_p:.3e} (bare hub {bare:.3e})"
            );
            assert!(y_b < 1e-9 * bare, "{y_b:e} vs {bare:e}");
            assert!(y_p > 0.1 * bare);
            // The condensed K(ω) is singular exactly there (an undamped internal resonance).
            assert!(matches!(
                dev.dynamic_stiffness(w),
                Err(DeviceError::SingularInternal { .. })
            ));
        }
    }
}

/// The antiresonance follows the rotor speed: at Ω' = 1.15Ω it lies at N_bΩ', not at N_bΩ.
#[test]
fn antiresonance_follows_rotor_speed() {
    let (mh, kh) = (150.0, 150.0 * (2.0 * PI * 4.0f64).powi(2));
    let mut dev = set(
        NB,
        PendulumPlane::InPlane,
        NB as f64 - 1.0,
        0.0,
        SpinDirection::CounterClockwiseFromAbove,
    );
    let forward = [c64::new(1.0, 0.0), c64::new(0.0, -1.0)];
    for speed in [OMEGA, 1.15 * OMEGA] {
        dev.set_parameter("rotor_speed_rad_s", speed).unwrap();
        let w = NB as f64 * speed;
        let bare = 2f64.sqrt() / (kh - w * w * mh).abs();
        assert!(norm(&hub_response(&dev, mh, kh, w, &forward)) < 1e-9 * bare);
        assert!((dev.rotating_frequency_rad_s() - (NB as f64 - 1.0) * speed).abs() < 1e-9 * speed);
    }
    let w_old = NB as f64 * OMEGA;
    let bare = 2f64.sqrt() / (kh - w_old * w_old * mh).abs();
    assert!(norm(&hub_response(&dev, mh, kh, w_old, &forward)) > 0.01 * bare);
    // Out of plane: a collective set tuned to N_b/rev blocks vertical N_b/rev hub motion.
    let mut dz = set(
        4,
        PendulumPlane::OutOfPlane,
        NB as f64,
        0.0,
        SpinDirection::CounterClockwiseFromAbove,
    );
    for speed in [OMEGA, 0.9 * OMEGA] {
        dz.set_parameter("rotor_speed_rad_s", speed).unwrap();
        let w = NB as f64 * speed;
        let bare = 1.0 / (kh - w * w * mh).abs();
        let y = norm(&hub_response(&dz, mh, kh, w, &[c64::new(1.0, 0.0)]));
        assert!(y < 1e-9 * bare, "{y:e} vs {bare:e}");
    }
}

/// With pivot damping the blocked-whirl response has its minimum near N_bΩ.
#[test]
fn damped_antiresonance_near_nb_per_rev() {
    // Effective absorber mass N m/2 = 6.25 kg on a 40 kg hub; pivot damping ξ ≈ 0.1 %.
    let (mh, kh) = (40.0, 40.0 * (2.0 * PI * 4.0f64).powi(2));
    let dev = set(
        NB,
        PendulumPlane::InPlane,
        NB as f64 + 1.0,
        1.2e-4,
        SpinDirection::CounterClockwiseFromAbove,
    );
    let backward = [c64::new(1.0, 0.0), c64::new(0.0, 1.0)];
    let w0 = NB as f64 * OMEGA;
    let (mut best, mut at) = (f64::INFINITY, 0.0);
    for i in 0..=400 {
        let w = w0 * (0.98 + 0.0001 * i as f64);
        let y = norm(&hub_response(&dev, mh, kh, w, &backward)) * (kh - w * w * mh).abs();
        if y < best {
            best = y;
            at = w;
        }
    }
    eprintln!(
        "damped antiresonance at {:.5} × N_bΩ, transmissibility {best:.3e}",
        at / w0
    );
    assert!((at / w0 - 1.0).abs() < 1e-3);
    assert!(best < 0.05);
}

// --- the independent rotating-frame computation ------------------------------------------------

/// Coleman columns for N blades: [1, cos ψ_k, sin ψ_k, cos 2ψ_k, …, (−1)^k], with ψ-derivatives.
fn coleman(nb: usize, psi: f64) -> [Mat<f64>; 3] {
    let mut cols: Vec<(usize, bool)> = vec![(0, true)];
    for n in 1..=(nb - 1) / 2 {
        cols.push((n, true));
        cols.push((n, false));
    }
    let alt = nb.is_multiple_of(2);
    let f = |d: usize| {
        Mat::from_fn(nb, nb, |k, j| {
            let pk = psi + 2.0 * PI * k as f64 / nb as f64;
            if alt && j == nb - 1 {
                return if d == 0 {
                    if k.is_multiple_of(2) { 1.0 } else { -1.0 }
                } else {
                    0.0
                };
            }
            let (n, cos) = cols[j];
            let nf = n as f64;
            let (s, c) = (nf * pk).sin_cos();
            match (d, cos) {
                (0, true) => c,
                (0, false) => s,
                (1, true) => -nf * s,
                (1, false) => nf * c,
                (_, true) => -nf * nf * c,
                (_, false) => -nf * nf * s,
            }
        })
    };
    [f(0), f(1), f(2)]
}

/// Rotating-frame equations of N in-plane pendulums on a hub translating in x, y, written from
/// Newton's law for each bob (position h + R e_r + L(e_r − φ e_t) to first order):
/// pendulum k: `mL² φ̈ + c φ̇ + m R L Ω² φ − m L e_t·ḧ = 0`;
/// hub: `f_A = Σ m d²/dt²(h − L φ_k e_t) = N m ḧ + m L Σ(−φ̈ e_t + 2Ω φ̇ e_r + Ω² φ e_t)`.
fn rotating_in_plane(n: usize, m: f64, r: f64, l: f64, c: f64, w: f64, psi: f64) -> [Mat<f64>; 3] {
    let dim = 2 + n;
    let mut mm = Mat::<f64>::zeros(dim, dim);
    let mut cc = Mat::<f64>::zeros(dim, dim);
    let mut kk = Mat::<f64>::zeros(dim, dim);
    mm[(0, 0)] = n as f64 * m;
    mm[(1, 1)] = n as f64 * m;
    for k in 0..n {
        let pk = psi + 2.0 * PI * k as f64 / n as f64;
        let (er, et) = ([pk.cos(), pk.sin()], [-pk.sin(), pk.cos()]);
        let q = 2 + k;
        mm[(q, q)] = m * l * l;
        cc[(q, q)] = c;
        kk[(q, q)] = m * r * l * w * w;
        for i in 0..2 {
            mm[(q, i)] = -m * l * et[i];
            mm[(i, q)] = -m * l * et[i];
            cc[(i, q)] = 2.0 * w * m * l * er[i];
            kk[(i, q)] = w * w * m * l * et[i];
        }
    }
    [mm, cc, kk]
}

/// The device's fixed-frame matrices equal the Coleman transform of the rotating-frame equations
/// (premultiplied by Tᵀ), at every azimuth, and the other multiblade coordinates are decoupled.
#[test]
fn device_equals_coleman_transform_of_rotating_pendulums() {
    let (m, r, c) = (2.5, 0.4, 0.3);
    for n in [3usize, 4, 5, 6] {
        let dev = set(
            n,
            PendulumPlane::InPlane,
            4.0,
            c,
            SpinDirection::CounterClockwiseFromAbove,
        );
        let l = dev.config().length_m;
        let re = dev.realization().unwrap();
        for psi in [0.0, 0.8, 2.9] {
            let [mm, cc, kk] = rotating_in_plane(n, m, r, l, c, OMEGA, psi);
            let [t0, t1, t2] = coleman(n, psi);
            let dim = 2 + n;
            let emb = |b: &Mat<f64>, hub: f64| {
                Mat::from_fn(dim, dim, |i, j| {
                    if i < 2 || j < 2 {
                        if i == j { hub } else { 0.0 }
                    } else {
                        b[(i - 2, j - 2)]
                    }
                })
            };
            let t = emb(&t0, 1.0);
            let td = emb(&t1, 0.0) * OMEGA;
            let tdd = emb(&t2, 0.0) * (OMEGA * OMEGA);
            let tt = t.transpose();
            let mb = [
                tt * &mm * &t,
                tt * (&mm * &td * 2.0 + &cc * &t),
                tt * (&mm * &tdd + &cc * &td + &kk * &t),
            ];
            // Device DOFs [x, y, φ_1c, φ_1s] are transformed DOFs [0, 1, 3, 4].
            let pick = [0usize, 1, 3, 4];
            for (which, (full, dev_m)) in mb.iter().zip([&re.m, &re.c, &re.k]).enumerate() {
                let s = (0..dim)
                    .flat_map(|i| (0..dim).map(move |j| (i, j)))
                    .map(|(i, j)| full[(i, j)].abs())
                    .fold(0.0, f64::max);
                for (a, &i) in pick.iter().enumerate() {
                    for (b, &j) in pick.iter().enumerate() {
                        let e = (full[(i, j)] - dev_m[(a, b)]).abs();
                        assert!(
                            e < 1e-12 * s,
                            "N = {n}, ψ = {psi}, matrix {which}, ({a},{b}): {} vs {}",
                            full[(i, j)],
                            dev_m[(a, b)]
                        );
                    }
                }
                // Hub rows and columns of the other coordinates vanish.
                for i in (2..dim).filter(|i| !pick.contains(i)) {
                    for h in 0..2 {
                        assert!(full[(h, i)].abs() < 1e-12 * s && full[(i, h)].abs() < 1e-12 * s);
                    }
                }
            }
        }
        // And the condensed K(ω) is the Schur complement of those matrices.
        for w in [10.0, 90.0, 250.0] {
            let k = dev.dynamic_stiffness(w).unwrap();
            let d = Mat::from_fn(4, 4, |i, j| {
                c64::new(re.k[(i, j)] - w * w * re.m[(i, j)], w * re.c[(i, j)])
            });
            let dii = Mat::from_fn(2, 2, |i, j| d[(2 + i, 2 + j)]);
            let dit = Mat::from_fn(2, 2, |i, j| d[(2 + i, j)]);
            let x = dii.partial_piv_lu().solve(&dit);
            for i in 0..2 {
                for j in 0..2 {
                    let mut s = d[(i, j)];
                    for p in 0..2 {
                        s -= d[(i, 2 + p)] * x[(p, j)];
                    }
                    assert!((s - k[(i, j)]).norm() < 1e-10 * s.norm().max(1.0));
                }
            }
            let y = [c64::new(1e-3, 0.0), c64::new(0.0, 2e-3)];
            let q = dev.internal_motion(w, &y).unwrap();
            for p in 0..2 {
                let e: c64 = -(0..2).map(|j| x[(p, j)] * y[j]).sum::<c64>();
                assert!((q[p] - e).norm() < 1e-10 * e.norm().max(1e-12));
            }
        }
    }
}

#[test]
fn device_contract() {
    let mut dev = set(
        5,
        PendulumPlane::InPlane,
        6.0,
        0.1,
        SpinDirection::ClockwiseFromAbove,
    );
    assert!((dev.added_mass_kg() - 12.5).abs() < 1e-12);
    assert_eq!(dev.role(), Role::Treatment);
    assert_eq!(dev.terminals().len(), 2);
    assert_eq!(
        dev.internal_outputs(),
        vec!["pendulum_1c".to_string(), "pendulum_1s".to_string()]
    );
    assert!(matches!(
        dev.set_parameter("nope", 1.0),
        Err(DeviceError::UnknownParameter { .. })
    ));
    assert!(matches!(
        dev.set_parameter("length_m", -1.0),
        Err(DeviceError::OutOfBounds { .. })
    ));
    dev.set_parameter("bob_mass_kg", 3.0).unwrap();
    assert!((dev.added_mass_kg() - 15.0).abs() < 1e-12);
    // Far above its tuning each bob swings freely about its pivot: it follows the hub only along
    // its arm, so each in-plane direction sees half of the bobs' mass, K → −ω² (N m/2) I.
    let w = 1e5;
    let k = dev.dynamic_stiffness(w).unwrap();
    let half = 0.5 * 15.0 * w * w;
    assert!((k[(0, 0)].re + half).abs() < 1e-3 * half, "{}", k[(0, 0)]);
    assert!((k[(1, 1)].re + half).abs() < 1e-3 * half);
    assert!(k[(0, 1)].norm() < 1e-3 * half);
    let err = HubPendulumSet::new(HubPendulumConfig {
        pendulums: 2,
        ..dev.config().clone()
    })
    .unwrap_err();
    assert!(err.to_string().contains("at least 3"), "{err}");
    // The state-space form reproduces K(ω).
    let ss = dev.realization().unwrap().state_space().unwrap();
    assert_eq!(ss.n_states(), 4);
    for w in [20.0, 157.0, 400.0] {
        let n = ss.n_states();
        let a = Mat::from_fn(n, n, |i, j| {
            c64::new(-ss.a()[(i, j)], if i == j { w } else { 0.0 })
        });
        let b = Mat::from_fn(n, 6, |i, j| c64::new(ss.b()[(i, j)], 0.0));
        let x = a.partial_piv_lu().solve(&b);
        let k = dev.dynamic_stiffness(w).unwrap();
        let jw = c64::new(0.0, w);
        for i in 0..2 {
            for j in 0..2 {
                let g = |col: usize| {
                    let mut s = c64::new(ss.d()[(i, col)], 0.0);
                    for l in 0..n {
                        s += ss.c()[(i, l)] * x[(l, col)];
                    }
                    s
                };
                let kss = g(j) + g(2 + j) * jw + g(4 + j) * jw * jw;
                assert!(
                    (kss - k[(i, j)]).norm() < 1e-8 * k[(0, 0)].norm(),
                    "ω = {w}: {kss} vs {}",
                    k[(i, j)]
                );
            }
        }
    }
}
