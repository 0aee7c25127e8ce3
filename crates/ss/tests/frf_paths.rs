//! Every kernel against the dense LU reference, and the automatic choice on hard plants.

use faer::c64;
use rotorvib_ss::synth::{StructuralSpec, free_chain, structural};
use rotorvib_ss::{
    FrequencyResponse, FrfGrid, FrfOptions, FrfPath, Parallelism, SsError, StateSpace,
};

fn log_grid(lo_hz: f64, hi_hz: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| {
            2.0 * std::f64::consts::PI * lo_hz * (hi_hz / lo_hz).powf(k as f64 / (n - 1) as f64)
        })
        .collect()
}

/// Largest error of `g` against `r` over all frequencies, relative to each channel's peak.
fn peak_relative_error(g: &FrfGrid, r: &FrfGrid) -> f64 {
    let mut worst = 0.0f64;
    for i in 0..r.n_outputs() {
        for j in 0..r.n_inputs() {
            let nf = r.omegas_rad_s().len();
            let peak = (0..nf).map(|k| r.get(k, i, j).norm()).fold(0.0, f64::max);
            let err = (0..nf)
                .map(|k| (g.get(k, i, j) - r.get(k, i, j)).norm())
                .fold(0.0, f64::max);
            worst = worst.max(err / peak);
        }
    }
    worst
}

fn sweep(sys: &StateSpace, path: Option<FrfPath>, w: &[f64]) -> (FrfGrid, FrequencyResponse) {
    let opts = match path {
        Some(p) => FrfOptions::forced(p),
        None => FrfOptions::auto(),
    };
    let frf = FrequencyResponse::prepare(sys, &opts).unwrap();
    (frf.sweep(w, Parallelism::Sequential).unwrap(), frf)
}

fn spec(n: usize, dense: bool, seed: u64) -> StructuralSpec {
    StructuralSpec {
        n_states: n,
        n_inputs: 3,
        n_outputs: 4,
        freq_range_hz: (1.0, 100.0),
        damping_range: (0.005, 0.03),
        dense,
        seed,
    }
}

#[test]
fn single_dof_oscillator_matches_closed_form() {
    // m ẍ + c ẋ + k x = f; x/f = 1/(k − ω²m + jωc) on every kernel.
    let (m, c, k) = (2.0, 0.3, 50.0);
    let sys = StateSpace::new(
        faer::mat![[0.0, 1.0], [-k / m, -c / m]],
        faer::mat![[0.0], [1.0 / m]],
        faer::mat![[1.0, 0.0]],
        faer::mat![[0.0]],
        vec![rotorvib_ss::Channel::new("f", rotorvib_ss::Quantity::Force)],
        vec![rotorvib_ss::Channel::new(
            "x",
            rotorvib_ss::Quantity::Displacement,
        )],
    )
    .unwrap();
    let w = log_grid(0.05, 20.0, 200);
    for path in [
        FrfPath::Modal,
        FrfPath::Eigen,
        FrfPath::Hessenberg,
        FrfPath::DenseLu,
    ] {
        let (g, _) = sweep(&sys, Some(path), &w);
        for (kk, &om) in w.iter().enumerate() {
            let exact = c64::new(k - om * om * m, om * c).inv();
            let err = (g.get(kk, 0, 0) - exact).norm() / exact.norm();
            assert!(err < 1e-13, "{path:?} at {om}: relative error {err:e}");
        }
    }
}

#[test]
fn kernels_agree_with_dense_reference_on_structural_plants() {
    let w = log_grid(0.5, 150.0, 400);
    for seed in 1..4 {
        let modal = structural(&spec(40, false, seed)).unwrap();
        let dense = structural(&spec(40, true, seed)).unwrap();
        let (reference, _) = sweep(&dense, Some(FrfPath::DenseLu), &w);
        let (g_modal, f_modal) = sweep(&modal, None, &w);
        assert_eq!(f_modal.path(), FrfPath::Modal);
        // The two plants are similar: the same transfer function.
        let e_modal = peak_relative_error(&g_modal, &reference);
        let (g_eig, f_eig) = sweep(&dense, None, &w);
        assert_eq!(f_eig.path(), FrfPath::Eigen, "{:?}", f_eig.report());
        let e_eig = peak_relative_error(&g_eig, &reference);
        let (g_hess, _) = sweep(&dense, Some(FrfPath::Hessenberg), &w);
        let e_hess = peak_relative_error(&g_hess, &reference);
        assert!(e_modal < 1e-10, "modal {e_modal:e}");
        assert!(e_eig < 1e-10, "eigen {e_eig:e}");
        assert!(e_hess < 1e-10, "hessenberg {e_hess:e}");
    }
}

