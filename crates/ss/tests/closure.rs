//! The loop-closure kernel against closed forms, identities and an independent dense solve.

use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, c64};
use rotorvib_ss::{
    ClosureScratch, ILL_POSED_RCOND, LoopBlocks, LoopCache, Quantity, SsError, displacement_like,
    to_displacement_like,
};

const MOTIONS: [Quantity; 6] = [
    Quantity::Displacement,
    Quantity::Velocity,
    Quantity::Acceleration,
    Quantity::Rotation,
    Quantity::AngularVelocity,
    Quantity::AngularAcceleration,
];

/// Derivative order of a motion quantity (0 displacement/rotation, 1 velocity, 2 acceleration).
fn order(q: Quantity) -> i32 {
    match q {
        Quantity::Displacement | Quantity::Rotation => 0,
        Quantity::Velocity | Quantity::AngularVelocity => 1,
        _ => 2,
    }
}

fn one_by_one(v: c64) -> Mat<c64> {
    Mat::from_fn(1, 1, |_, _| v)
}

/// A single mass (or inertia) m on a spring k₀ with damper c, load w and device force u on it,
/// z its displacement (rotation) and y its motion measured as `q`:
/// `G_d = 1/(k₀ − mω² + jωc)`, the terminal row `(jω)^order(q) G_d`.
fn single_mass(q: Quantity, omega: f64) -> LoopBlocks {
    let (m, k0, c) = (2.0, 800.0, 3.0);
    let gd = c64::new(1.0, 0.0) / c64::new(k0 - m * omega * omega, omega * c);
    let gy = gd * c64::new(0.0, omega).powi(order(q));
    LoopBlocks {
        gzw: one_by_one(gd),
        gzu: one_by_one(gd),
        gyw: one_by_one(gy),
        gyu: one_by_one(gy),
    }
}

#[test]
fn a_spring_on_a_single_mass_closes_to_the_stiffer_oscillator_for_every_terminal_quantity() {
    let (m, k0, c, k) = (2.0, 800.0, 3.0, 250.0);
    for &q in &MOTIONS {
        for omega in [3.0, 20.0, 41.0] {
            let blocks = single_mass(q, omega);
            let w = one_by_one(c64::new(1.5, -0.5));
            let cache = LoopCache::new(&blocks, &[q], w.as_ref(), omega).unwrap();
            let mut s = ClosureScratch::for_cache(&cache);
            let mut closing = cache.begin(&mut s);
            closing
                .add_device(one_by_one(c64::new(k, 0.0)).as_ref(), &[0], &[0])
                .unwrap();
            let out = closing.finish().unwrap();
            // m ẍ + c ẋ + (k₀ + k) x = w.
            let expected = c64::new(1.5, -0.5) / c64::new(k0 + k - m * omega * omega, omega * c);
            let tol = 1e-13 * expected.norm();
            assert!((out.z(0)[0] - expected).norm() < tol, "{q:?} at {omega}: z");
            // y is reported in displacement (rotation) whatever the channel measures.
            assert!((out.y(0)[0] - expected).norm() < tol, "{q:?} at {omega}: y");
        }
    }
}

#[test]
fn terminal_conversion_follows_the_jomega_factors() {
    let omega = 7.5;
    let jw = c64::new(0.0, omega);
    for &q in &MOTIONS {
        let f = to_displacement_like(q, omega).unwrap();
        let expected = c64::new(1.0, 0.0) / jw.powi(order(q));
        assert!((f - expected).norm() < 1e-15 * expected.norm(), "{q:?}");
        // Round trip through the displacement-like quantity is the identity.
        let back = displacement_like(q)
            .unwrap()
            .conversion_factor(q, omega)
            .unwrap();
        assert!((f * back - c64::new(1.0, 0.0)).norm() < 1e-15, "{q:?}");
    }
    // acceleration → velocity → displacement equals acceleration → displacement.
    for (a, v, d) in [
        (
            Quantity::Acceleration,
            Quantity::Velocity,
            Quantity::Displacement,
        ),
        (
            Quantity::AngularAcceleration,
            Quantity::AngularVelocity,
            Quantity::Rotation,
        ),
    ] {
        let two_steps =
            a.conversion_factor(v, omega).unwrap() * v.conversion_factor(d, omega).unwrap();
        let direct = to_displacement_like(a, omega).unwrap();
        assert!((two_steps - direct).norm() < 1e-15 * direct.norm());
        assert!((direct - c64::new(-1.0 / (omega * omega), 0.0)).norm() < 1e-18);
    }
    // Families do not mix, loads are not motions, and integration at ω = 0 is a pole.
    assert_eq!(
        displacement_like(Quantity::AngularVelocity).unwrap(),
        Quantity::Rotation
    );
    assert!(matches!(
        to_displacement_like(Quantity::Force, omega),
        Err(SsError::QuantityMismatch { .. })
    ));
    assert!(matches!(
        to_displacement_like(Quantity::Velocity, 0.0),
        Err(SsError::PoleOnAxis { .. })
    ));
    assert_eq!(
        to_displacement_like(Quantity::Rotation, 0.0).unwrap(),
        c64::new(1.0, 0.0)
    );
}

