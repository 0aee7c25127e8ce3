//! Numerical edge cases of the frequency response with a defined behaviour (issue 9):
//!
//! - an undamped plant swept through its own natural frequency: `PoleOnAxis` naming ω and the
//!   pole, on every kernel; a hair off the pole, the exact (finite, huge) value;
//! - a rigid-body mode at ω = 0: `PoleOnAxis` at 0 even though the computed eigenvalues of the
//!   Jordan block are ±√(ε‖A‖), and the exact −1/(ω²m) just above 0;
//! - a defective A (a Jordan block away from 0): the automatic choice leaves the eigen path and
//!   says why, and the result is the closed form to rounding;
//! - an ill-conditioned eigenbasis: the automatic kernel is not the eigen one and matches the
//!   dense LU reference, while the forced eigen kernel loses digits in proportion to κ(T);
//! - an ill-posed loop at one frequency: `IllPosedLoop` naming the frequency.

use faer::{Mat, c64, mat};
use rotorvib_ss::interconnect::LoopBlocks;
use rotorvib_ss::synth::free_chain;
use rotorvib_ss::{
    Channel, FrequencyResponse, FrfOptions, FrfPath, Parallelism, Quantity, SsError, StateSpace,
};

fn sdof(a: Mat<f64>, b: Mat<f64>, c: Mat<f64>) -> StateSpace {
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

const KERNELS: [FrfPath; 4] = [
    FrfPath::Eigen,
    FrfPath::BlockDiagonal,
    FrfPath::Hessenberg,
    FrfPath::DenseLu,
];

/// m = 2 kg, k = 50 N/m, no damping: ω_n = 5 rad/s. In modal form and hidden behind a
/// similarity transform (dense A).
fn undamped() -> (StateSpace, StateSpace) {
    let modal = sdof(
        mat![[0.0, 1.0], [-25.0, 0.0]],
        mat![[0.0], [0.5]],
        mat![[1.0, 0.0]],
    );
    // x = T z with T = [[1, 2], [0.5, 3]]: A' = T⁻¹AT, B' = T⁻¹B, C' = CT.
    let t = mat![[1.0, 2.0], [0.5, 3.0]];
    let det = 1.0 * 3.0 - 2.0 * 0.5;
    let ti = mat![[3.0 / det, -2.0 / det], [-0.5 / det, 1.0 / det]];
    let a = &ti * &(modal.a() * &t);
    let dense = sdof(a, &ti * modal.b(), modal.c() * &t);
    (modal, dense)
}

#[test]
fn undamped_plant_swept_through_its_natural_frequency_names_omega_and_the_pole() {
    let (modal, dense) = undamped();
    let wn = 5.0;
    let exact = |w: f64| 1.0 / (50.0 - 2.0 * w * w);
    let mut cases = vec![(
        "modal",
        FrequencyResponse::prepare(&modal, &FrfOptions::auto()).unwrap(),
    )];
    assert_eq!(cases[0].1.path(), FrfPath::Modal);
    for k in KERNELS {
        match FrequencyResponse::prepare(&dense, &FrfOptions::forced(k)) {
            Ok(f) => cases.push((k.name(), f)),
            // Two simple, well-separated poles: there is nothing to cluster, and the
            // block-diagonal kernel says so instead of pretending.
            Err(SsError::Incompatible { reason }) if k == FrfPath::BlockDiagonal => {
                assert!(reason.contains("ill-conditioned"), "{reason}");
            }
            Err(e) => panic!("{k:?}: {e}"),
        }
    }
    assert_eq!(cases.len(), 4);
    for (name, frf) in &cases {
        match frf.eval(wn) {
            Err(SsError::PoleOnAxis { omega_rad_s, pole }) => {
                assert_eq!(omega_rad_s, wn, "{name}");
                assert!((pole.im.abs() - wn).abs() < 1e-12 * wn, "{name}: {pole}");
                assert!(pole.re.abs() < 1e-12 * wn, "{name}: {pole}");
                let msg = frf.eval(wn).unwrap_err().to_string();
                assert!(
                    msg.contains("5 rad/s") && msg.contains("pole"),
                    "{name}: {msg}"
                );
            }
            other => panic!("{name}: expected PoleOnAxis, got {other:?}"),
        }
        // A sweep through ω_n fails as a whole, naming the same frequency.
        let grid: Vec<f64> = (0..=20).map(|i| 0.5 * f64::from(i)).collect();
        assert!(grid.contains(&wn));
        match frf.sweep(&grid, Parallelism::Sequential) {
            Err(SsError::PoleOnAxis { omega_rad_s, .. }) => assert_eq!(omega_rad_s, wn),
            other => panic!("{name}: expected PoleOnAxis from the sweep, got {other:?}"),
        }
        // 1e-8 relative off the pole (100× the tolerance) the response exists and is exact
        // to the conditioning of the problem: |G| ≈ 1/(4·m·ω_n²·1e-8) ≈ 1.25e5 m/N.
        let w = wn * (1.0 + 1e-8);
        let g = frf.eval(w).unwrap()[(0, 0)];
        let rel = (g - c64::new(exact(w), 0.0)).norm() / exact(w).abs();
        // The problem's condition number there is about 1/(2·1e-8): ε·5e7 ≈ 1e-8, times the
        // similarity transform's condition for the dense kernels.
        assert!(rel < 1e-6, "{name}: relative error {rel:e}");
        assert!(g.re < -1e5, "{name}: {g}");
    }
}

#[test]
fn rigid_body_mode_at_zero_frequency_is_a_pole_on_the_axis() {
    // Two free masses of 3 kg joined by 3e4 N/m, light Rayleigh damping: a double eigenvalue at 0
    // (one eigenvector: a Jordan block) and one elastic mode at √(2k/m) = 141.4 rad/s.
    let sys = free_chain(2, 3.0, 3.0e4, 1e-4).unwrap();
    let reference =
        FrequencyResponse::prepare(&sys, &FrfOptions::forced(FrfPath::DenseLu)).unwrap();
    let auto = FrequencyResponse::prepare(&sys, &FrfOptions::auto()).unwrap();
    assert_ne!(
        auto.path(),
        FrfPath::Eigen,
        "the Jordan block makes the eigenvector basis singular"
    );
    assert!(auto.report().fallback_reason.is_some());
    // The computed rigid-body eigenvalues are not exact zeros ...
    let rigid: Vec<c64> = auto
        .poles()
        .iter()
        .filter(|p| p.rigid_body)
        .map(|p| p.value)
        .collect();
    assert_eq!(rigid.len(), 2);
    // ... but ω = 0 is caught on every kernel.
    for k in [
        FrfPath::BlockDiagonal,
        FrfPath::Hessenberg,
        FrfPath::DenseLu,
    ] {
        let frf = FrequencyResponse::prepare(&sys, &FrfOptions::forced(k)).unwrap();
        match frf.eval(0.0) {
            Err(SsError::PoleOnAxis { omega_rad_s, pole }) => {
                assert_eq!(omega_rad_s, 0.0);
                assert!(pole.norm() < 1e-3, "{k:?}: {pole}");
            }
            other => panic!("{k:?}: expected PoleOnAxis at 0, got {other:?}"),
        }
    }
    // Modal closed form: φ₀ = [1, 1]/√(2m) (rigid), φ₁ = [1, −1]/√(2m) at ω₁² = 2k/m with the
    // Rayleigh damping βω₁²: x₁/f₁ = (1/2m)(−1/ω² + h), x₂/f₁ = (1/2m)(−1/ω² − h),
    // h = 1/(ω₁² − ω² + jωβω₁²).
    let (m, k, beta) = (3.0, 3.0e4, 1e-4);
    let w1sq = 2.0 * k / m;
    let exact = |w: f64| {
        let h = c64::new(1.0, 0.0) / c64::new(w1sq - w * w, w * beta * w1sq);
        let r = c64::new(-1.0 / (w * w), 0.0);
        [(r + h) / (2.0 * m), (r - h) / (2.0 * m)]
    };
    // A backward-stable solve of (jωI − A)x = b is exact for A + δA with ‖δA‖ ~ ε‖A‖; near the
    // double pole at 0 that moves the response by ~ε‖A‖/ω² relative, which is the accuracy
    // any kernel can promise there (4e-6 at ω = 1e-3 for ‖A‖ ≈ 2e4).
    let norm_a = sys.a().norm_l2();
    let mut worst_auto = 0.0f64;
    let mut worst_dense = 0.0f64;
    for w in [1e-3, 1e-1, 10.0, 141.0, 1e3] {
        let g = auto.eval(w).unwrap();
        let r = reference.eval(w).unwrap();
        let bound = 1e-10 + 10.0 * f64::EPSILON * norm_a / (w * w);
        for (i, e) in exact(w).into_iter().enumerate() {
            worst_auto = worst_auto.max((g[(i, 0)] - e).norm() / e.norm() / bound);
            worst_dense = worst_dense.max((r[(i, 0)] - e).norm() / e.norm() / bound);
        }
    }
    // Both stay within that bound (the ratios are error / bound).
    assert!(
        worst_auto < 1.0,
        "{:?}: relative error {worst_auto:e} of the bound",
        auto.path()
    );
    assert!(
        worst_dense < 1.0,
        "dense LU: relative error {worst_dense:e} of the bound"
    );
}

#[test]
fn defective_a_leaves_the_eigen_path_and_stays_exact() {
    // A 3×3 Jordan block at −1: G(s) = 1/(s + 1)³ from B = e₃, C = e₁. (A 2×2 Jordan block is a
    // 2×2 diagonal block, which the modal kernel inverts exactly; three coupled states are not.)
    let sys = StateSpace::new(
        mat![[-1.0, 1.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, -1.0]],
        mat![[0.0], [0.0], [1.0]],
        mat![[1.0, 0.0, 0.0]],
        Mat::zeros(1, 1),
        vec![Channel::new("f", Quantity::Force)],
        vec![Channel::new("x", Quantity::Displacement)],
    )
    .unwrap();
    let exact = |w: f64| {
        let s1 = c64::new(1.0, w);
        c64::new(1.0, 0.0) / (s1 * s1 * s1)
    };
    let auto = FrequencyResponse::prepare(&sys, &FrfOptions::auto()).unwrap();
    assert_ne!(auto.path(), FrfPath::Modal);
    assert_ne!(auto.path(), FrfPath::Eigen);
    let why = auto.report().fallback_reason.clone().unwrap();
    assert!(why.contains("condition"), "{why}");
    // The computed triple eigenvalue is spread by ~ε^(1/3) ≈ 6e-6 around −1.
    for p in auto.poles() {
        assert!((p.value + 1.0).norm() < 1e-4, "{}", p.value);
    }
    let mut tested = 0;
    for k in [
        FrfPath::BlockDiagonal,
        FrfPath::Hessenberg,
        FrfPath::DenseLu,
    ] {
        let frf = match FrequencyResponse::prepare(&sys, &FrfOptions::forced(k)) {
            Ok(f) => f,
            // The block-diagonal kernel may refuse; it must say why.
            Err(SsError::Incompatible { reason }) if k == FrfPath::BlockDiagonal => {
                assert!(reason.contains("block-diagonal"), "{reason}");
                continue;
            }
            Err(e) => panic!("{k:?}: {e}"),
        };
        tested += 1;
        for w in [0.0, 0.3, 1.0, 7.0, 100.0] {
            let g = frf.eval(w).unwrap()[(0, 0)];
            let rel = (g - exact(w)).norm() / exact(w).norm();
            assert!(rel < 1e-10, "{k:?} at ω = {w}: relative error {rel:e}");
        }
    }
    assert!(tested >= 2);
    for w in [0.0, 0.3, 1.0, 7.0, 100.0] {
        let g = auto.eval(w).unwrap()[(0, 0)];
        let rel = (g - exact(w)).norm() / exact(w).norm();
        assert!(rel < 1e-10, "auto ({:?}) at ω = {w}: {rel:e}", auto.path());
    }
}

#[test]
fn ill_conditioned_eigenbasis_takes_an_accurate_kernel() {
    // Two eigenvalues δ = 1e-6 apart coupled by a non-normal term, and a third one: the upper
    // triangular A = [[−0.5, 1, 0.3], [0, −0.5 − δ, 1], [0, 0, −2]] has κ(T) ≈ 1/δ ≫ 1e5.
    let d = 1e-6;
    let sys = StateSpace::new(
        mat![[-0.5, 1.0, 0.3], [0.0, -0.5 - d, 1.0], [0.0, 0.0, -2.0]],
        mat![[0.0], [0.0], [1.0]],
        mat![[1.0, 0.0, 0.0]],
        Mat::zeros(1, 1),
        vec![Channel::new("f", Quantity::Force)],
        vec![Channel::new("x", Quantity::Displacement)],
    )
    .unwrap();
    // Entry (1, 3) of (sI − A)⁻¹: (a₁₂a₂₃ + a₁₃(s − a₂₂)) / ((s − a₁₁)(s − a₂₂)(s − a₃₃)).
    let exact = |w: f64| {
        let s = c64::new(0.0, w);
        (c64::new(1.0, 0.0) + (s + 0.5 + d) * 0.3) / ((s + 0.5) * (s + 0.5 + d) * (s + 2.0))
    };
    let grid: Vec<f64> = (0..50).map(|k| 0.01 * 1.2f64.powi(k)).collect();
    let opts = |p: Option<FrfPath>| {
        p.map_or_else(FrfOptions::auto, FrfOptions::forced)
            .with_band(&grid)
    };
    let reference = FrequencyResponse::prepare(&sys, &opts(Some(FrfPath::DenseLu))).unwrap();
    let auto = FrequencyResponse::prepare(&sys, &opts(None)).unwrap();
    assert_ne!(auto.path(), FrfPath::Modal);
    let forced = FrequencyResponse::prepare(&sys, &opts(Some(FrfPath::Eigen))).unwrap();
    let kappa_eigen = forced.report().eigvec_condition.unwrap();
    assert!(kappa_eigen > 1e5, "κ(T) = {kappa_eigen:e}");
    let peak = grid.iter().map(|&w| exact(w).norm()).fold(0.0, f64::max);
    let mut worst_auto = 0.0f64;
    let mut worst_ref = 0.0f64;
    let mut worst_eigen = 0.0f64;
    for &w in &grid {
        let e = exact(w);
        let err = |g: c64| (g - e).norm() / peak;
        worst_auto = worst_auto.max(err(auto.eval(w).unwrap()[(0, 0)]));
        worst_ref = worst_ref.max(err(reference.eval(w).unwrap()[(0, 0)]));
        worst_eigen = worst_eigen.max(err(forced.eval(w).unwrap()[(0, 0)]));
    }
    // The dense LU is at rounding level; the eigen kernel's error is bounded by ε·κ(T). The
    // automatic choice, decided by the measured error and not by κ, keeps the error within the
    // check tolerance of the peak whichever kernel it takes.
    assert!(worst_ref < 1e-13, "dense LU {worst_ref:e}");
    assert!(
        worst_eigen < 10.0 * f64::EPSILON * kappa_eigen,
        "eigen {worst_eigen:e} with κ = {kappa_eigen:e}"
    );
    assert!(
        worst_auto < 1e-9,
        "auto ({:?}) {worst_auto:e}",
        auto.report()
    );
    // The check of the forced eigen kernel measures its error: the estimate is of the size of
    // the true error at the check frequencies (first-order refinement), never far below it.
    let chk = forced.report().check.clone().unwrap();
    let mut true_at_checks = 0.0f64;
    for &w in &chk.omegas_rad_s {
        let e = exact(w);
        true_at_checks = true_at_checks.max((forced.eval(w).unwrap()[(0, 0)] - e).norm());
    }
    let peak_checks = chk
        .omegas_rad_s
        .iter()
        .map(|&w| exact(w).norm())
        .fold(0.0, f64::max);
    let true_rel = true_at_checks / peak_checks;
    assert!(
        chk.error >= 0.1 * true_rel - 1e-15 && chk.error <= 10.0 * true_rel + 1e-15,
        "check {:e} against the true error {true_rel:e}",
        chk.error
    );
}

#[test]
fn ill_posed_loop_at_one_frequency_is_an_error_naming_it() {
    // G_yu = 1 (a unit feedthrough) and K = −1: I + G_yu K = 0 at every ω, and the closure
    // must refuse it, naming the frequency it was asked for.
    let blocks = LoopBlocks {
        gzw: mat![[c64::new(1.0, 0.0)]],
        gzu: mat![[c64::new(1.0, 0.0)]],
        gyw: mat![[c64::new(1.0, 0.0)]],
        gyu: mat![[c64::new(1.0, 0.0)]],
    };
    let k = mat![[c64::new(-1.0, 0.0)]];
    match blocks.close(k.as_ref(), &[c64::new(1.0, 0.0)], 12.5) {
        Err(e @ SsError::IllPosedLoop { omega_rad_s, .. }) => {
            assert_eq!(omega_rad_s, 12.5);
            let msg = e.to_string();
            assert!(
                msg.contains("ill-posed") && msg.contains("12.5 rad/s"),
                "{msg}"
            );
        }
        other => panic!("expected IllPosedLoop, got {other:?}"),
    }
    // A 2×2 loop singular in one direction only: K = −G_yu⁻¹ restricted to a rank-one part.
    let blocks = LoopBlocks {
        gzw: Mat::from_fn(1, 1, |_, _| c64::new(1.0, 0.0)),
        gzu: Mat::from_fn(1, 2, |_, _| c64::new(1.0, 0.0)),
        gyw: Mat::from_fn(2, 1, |_, _| c64::new(1.0, 0.0)),
        gyu: Mat::from_fn(2, 2, |i, j| c64::new(if i == j { 2.0 } else { 0.0 }, 0.0)),
    };
    // I + G_yu K with K = diag(−0.5, 1): diag(0, 3), singular.
    let k = Mat::from_fn(2, 2, |i, j| {
        c64::new(
            match (i, j) {
                (0, 0) => -0.5,
                (1, 1) => 1.0,
                _ => 0.0,
            },
            0.0,
        )
    });
    assert!(matches!(
        blocks.close(k.as_ref(), &[c64::new(1.0, 0.0)], 3.0),
        Err(SsError::IllPosedLoop { omega_rad_s, .. }) if omega_rad_s == 3.0
    ));
}