#[test]
fn rigid_body_plant_leaves_the_eigen_path_and_stays_accurate() {
    // Free-free chain: a double eigenvalue at 0 (Jordan block), κ(V) ≈ 10¹¹.
    let sys = free_chain(12, 3.0, 4.0e4, 1e-4).unwrap();
    let w = log_grid(0.2, 80.0, 300);
    let (reference, _) = sweep(&sys, Some(FrfPath::DenseLu), &w);
    let (g, frf) = sweep(&sys, None, &w);
    assert_eq!(frf.path(), FrfPath::BlockDiagonal, "{:?}", frf.report());
    assert_eq!(frf.report().cluster_size, Some(2));
    assert!(
        frf.report()
            .fallback_reason
            .as_deref()
            .unwrap()
            .contains("exceeds")
    );
    let e = peak_relative_error(&g, &reference);
    assert!(e < 1e-10, "block-diagonal error {e:e}");
    let (g, _) = sweep(&sys, Some(FrfPath::Hessenberg), &w);
    let e = peak_relative_error(&g, &reference);
    assert!(e < 1e-10, "hessenberg error {e:e}");
    assert_eq!(frf.poles().iter().filter(|p| p.rigid_body).count(), 2);
}

#[test]
fn defective_plant_with_a_jordan_block_away_from_zero() {
    // A 3x3 Jordan block at −2 and a few well-separated modes, hidden by a dense similarity.
    let modal = structural(&spec(10, false, 11)).unwrap();
    let n = 13;
    let mut a = faer::Mat::<f64>::zeros(n, n);
    for i in 0..10 {
        for j in 0..10 {
            a[(i, j)] = modal.a()[(i, j)];
        }
    }
    for i in 10..13 {
        a[(i, i)] = -2.0;
        if i < 12 {
            a[(i, i + 1)] = 1.0;
        }
    }
    let mut rng = rotorvib_ss::synth::SplitMix64::new(5);
    let t = faer::Mat::<f64>::from_fn(n, n, |i, j| f64::from(i == j) * 2.0 + 0.3 * rng.normal());
    let tinv = faer::linalg::solvers::DenseSolveCore::inverse(&t.partial_piv_lu());
    let a = &t * &a * &tinv;
    let b = faer::Mat::<f64>::from_fn(n, 2, |_, _| rng.normal());
    let c = faer::Mat::<f64>::from_fn(3, n, |_, _| rng.normal());
    let sys = StateSpace::unnamed(a, b, c, faer::Mat::zeros(3, 2)).unwrap();
    let w = log_grid(0.05, 150.0, 300);
    let (reference, _) = sweep(&sys, Some(FrfPath::DenseLu), &w);
    let (g, frf) = sweep(&sys, None, &w);
    assert_ne!(frf.path(), FrfPath::Eigen, "{:?}", frf.report());
    let e = peak_relative_error(&g, &reference);
    assert!(e < 1e-9, "{:?} error {e:e}", frf.path());
}

#[test]
fn frequency_on_a_pole_is_an_error() {
    let sys = free_chain(3, 1.0, 100.0, 0.0).unwrap();
    let frf = FrequencyResponse::prepare(&sys, &FrfOptions::auto()).unwrap();
    // ω = 0 hits the rigid-body pole; an undamped elastic mode sits at √(k/m)·√(3) for 3 masses... use the computed one.
    assert!(matches!(frf.eval(0.0), Err(SsError::PoleOnAxis { .. })));
    let elastic = frf
        .poles()
        .iter()
        .find(|p| !p.rigid_body && p.value.im > 0.0)
        .unwrap()
        .value
        .im;
    match frf.eval(elastic) {
        Err(SsError::PoleOnAxis { omega_rad_s, .. }) => assert_eq!(omega_rad_s, elastic),
        other => panic!("expected a pole error, got {other:?}"),
    }
    assert!(frf.sweep(&[1.0, elastic], Parallelism::Sequential).is_err());
    assert!(matches!(
        frf.eval(f64::NAN),
        Err(SsError::BadFrequency { .. })
    ));
}

