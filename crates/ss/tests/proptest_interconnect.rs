//! Property tests of the interconnection algebra on random small systems (seeded, reproducible).
//!
//! Every system is `A = R − (‖R‖_F + 0.2) I` with `R` random in [−1, 1], so all its poles have
//! real parts below −0.2 and `jω − A` is never close to singular. Transfer matrices are computed
//! here independently of `FrequencyResponse`, by a complex LU of `jωI − A`, and the identities
//! are those of transfer-function algebra:
//!
//! - `series(G₁, G₂) = G₂ G₁`, `parallel(G₁, G₂) = G₁ + G₂`, `append(G₁, G₂) = blkdiag(G₁, G₂)`;
//! - `feedback(G₁, G₂, σ) = (I − σ G₁ G₂)⁻¹ G₁`;
//! - `feedback(feedback(G, K₁), K₂) = feedback(G, K₁ + K₂)` (negative signs: `u = r − K₁y − K₂y`);
//! - the poles of a series connection are the union of the poles of its parts;
//! - `FrequencyResponse` (automatic kernel) agrees with the direct solve on every result.

use faer::linalg::solvers::Solve;
use faer::{Mat, Scale, c64};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngSeed};
use rotorvib_ss::synth::SplitMix64;
use rotorvib_ss::{
    Channel, FeedbackSign, FrequencyResponse, FrfOptions, Quantity, StateSpace, append, feedback,
    parallel, poles, series,
};

/// A random stable system with `n` states, `m` inputs, `p` outputs; channel names carry `tag`.
fn random_system(seed: u64, n: usize, m: usize, p: usize, tag: &str) -> StateSpace {
    let mut rng = SplitMix64::new(seed);
    let mut r = Mat::<f64>::from_fn(n, n, |_, _| rng.range(-1.0, 1.0));
    let fro = r.norm_l2();
    for i in 0..n {
        r[(i, i)] -= fro + 0.2;
    }
    let b = Mat::<f64>::from_fn(n, m, |_, _| rng.range(-1.0, 1.0));
    let c = Mat::<f64>::from_fn(p, n, |_, _| rng.range(-1.0, 1.0));
    // ‖D‖₂ ≤ 3 · 0.3 < 1, so I ∓ D₂D₁ is never singular in a feedback of two such systems.
    let d = Mat::<f64>::from_fn(p, m, |_, _| rng.range(-0.3, 0.3));
    StateSpace::new(
        r,
        b,
        c,
        d,
        Channel::numbered(&format!("{tag}u"), m, Quantity::Signal),
        Channel::numbered(&format!("{tag}y"), p, Quantity::Signal),
    )
    .unwrap()
}

/// `C (jωI − A)⁻¹ B + D` by a dense complex LU.
fn tf(sys: &StateSpace, omega: f64) -> Mat<c64> {
    let n = sys.n_states();
    let (p, m) = (sys.n_outputs(), sys.n_inputs());
    let mut g = Mat::<c64>::from_fn(p, m, |i, j| c64::new(sys.d()[(i, j)], 0.0));
    if n == 0 {
        return g;
    }
    let lhs = Mat::<c64>::from_fn(n, n, |i, j| {
        c64::new(-sys.a()[(i, j)], if i == j { omega } else { 0.0 })
    });
    let rhs = Mat::<c64>::from_fn(n, m, |i, j| c64::new(sys.b()[(i, j)], 0.0));
    let x = lhs.partial_piv_lu().solve(&rhs);
    let cc = Mat::<c64>::from_fn(p, n, |i, j| c64::new(sys.c()[(i, j)], 0.0));
    g += &cc * &x;
    g
}

fn inv(m: &Mat<c64>) -> Mat<c64> {
    let n = m.nrows();
    m.partial_piv_lu().solve(&Mat::<c64>::identity(n, n))
}

