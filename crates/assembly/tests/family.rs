//! Plant families: exactness at grid points, measured convergence orders against an analytic
//! parameter dependence, the moving-mode and basis checks, and the outside-grid behaviour.

use faer::{Mat, c64};
use rotorvib_assembly::family::*;
use rotorvib_ss::{Channel, FrequencyResponse, FrfOptions, FrfPath, Quantity, StateSpace};

fn opts() -> FamilyOptions {
    FamilyOptions {
        frf: FrfOptions::auto(),
        light_damping_max: 0.2,
        min_basis_cosine: 0.9,
    }
}

const LIN: EvalOptions = EvalOptions {
    method: Interpolation::Linear,
    outside: OutsideGrid::Clamp,
};
const CUB: EvalOptions = EvalOptions {
    method: Interpolation::Cubic,
    outside: OutsideGrid::Clamp,
};

/// Two masses in physical coordinates, states [x1, x2, v1, v2]: m1 = 1 kg, m2 = 0.5 kg, ground
/// spring k1(p) = 100 e^{0.3p} N/m, coupling spring k2(p) = 50 (1 + 0.2 sin p) N/m, dampers
/// 0.5 and 0.3 N s/m. Force on mass 1; outputs x1, x2.
fn two_mass(p: f64) -> StateSpace {
    let (m1, m2) = (1.0, 0.5);
    let k1 = 100.0 * (0.3 * p).exp();
    let k2 = 50.0 * (1.0 + 0.2 * p.sin());
    let (c1, c2) = (0.5, 0.3);
    let k = [[k1 + k2, -k2], [-k2, k2]];
    let c = [[c1 + c2, -c2], [-c2, c2]];
    let m = [m1, m2];
    let mut a = Mat::<f64>::zeros(4, 4);
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    for i in 0..2 {
        for j in 0..2 {
            a[(2 + i, j)] = -k[i][j] / m[i];
            a[(2 + i, 2 + j)] = -c[i][j] / m[i];
        }
    }
    let mut b = Mat::<f64>::zeros(4, 1);
    b[(2, 0)] = 1.0 / m1;
    let cm = Mat::<f64>::from_fn(2, 4, |i, j| f64::from(i == j));
    StateSpace::new(
        a,
        b,
        cm,
        Mat::zeros(2, 1),
        vec![Channel::new("f1", Quantity::Force)],
        vec![
            Channel::new("x1", Quantity::Displacement),
            Channel::new("x2", Quantity::Displacement),
        ],
    )
    .unwrap()
}