#[test]
fn sequential_and_parallel_sweeps_are_identical() {
    let sys = structural(&spec(60, true, 7)).unwrap();
    let w = log_grid(0.5, 150.0, 333);
    for path in [FrfPath::Eigen, FrfPath::Hessenberg, FrfPath::Modal] {
        let sys = if path == FrfPath::Modal {
            structural(&spec(60, false, 7)).unwrap()
        } else {
            sys.clone()
        };
        let frf = FrequencyResponse::prepare(&sys, &FrfOptions::forced(path)).unwrap();
        let s = frf.sweep(&w, Parallelism::Sequential).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let p = pool.install(|| frf.sweep(&w, Parallelism::Rayon)).unwrap();
        assert_eq!(s.as_slice(), p.as_slice(), "{path:?}");
    }
}

#[test]
fn batched_sweep_equals_single_frequency_evaluation() {
    let sys = structural(&spec(30, true, 3)).unwrap();
    let frf = FrequencyResponse::prepare(&sys, &FrfOptions::auto()).unwrap();
    let w = log_grid(1.0, 90.0, 70);
    let g = frf.sweep(&w, Parallelism::Sequential).unwrap();
    for (k, &om) in w.iter().enumerate() {
        let single = frf.eval(om).unwrap();
        for i in 0..sys.n_outputs() {
            for j in 0..sys.n_inputs() {
                let (a, b) = (g.get(k, i, j), single[(i, j)]);
                assert!((a - b).norm() <= 1e-12 * b.norm().max(1e-300), "{a} vs {b}");
            }
        }
    }
}

#[test]
fn badly_scaled_physical_plant_stays_accurate() {
    // A 20 kg seat on a 2500 kg floor joined to a 900 kg mass: A's entries span 10⁰…10⁵. The
    // reference is the dense LU; balancing keeps the fast kernels at the same accuracy.
    let m = [900.0, 2500.0, 20.0];
    let springs = [(0usize, 1usize, 2.0e7), (1, 2, 2.0e5)];
    let mut k = faer::Mat::<f64>::zeros(3, 3);
    for (i, j, kk) in springs {
        k[(i, i)] += kk;
        k[(j, j)] += kk;
        k[(i, j)] -= kk;
        k[(j, i)] -= kk;
    }
    let n = 6;
    let mut a = faer::Mat::<f64>::zeros(n, n);
    for i in 0..3 {
        a[(i, 3 + i)] = 1.0;
        for j in 0..3 {
            a[(3 + i, j)] = -k[(i, j)] / m[i];
            a[(3 + i, 3 + j)] = -3.2e-4 * k[(i, j)] / m[i];
        }
    }
    let b = faer::Mat::<f64>::from_fn(n, 3, |i, j| {
        if i >= 3 && i - 3 == j {
            1.0 / m[j]
        } else {
            0.0
        }
    });
    let c = faer::Mat::<f64>::from_fn(3, n, |i, j| a[(3 + i, j)]);
    let d = faer::Mat::<f64>::from_fn(3, 3, |i, j| if i == j { 1.0 / m[i] } else { 0.0 });
    let sys = StateSpace::unnamed(a, b, c, d).unwrap();
    let w = log_grid(1.0, 100.0, 400);
    let (reference, _) = sweep(&sys, Some(FrfPath::DenseLu), &w);
    for path in [None, Some(FrfPath::Hessenberg)] {
        let (g, frf) = sweep(&sys, path, &w);
        let e = peak_relative_error(&g, &reference);
        assert!(e < 1e-11, "{:?}: error {e:e}", frf.path());
    }
}