fn max_abs(m: &Mat<c64>) -> f64 {
    let mut v = 0.0f64;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            v = v.max(m[(i, j)].norm());
        }
    }
    v
}

/// Largest entry of `a − b` relative to the largest entry of `b` (at least 1e-300).
fn rel_diff(a: &Mat<c64>, b: &Mat<c64>) -> f64 {
    assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
    max_abs(&(a - b)) / max_abs(b).max(1e-300)
}

fn config() -> Config {
    Config {
        cases: 256,
        rng_seed: RngSeed::Fixed(0x0007_2026_1214),
        failure_persistence: Some(Box::new(FileFailurePersistence::Off)),
        ..Config::default()
    }
}

/// The response from the automatic kernel, which must agree with the direct solve.
fn checked(sys: &StateSpace, omega: f64) -> Mat<c64> {
    let direct = tf(sys, omega);
    let fast = FrequencyResponse::prepare(sys, &FrfOptions::auto())
        .unwrap()
        .eval(omega)
        .unwrap();
    assert!(
        rel_diff(&fast, &direct) < 1e-9,
        "kernel and direct solve disagree"
    );
    direct
}

fn sorted(mut v: Vec<c64>) -> Vec<c64> {
    v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    v
}

/// Each value of `a` has a distinct partner in `b` within `tol` (greedy matching; the poles are
/// well separated relative to `tol` for these systems except for exact repeats).
fn same_multiset(a: &[c64], b: &[c64], tol: f64) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let mut used = vec![false; b.len()];
    for x in a {
        let best = (0..b.len())
            .filter(|&k| !used[k])
            .min_by(|&i, &j| (b[i] - x).norm().total_cmp(&(b[j] - x).norm()));
        match best {
            Some(k) if (b[k] - x).norm() <= tol * x.norm().max(1.0) => used[k] = true,
            _ => return false,
        }
    }
    true
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn series_is_the_product(seed in any::<u64>(), n1 in 0usize..4, n2 in 0usize..4,
                             m in 1usize..4, k in 1usize..4, p in 1usize..4,
                             omega in 0.0f64..20.0) {
        let s1 = random_system(seed, n1, m, k, "a");
        let s2 = random_system(seed ^ 0x9e37_79b9_7f4a_7c15, n2, k, p, "b");
        let s = series(&s1, &s2).unwrap();
        prop_assert_eq!(s.n_states(), n1 + n2);
        let expect = &tf(&s2, omega) * &tf(&s1, omega);
        prop_assert!(rel_diff(&checked(&s, omega), &expect) < 1e-10);
    }

    #[test]
    fn parallel_is_the_sum(seed in any::<u64>(), n1 in 0usize..4, n2 in 0usize..4,
                           m in 1usize..4, p in 1usize..4, omega in 0.0f64..20.0) {
        let s1 = random_system(seed, n1, m, p, "a");
        let s2 = random_system(seed.wrapping_add(1), n2, m, p, "b");
        let s = parallel(&s1, &s2).unwrap();
        let expect = &tf(&s1, omega) + &tf(&s2, omega);
        prop_assert!(rel_diff(&checked(&s, omega), &expect) < 1e-10);
    }

    #[test]
    fn append_is_block_diagonal(seed in any::<u64>(), n1 in 0usize..4, n2 in 0usize..4,
                                m1 in 1usize..3, p1 in 1usize..3, m2 in 1usize..3,
                                p2 in 1usize..3, omega in 0.0f64..20.0) {
        let s1 = random_system(seed, n1, m1, p1, "a");
        let s2 = random_system(seed.wrapping_mul(3), n2, m2, p2, "b");
        let s = append(&s1, &s2).unwrap();
        prop_assert_eq!((s.n_inputs(), s.n_outputs()), (m1 + m2, p1 + p2));
        let (g1, g2) = (tf(&s1, omega), tf(&s2, omega));
        let expect = Mat::<c64>::from_fn(p1 + p2, m1 + m2, |i, j| match (i < p1, j < m1) {
            (true, true) => g1[(i, j)],
            (false, false) => g2[(i - p1, j - m1)],
            _ => c64::new(0.0, 0.0),
        });
        let g = checked(&s, omega);
        // The off-diagonal blocks are exactly zero, not merely small.
        for i in 0..p1 + p2 {
            for j in 0..m1 + m2 {
                if (i < p1) != (j < m1) {
                    prop_assert_eq!(g[(i, j)], c64::new(0.0, 0.0));
                }
            }
        }
        prop_assert!(rel_diff(&g, &expect) < 1e-10);
        // Channels: those of s1, then those of s2.
        prop_assert_eq!(&s.inputs()[m1].name, &s2.inputs()[0].name);
    }

    #[test]
    fn feedback_is_the_loop_formula(seed in any::<u64>(), n1 in 0usize..4, n2 in 0usize..4,
                                    m in 1usize..4, p in 1usize..4, positive in any::<bool>(),
                                    omega in 0.0f64..20.0) {
        let g = random_system(seed, n1, m, p, "g");
        let k = random_system(seed.rotate_left(17), n2, p, m, "k");
        let (sign, sigma) = if positive {
            (FeedbackSign::Positive, 1.0)
        } else {
            (FeedbackSign::Negative, -1.0)
        };
        let (g1, g2) = (tf(&g, omega), tf(&k, omega));
        let loop_matrix = Mat::<c64>::identity(p, p) - Scale(c64::new(sigma, 0.0)) * (&g1 * &g2);
        // The closed loop may have a pole near this ω: then the formula is ill-conditioned and
        // says nothing about the algebra.
        let li = inv(&loop_matrix);
        prop_assume!(max_abs(&li) * max_abs(&loop_matrix) < 1e6);
        let cl = feedback(&g, &k, sign).unwrap();
        prop_assert_eq!(cl.n_states(), n1 + n2);
        let expect = &li * &g1;
        prop_assert!(rel_diff(&tf(&cl, omega), &expect) < 1e-9);
    }

    #[test]
    fn feedback_of_feedback_is_feedback_of_the_sum(seed in any::<u64>(), n in 1usize..4,
                                                   n1 in 0usize..3, n2 in 0usize..3,
                                                   m in 1usize..3, p in 1usize..3,
                                                   omega in 0.0f64..20.0) {
        let g = random_system(seed, n, m, p, "g");
        let k1 = random_system(seed ^ 0xabcdef, n1, p, m, "k");
        let k2 = random_system(seed ^ 0x123456, n2, p, m, "q");
        let nested = feedback(
            &feedback(&g, &k1, FeedbackSign::Negative).unwrap(),
            &k2,
            FeedbackSign::Negative,
        )
        .unwrap();
        let summed = feedback(&g, &parallel(&k1, &k2).unwrap(), FeedbackSign::Negative).unwrap();
        let (a, b) = (tf(&nested, omega), tf(&summed, omega));
        let l = Mat::<c64>::identity(p, p)
            + &tf(&g, omega) * &(&tf(&k1, omega) + &tf(&k2, omega));
        prop_assume!(max_abs(&inv(&l)) * max_abs(&l) < 1e6);
        prop_assert!(rel_diff(&a, &b) < 1e-9);
    }

    #[test]
    fn poles_of_a_series_are_the_union(seed in any::<u64>(), n1 in 1usize..5, n2 in 1usize..5,
                                       k in 1usize..3) {
        let s1 = random_system(seed, n1, 1, k, "a");
        let s2 = random_system(seed ^ 0x5555, n2, k, 1, "b");
        let s = series(&s1, &s2).unwrap();
        let mut union = poles(&s1).unwrap();
        union.extend(poles(&s2).unwrap());
        let all = sorted(poles(&s).unwrap());
        prop_assert!(same_multiset(&all, &sorted(union), 1e-7), "{:?}", all);
    }
}