fn blocks(nz: usize, nw: usize, ny: usize, nu: usize, seed: f64) -> LoopBlocks {
    let f = |r: usize, c: usize, s: f64| {
        Mat::from_fn(r, c, move |i, j| {
            let t = s + (i * 13 + j * 7) as f64;
            c64::new((0.31 * t).sin(), (0.17 * t).cos() * 0.5)
        })
    };
    LoopBlocks {
        gzw: f(nz, nw, seed),
        gzu: f(nz, nu, seed + 1.0),
        gyw: f(ny, nw, seed + 2.0),
        gyu: f(ny, nu, seed + 3.0),
    }
}

#[test]
fn a_zero_device_and_no_device_give_the_open_loop() {
    let b = blocks(4, 3, 3, 3, 0.5);
    let loads = Mat::from_fn(3, 2, |i, j| c64::new(i as f64 + 1.0, j as f64));
    let cache = LoopCache::from_displacement_blocks(&b, loads.as_ref(), 10.0).unwrap();
    let mut s = ClosureScratch::for_cache(&cache);
    let open: Vec<c64> = (0..2).flat_map(|c| cache.open_z(c).to_vec()).collect();
    let none = cache.begin(&mut s).finish().unwrap().z_all().to_vec();
    let mut closing = cache.begin(&mut s);
    closing
        .add_device(Mat::<c64>::zeros(3, 3).as_ref(), &[0, 1, 2], &[0, 1, 2])
        .unwrap();
    let zero = closing.finish().unwrap().z_all().to_vec();
    for c in 0..2 {
        for i in 0..4 {
            let g: c64 = (0..3).map(|l| b.gzw[(i, l)] * loads[(l, c)]).sum();
            assert!((open[c * 4 + i] - g).norm() < 1e-14);
        }
    }
    assert_eq!(none, open);
    for (a, o) in zero.iter().zip(&open) {
        assert!((a - o).norm() < 1e-14);
    }
}

#[test]
fn scattered_devices_match_an_independent_dense_closure() {
    let (nz, nw, ny, nu) = (5, 2, 4, 4);
    let b = blocks(nz, nw, ny, nu, 2.0);
    let loads = Mat::from_fn(nw, 1, |i, _| c64::new(1.0, i as f64));
    // Two 2-terminal devices sharing terminal channel 1 and force channel 1.
    let k1 = Mat::from_fn(2, 2, |i, j| c64::new(if i == j { 0.9 } else { -0.4 }, 0.05));
    let k2 = Mat::from_fn(2, 2, |i, j| c64::new(0.3 + 0.1 * (i + j) as f64, -0.02));
    let (t1, t2) = ([0usize, 1], [1usize, 3]);
    let mut k = Mat::<c64>::zeros(nu, ny);
    for (kd, t) in [(&k1, &t1), (&k2, &t2)] {
        for a in 0..2 {
            for c in 0..2 {
                k[(t[a], t[c])] += kd[(a, c)];
            }
        }
    }
    let cache = LoopCache::from_displacement_blocks(&b, loads.as_ref(), 3.0).unwrap();
    let mut s = ClosureScratch::for_cache(&cache);
    let mut closing = cache.begin(&mut s);
    closing.add_device(k1.as_ref(), &t1, &t1).unwrap();
    closing.add_device(k2.as_ref(), &t2, &t2).unwrap();
    let out = closing.finish().unwrap();
    // Dense: (I + G_yu K) y = G_yw w with faer's LU, z = G_zw w − G_zu K y.
    let lhs = Mat::<c64>::identity(ny, ny) + &b.gyu * &k;
    let rhs = &b.gyw * &loads;
    let y = lhs.as_ref().partial_piv_lu().inverse() * &rhs;
    let z = &b.gzw * &loads - &b.gzu * (&k * &y);
    for i in 0..ny {
        assert!((out.y(0)[i] - y[(i, 0)]).norm() < 1e-12, "y[{i}]");
    }
    for i in 0..nz {
        assert!((out.z(0)[i] - z[(i, 0)]).norm() < 1e-12, "z[{i}]");
    }
    // The dense convenience API closes through the same kernel.
    let r = b
        .close(k.as_ref(), &[loads[(0, 0)], loads[(1, 0)]], 3.0)
        .unwrap();
    for i in 0..nz {
        assert!((r.z[i] - z[(i, 0)]).norm() < 1e-12);
    }
    assert!(out.rcond() > ILL_POSED_RCOND && out.rcond() <= 1.0);
}

