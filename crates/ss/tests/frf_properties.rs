//! Property tests: on seeded random stable systems every kernel agrees with the dense LU.

use faer::Mat;
use proptest::prelude::*;
use rotorvib_ss::synth::SplitMix64;
use rotorvib_ss::*;

/// A random stable system: A = S − ... built as T (Λ) T⁻¹ with random real/complex poles in the
/// left half-plane and a random T with κ ≤ ~100; B, C, D Gaussian.
fn random_system(seed: u64, n_pairs: usize, n_real: usize, m: usize, p: usize) -> StateSpace {
    let mut rng = SplitMix64::new(seed);
    let n = 2 * n_pairs + n_real;
    let mut lam = Mat::<f64>::zeros(n, n);
    for k in 0..n_pairs {
        let w = rng.range(0.5, 50.0);
        let z = rng.range(0.002, 0.3);
        let i = 2 * k;
        lam[(i, i)] = -z * w;
        lam[(i + 1, i + 1)] = -z * w;
        lam[(i, i + 1)] = w;
        lam[(i + 1, i)] = -w;
    }
    for k in 0..n_real {
        let i = 2 * n_pairs + k;
        lam[(i, i)] = -rng.range(0.1, 30.0);
    }
    let t = Mat::<f64>::from_fn(n, n, |i, j| f64::from(i == j) * 3.0 + rng.normal() * 0.5);
    let tinv = faer::linalg::solvers::DenseSolveCore::inverse(&t.partial_piv_lu());
    let a = &t * &lam * &tinv;
    let b = Mat::from_fn(n, m, |_, _| rng.normal());
    let c = Mat::from_fn(p, n, |_, _| rng.normal());
    let d = Mat::from_fn(p, m, |_, _| rng.normal() * 0.1);
    StateSpace::unnamed(a, b, c, d).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    #[test]
    fn all_kernels_agree_with_dense_lu(seed in 0u64..1_000_000, pairs in 0usize..6, reals in 0usize..4, m in 1usize..4, p in 1usize..4, w in 0.01f64..80.0) {
        prop_assume!(pairs + reals > 0);
        let sys = random_system(seed, pairs, reals, m, p);
        let reference = FrequencyResponse::prepare(&sys, &FrfOptions::forced(FrfPath::DenseLu)).unwrap();
        let g_ref = match reference.eval(w) { Ok(g) => g, Err(_) => return Ok(()) };
        let scale = (0..p).flat_map(|i| (0..m).map(move |j| (i, j))).map(|(i, j)| g_ref[(i, j)].norm()).fold(1e-300, f64::max);
        for opts in [FrfOptions::auto(), FrfOptions::forced(FrfPath::Eigen), FrfOptions::forced(FrfPath::Hessenberg)] {
            let frf = FrequencyResponse::prepare(&sys, &opts).unwrap();
            let g = frf.eval(w).unwrap();
            for i in 0..p { for j in 0..m {
                let e = (g[(i, j)] - g_ref[(i, j)]).norm() / scale;
                prop_assert!(e < 1e-9, "{:?}: error {:e}", frf.path(), e);
            }}
        }
    }
}