fn family_of(f: impl Fn(f64) -> StateSpace, grid: &[f64]) -> PlantFamily {
    PlantFamily::new(
        "speed_m_s",
        grid.to_vec(),
        grid.iter().map(|&p| f(p)).collect(),
        &opts(),
    )
    .unwrap()
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

fn frf1(sys: &StateSpace, w: f64) -> Mat<c64> {
    FrequencyResponse::prepare(sys, &FrfOptions::forced(FrfPath::DenseLu))
        .unwrap()
        .eval(w)
        .unwrap()
}

#[test]
fn a_grid_point_returns_its_plant_exactly() {
    let grid = [0.0, 0.4, 0.9, 1.5, 2.0];
    let fam = family_of(two_mass, &grid);
    for (k, &g) in grid.iter().enumerate() {
        for eval in [LIN, CUB] {
            let s = fam.state_space(g, &eval).unwrap();
            assert!(s.warnings.is_empty(), "{:?}", s.warnings);
            let want = &fam.plants()[k];
            for (x, y) in [
                (s.value.a(), want.a()),
                (s.value.b(), want.b()),
                (s.value.c(), want.c()),
                (s.value.d(), want.d()),
            ] {
                assert_eq!(x, y);
            }
            let g_int = fam.frequency_response(g, &[2.0, 7.5], &eval).unwrap();
            let prep = FrequencyResponse::prepare(want, &FrfOptions::auto()).unwrap();
            for (f, w) in [2.0, 7.5].into_iter().enumerate() {
                assert_eq!(g_int.value[f], prep.eval(w).unwrap());
            }
        }
    }
}

/// Largest entry error of A and of G(j3) over 40 points between grid points.
fn errors(n: usize, eval: &EvalOptions) -> (f64, f64) {
    let grid = linspace(0.0, 2.0, n);
    let fam = family_of(two_mass, &grid);
    let (mut ea, mut eg) = (0.0f64, 0.0f64);
    for j in 0..40 {
        let p = 0.013 + 1.97 * j as f64 / 39.0;
        let exact = two_mass(p);
        let s = fam.state_space(p, eval).unwrap().value;
        for r in 0..4 {
            for c in 0..4 {
                ea = ea.max((s.a()[(r, c)] - exact.a()[(r, c)]).abs());
            }
        }
        let gi = &fam.frequency_response(p, &[3.0], eval).unwrap().value[0];
        let ge = frf1(&exact, 3.0);
        for r in 0..2 {
            eg = eg.max((gi[(r, 0)] - ge[(r, 0)]).norm() / ge[(r, 0)].norm());
        }
    }
    (ea, eg)
}

#[test]
fn interpolation_converges_at_the_expected_orders() {
    for (eval, name, lo, hi) in [(LIN, "linear", 1.8, 2.2), (CUB, "cubic", 3.5, 4.6)] {
        let ns = [5, 9, 17, 33];
        let e: Vec<(f64, f64)> = ns.iter().map(|&n| errors(n, &eval)).collect();
        let ord = |a: f64, b: f64| (a / b).log2();
        let oa: Vec<f64> = e.windows(2).map(|w| ord(w[0].0, w[1].0)).collect();
        let og: Vec<f64> = e.windows(2).map(|w| ord(w[0].1, w[1].1)).collect();
        let es: Vec<String> = e
            .iter()
            .map(|(a, g)| format!("({a:.3e}, {g:.3e})"))
            .collect();
        println!("{name}: errors (A, G) {es:?}; observed orders A {oa:.3?}, G {og:.3?}");
        for o in oa[1..].iter().chain(&og[1..]) {
            assert!(*o > lo && *o < hi, "{name}: order {o} outside ({lo}, {hi})");
        }
    }
}

/// A lightly damped oscillator whose frequency grows with p: ω = 10 (1 + p) rad/s, ζ = 0.01.
fn moving(p: f64) -> StateSpace {
    let w = 10.0 * (1.0 + p);
    let mut a = Mat::<f64>::zeros(2, 2);
    a[(0, 1)] = 1.0;
    a[(1, 0)] = -w * w;
    a[(1, 1)] = -2.0 * 0.01 * w;
    let mut b = Mat::<f64>::zeros(2, 1);
    b[(1, 0)] = 1.0;
    let mut c = Mat::<f64>::zeros(1, 2);
    c[(0, 0)] = 1.0;
    StateSpace::new(
        a,
        b,
        c,
        Mat::zeros(1, 1),
        vec![Channel::new("f", Quantity::Force)],
        vec![Channel::new("x", Quantity::Displacement)],
    )
    .unwrap()
}

#[test]
fn moving_mode_warning_triggers_only_beyond_the_half_power_bandwidth() {
    // Δp = 0.05 moves ω by 0.5 rad/s; the bandwidth 2ζω is about 0.2 rad/s: warn.
    let coarse = family_of(moving, &[0.0, 0.05, 0.1]);
    let r = coarse.frequency_response(0.025, &[10.2], &LIN).unwrap();
    let w: Vec<_> = r
        .warnings
        .iter()
        .filter(|w| matches!(w, FamilyWarning::ModeMovesTooFar { .. }))
        .collect();
    assert_eq!(w.len(), 1, "{:?}", r.warnings);
    if let FamilyWarning::ModeMovesTooFar {
        shift_rad_s,
        bandwidth_rad_s,
        ..
    } = w[0]
    {
        println!("coarse grid: shift {shift_rad_s:.4} rad/s, bandwidth {bandwidth_rad_s:.4} rad/s");
        assert!((shift_rad_s - 0.5).abs() < 1e-9);
        assert!((bandwidth_rad_s - 0.2).abs() < 1e-9);
    }
    println!("{}", w[0]);
    assert_eq!(coarse.mode_warnings().len(), 2);
    // Δp = 0.01 moves it by 0.1 rad/s < 0.2 rad/s: no warning anywhere.
    let fine = family_of(moving, &linspace(0.0, 0.1, 11));
    assert!(
        fine.mode_warnings().is_empty(),
        "{:?}",
        fine.mode_warnings()
    );
    let r = fine.frequency_response(0.025, &[10.2], &CUB).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
}

/// Two modes in modal coordinates (η_i, η̇_i) with smooth ω_i(p), mode shapes b_i(p), c_i(p);
/// `flip` reverses the sign of mode 2's shape (same transfer function).
fn modal(p: f64, flip: bool) -> StateSpace {
    let modes = [(12.0 + 2.0 * p, 0.02), (30.0 + p, 0.03)];
    let mut a = Mat::<f64>::zeros(4, 4);
    let mut b = Mat::<f64>::zeros(4, 2);
    let mut c = Mat::<f64>::zeros(2, 4);
    for (k, &(w, z)) in modes.iter().enumerate() {
        let s = if flip && k == 1 { -1.0 } else { 1.0 };
        a[(2 * k, 2 * k + 1)] = 1.0;
        a[(2 * k + 1, 2 * k)] = -w * w;
        a[(2 * k + 1, 2 * k + 1)] = -2.0 * z * w;
        b[(2 * k + 1, 0)] = s * (1.0 + 0.1 * p + k as f64);
        b[(2 * k + 1, 1)] = s * (0.5 - 0.2 * k as f64 * p);
        c[(0, 2 * k)] = s * (0.8 + 0.05 * p);
        c[(1, 2 * k)] = s * (k as f64 - 0.3 + 0.1 * p);
    }
    StateSpace::new(
        a,
        b,
        c,
        Mat::zeros(2, 2),
        Channel::numbered("f", 2, Quantity::Force),
        Channel::numbered("x", 2, Quantity::Displacement),
    )
    .unwrap()
}

#[test]
fn a_flipped_mode_shape_fails_the_basis_check_but_not_the_response() {
    let grid = [0.0, 0.5, 1.0, 1.5];
    let good = family_of(|p| modal(p, false), &grid);
    assert!(
        good.basis_warnings().is_empty(),
        "{:?}",
        good.basis_warnings()
    );
    // The plant at p = 1 has mode 2's shape with the opposite sign.
    let plants: Vec<StateSpace> = grid.iter().map(|&p| modal(p, p == 1.0)).collect();
    let bad = PlantFamily::new("speed_m_s", grid.to_vec(), plants, &opts()).unwrap();
    let bw = bad.basis_warnings();
    assert_eq!(bw.len(), 2, "{bw:?}");
    for w in &bw {
        let FamilyWarning::InconsistentBasis {
            cosine,
            mode_freq_hz,
            ..
        } = w
        else {
            panic!("{w:?}")
        };
        println!("{w}");
        assert!(*cosine < -0.99, "{cosine}");
        assert!((mode_freq_hz * 2.0 * std::f64::consts::PI - 31.0).abs() < 1.0);
    }
    let s = bad.state_space(0.75, &LIN).unwrap();
    assert!(
        s.warnings
            .iter()
            .any(|w| matches!(w, FamilyWarning::InconsistentBasis { .. }))
    );
    assert!(bad.state_space(0.25, &LIN).unwrap().warnings.is_empty());
    // The frequency responses are basis-free: both families interpolate to the same G.
    let ws = [5.0, 20.0, 40.0];
    for p in [0.3, 0.75, 1.2] {
        let gg = good.frequency_response(p, &ws, &CUB).unwrap().value;
        let gb = bad.frequency_response(p, &ws, &CUB).unwrap().value;
        for f in 0..3 {
            for i in 0..2 {
                for j in 0..2 {
                    let e = (gg[f][(i, j)] - gb[f][(i, j)]).norm();
                    assert!(e < 1e-12 * gg[f][(i, j)].norm().max(1e-6), "{e}");
                }
            }
        }
    }
}

#[test]
fn outside_the_grid_is_clamped_or_extrapolated_with_a_warning() {
    let grid = [0.0, 0.5, 1.0];
    let fam = family_of(two_mass, &grid);
    let c = fam.state_space(1.2, &LIN).unwrap();
    assert!(matches!(
        c.warnings[..],
        [FamilyWarning::OutsideGrid {
            behaviour: OutsideGrid::Clamp,
            ..
        }]
    ));
    assert_eq!(c.value.a(), fam.plants()[2].a());
    let ext = EvalOptions {
        method: Interpolation::Linear,
        outside: OutsideGrid::Extrapolate,
    };
    let e = fam.state_space(1.2, &ext).unwrap();
    assert_eq!(e.warnings.len(), 1);
    // Linear continuation of the last interval: A(1.2) = A₂ + 0.4 (A₂ − A₁).
    let (a1, a2) = (fam.plants()[1].a(), fam.plants()[2].a());
    for i in 0..4 {
        for j in 0..4 {
            let want = a2[(i, j)] + 0.4 * (a2[(i, j)] - a1[(i, j)]);
            assert!((e.value.a()[(i, j)] - want).abs() < 1e-12 * want.abs().max(1.0));
        }
    }
    assert!(fam.state_space(f64::NAN, &LIN).is_err());
}

#[test]
fn a_plant_with_different_channels_is_an_error_naming_the_grid_point() {
    let grid = vec![0.0, 0.5, 1.0];
    let mut plants: Vec<StateSpace> = grid.iter().map(|&p| two_mass(p)).collect();
    let (a, b, c, d, i, mut o) = plants[2].clone().into_parts();
    o[1] = Channel::new("x2", Quantity::Velocity);
    plants[2] = StateSpace::new(a, b, c, d, i, o).unwrap();
    let err = PlantFamily::new("rotor_speed_rad_s", grid.clone(), plants, &opts()).unwrap_err();
    let msg = err.to_string();
    println!("{msg}");
    assert!(matches!(err, FamilyError::Mismatch { index: 2, .. }));
    assert!(msg.contains("rotor_speed_rad_s = 1") && msg.contains("output 2"));
    let err = PlantFamily::new(
        "p",
        vec![0.0, 0.0],
        vec![two_mass(0.0), two_mass(0.0)],
        &opts(),
    )
    .unwrap_err();
    assert!(matches!(err, FamilyError::BadGrid { .. }));
}

/// `modal` with a rigid-body mode (a Jordan block at 0) in front.
fn with_rigid(p: f64, flip: bool) -> StateSpace {
    let base = modal(p, flip);
    let (a0, b0, c0, d, i, o) = base.into_parts();
    let n = a0.nrows() + 2;
    let a = Mat::<f64>::from_fn(n, n, |r, c| match (r, c) {
        (0, 1) => 1.0,
        (r, c) if r >= 2 && c >= 2 => a0[(r - 2, c - 2)],
        _ => 0.0,
    });
    let b = Mat::<f64>::from_fn(n, 2, |r, j| match r {
        1 => 0.3 + 0.1 * j as f64,
        0 => 0.0,
        _ => b0[(r - 2, j)],
    });
    let c = Mat::<f64>::from_fn(2, n, |r, k| match k {
        0 => 0.7 - 0.2 * r as f64,
        1 => 0.0,
        _ => c0[(r, k - 2)],
    });
    StateSpace::new(a, b, c, d, i, o).unwrap()
}

#[test]
fn the_basis_check_still_works_with_a_rigid_body_jordan_block() {
    let grid = [0.0, 0.5, 1.0];
    let good = family_of(|p| with_rigid(p, false), &grid);
    assert!(
        good.basis_warnings().is_empty(),
        "{:?}",
        good.basis_warnings()
    );
    let plants: Vec<StateSpace> = grid.iter().map(|&p| with_rigid(p, p == 0.5)).collect();
    let bad = PlantFamily::new("speed_m_s", grid.to_vec(), plants, &opts()).unwrap();
    let bw = bad.basis_warnings();
    assert_eq!(bw.len(), 2, "{bw:?}");
    assert!(
        bw.iter().all(
            |w| matches!(w, FamilyWarning::InconsistentBasis { cosine, .. } if *cosine < -0.99)
        )
    );
}