#[test]
fn a_single_channel_loop_that_cancels_is_refused() {
    let omega = 12.0;
    let g = c64::new(0.25, 0.0);
    let b = LoopBlocks {
        gzw: one_by_one(g),
        gzu: one_by_one(g),
        gyw: one_by_one(g),
        gyu: one_by_one(g),
    };
    let w = one_by_one(c64::new(1.0, 0.0));
    let cache = LoopCache::from_displacement_blocks(&b, w.as_ref(), omega).unwrap();
    let mut s = ClosureScratch::for_cache(&cache);
    // G_yu K = −1 up to one rounding: I + G_yu K cancels although its own condition is 1.
    let cancel = c64::new(-4.0 * (1.0 + f64::EPSILON), 0.0);
    let mut closing = cache.begin(&mut s);
    closing
        .add_device(one_by_one(cancel).as_ref(), &[0], &[0])
        .unwrap();
    match closing.finish() {
        Err(SsError::IllPosedLoop { omega_rad_s, rcond }) => {
            assert_eq!(omega_rad_s, omega);
            assert!(rcond < ILL_POSED_RCOND, "rcond {rcond}");
        }
        other => panic!("expected an ill-posed loop, got {other:?}"),
    }
    assert!(matches!(
        b.close(one_by_one(cancel).as_ref(), &[c64::new(1.0, 0.0)], omega),
        Err(SsError::IllPosedLoop { .. })
    ));
    // A near-cancellation of 1e-6 is a valid (resonant) loop with rcond ≈ 1e-6 / 1.
    let mut closing = cache.begin(&mut s);
    closing
        .add_device(
            one_by_one(c64::new(-4.0 * (1.0 - 1e-6), 0.0)).as_ref(),
            &[0],
            &[0],
        )
        .unwrap();
    let out = closing.finish().unwrap();
    assert!((out.rcond() - 1e-6).abs() < 1e-12, "rcond {}", out.rcond());
    // z = g − g k g/(1 + g k) = g/(1 + gk) = 0.25/1e-6.
    assert!((out.z(0)[0] - c64::new(0.25e6, 0.0)).norm() < 1e-3);
}

#[test]
fn a_multichannel_loop_that_cancels_in_one_direction_is_refused() {
    // G_yu K = diag(−1, 0.5) rotated: singular in one direction, well scaled otherwise.
    let b = blocks(2, 2, 2, 2, 0.0);
    let mut b = b;
    b.gyu = Mat::from_fn(2, 2, |i, j| c64::new(if i == j { 1.0 } else { 0.0 }, 0.0));
    let (cs, sn) = (0.6_f64, 0.8_f64);
    let r = Mat::from_fn(2, 2, |i, j| c64::new([[cs, -sn], [sn, cs]][i][j], 0.0));
    let d = Mat::from_fn(2, 2, |i, j| c64::new([[-1.0, 0.0], [0.0, 0.5]][i][j], 0.0));
    let k = &r * &d * r.transpose();
    let w = Mat::from_fn(2, 1, |_, _| c64::new(1.0, 0.0));
    let cache = LoopCache::from_displacement_blocks(&b, w.as_ref(), 1.0).unwrap();
    let mut s = ClosureScratch::for_cache(&cache);
    let mut closing = cache.begin(&mut s);
    closing.add_device(k.as_ref(), &[0, 1], &[0, 1]).unwrap();
    assert!(matches!(
        closing.finish(),
        Err(SsError::IllPosedLoop { .. })
    ));
}

#[test]
fn shape_errors_are_reported_not_panicked() {
    let b = blocks(2, 2, 2, 2, 1.0);
    let w = Mat::from_fn(3, 1, |_, _| c64::new(1.0, 0.0));
    assert!(matches!(
        LoopCache::from_displacement_blocks(&b, w.as_ref(), 1.0),
        Err(SsError::Incompatible { .. })
    ));
    let w = Mat::from_fn(2, 1, |_, _| c64::new(1.0, 0.0));
    assert!(matches!(
        LoopCache::new(&b, &[Quantity::Displacement], w.as_ref(), 1.0),
        Err(SsError::Incompatible { .. })
    ));
    assert!(matches!(
        LoopCache::new(&b, &[Quantity::Force, Quantity::Velocity], w.as_ref(), 1.0),
        Err(SsError::QuantityMismatch { .. })
    ));
    let cache = LoopCache::from_displacement_blocks(&b, w.as_ref(), 1.0).unwrap();
    let mut s = ClosureScratch::default();
    let mut closing = cache.begin(&mut s);
    let k = Mat::<c64>::zeros(1, 1);
    assert!(closing.add_device(k.as_ref(), &[2], &[0]).is_err());
    assert!(closing.add_device(k.as_ref(), &[0, 1], &[0]).is_err());
}
