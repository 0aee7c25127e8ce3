//! Interconnection identities: every connection equals the same algebra done on frequency
//! responses, evaluated independently.

use faer::{Mat, c64};
use rotorvib_ss::synth::{SplitMix64, StructuralSpec, structural};
use rotorvib_ss::*;

fn frf(sys: &StateSpace, w: f64) -> Mat<c64> {
    FrequencyResponse::prepare(sys, &FrfOptions::forced(FrfPath::DenseLu))
        .unwrap()
        .eval(w)
        .unwrap()
}

fn cmul(a: &Mat<c64>, b: &Mat<c64>) -> Mat<c64> {
    Mat::from_fn(a.nrows(), b.ncols(), |i, j| {
        (0..a.ncols()).map(|k| a[(i, k)] * b[(k, j)]).sum()
    })
}

fn close(a: &Mat<c64>, b: &Mat<c64>, tol: f64) {
    let scale = (0..a.nrows())
        .flat_map(|i| (0..a.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| b[(i, j)].norm())
        .fold(0.0, f64::max);
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            assert!(
                (a[(i, j)] - b[(i, j)]).norm() <= tol * scale,
                "({i},{j}): {} vs {}",
                a[(i, j)],
                b[(i, j)]
            );
        }
    }
}

fn plant(m: usize, p: usize, seed: u64) -> StateSpace {
    let s = structural(&StructuralSpec {
        n_states: 12,
        n_inputs: m,
        n_outputs: p,
        freq_range_hz: (2.0, 40.0),
        damping_range: (0.01, 0.05),
        dense: true,
        seed,
    })
    .unwrap();
    // Give it a feedthrough, so the D algebra is exercised too.
    let mut rng = SplitMix64::new(seed + 100);
    let (a, b, c, _, i, o) = s.into_parts();
    let d = Mat::from_fn(p, m, |_, _| 0.1 * rng.normal());
    StateSpace::new(a, b, c, d, i, o).unwrap()
}

fn rename(s: StateSpace, tag: &str) -> StateSpace {
    let i = s
        .inputs()
        .iter()
        .map(|c| Channel::new(format!("{tag}{}", c.name), c.quantity))
        .collect();
    let o = s
        .outputs()
        .iter()
        .map(|c| Channel::new(format!("{tag}{}", c.name), c.quantity))
        .collect();
    s.with_channels(i, o).unwrap()
}

#[test]
fn series_and_parallel_match_frequency_algebra() {
    let g1 = plant(2, 3, 1);
    let g2 = plant(3, 2, 2);
    for w in [0.7, 13.0, 90.0] {
        close(
            &frf(&series(&g1, &g2).unwrap(), w),
            &cmul(&frf(&g2, w), &frf(&g1, w)),
            1e-11,
        );
        let g3 = plant(2, 3, 3);
        let sum = frf(&parallel(&g1, &g3).unwrap(), w);
        let (a, b) = (frf(&g1, w), frf(&g3, w));
        close(
            &sum,
            &Mat::from_fn(3, 2, |i, j| a[(i, j)] + b[(i, j)]),
            1e-11,
        );
    }
}

#[test]
fn append_is_block_diagonal() {
    let g1 = plant(2, 3, 4);
    let g2 = rename(plant(1, 2, 5), "b_");
    let ap = append(&g1, &g2).unwrap();
    let w = 21.0;
    let (a, b, g) = (frf(&g1, w), frf(&g2, w), frf(&ap, w));
    let expect = Mat::from_fn(5, 3, |i, j| match (i < 3, j < 2) {
        (true, true) => a[(i, j)],
        (false, false) => b[(i - 3, j - 2)],
        _ => c64::new(0.0, 0.0),
    });
    close(&g, &expect, 1e-12);
    assert!(
        append(&g1, &g1).is_err(),
        "duplicate channel names must be refused"
    );
}

#[test]
fn feedback_with_zero_gain_returns_the_plant() {
    let g = plant(3, 3, 6);
    let k = static_gain(Mat::zeros(3, 3)).unwrap();
    let cl = feedback(&g, &k, FeedbackSign::Negative).unwrap();
    for w in [1.0, 30.0] {
        close(&frf(&cl, w), &frf(&g, w), 1e-13);
    }
}

#[test]
fn feedback_matches_closed_loop_formula() {
    // Negative feedback: T = (I + G₁G₂)⁻¹ G₁... python-control: y = G₁(r − G₂ y) → y = (I + G₁G₂)⁻¹G₁ r.
    let g1 = plant(2, 2, 7);
    let g2 = rename(plant(2, 2, 8), "k_");
    for sign in [FeedbackSign::Negative, FeedbackSign::Positive] {
        let sg = if sign == FeedbackSign::Negative {
            1.0
        } else {
            -1.0
        };
        let cl = feedback(&g1, &g2, sign).unwrap();
        for w in [3.0, 25.0] {
            let (a, b) = (frf(&g1, w), frf(&g2, w));
            let ab = cmul(&a, &b);
            let lhs = Mat::from_fn(2, 2, |i, j| {
                c64::new(f64::from(i == j), 0.0) + ab[(i, j)] * sg
            });
            let inv = faer::linalg::solvers::DenseSolveCore::inverse(&lhs.partial_piv_lu());
            close(&frf(&cl, w), &cmul(&inv, &a), 1e-10);
        }
    }
}

#[test]
fn frequency_domain_closure_equals_state_space_feedback() {
    // Plant with inputs [w1, w2, u1, u2] and outputs [z1, z2, z3, y1, y2]; a dynamic device K(s)
    // (2x2, from y to u). Closing it in state space (u = −K y) and in the frequency domain must agree.
    let p = plant(4, 5, 9);
    let k = rename(plant(2, 2, 10), "dev_");
    // Embed K into a 4x5 system acting only from y (outputs 3,4) to u (inputs 2,3).
    let (ka, kb, kc, kd, _, _) = k.clone().into_parts();
    let nk = ka.nrows();
    let b_ext = Mat::from_fn(nk, 5, |i, j| if j >= 3 { kb[(i, j - 3)] } else { 0.0 });
    let c_ext = Mat::from_fn(4, nk, |i, j| if i >= 2 { kc[(i - 2, j)] } else { 0.0 });
    let d_ext = Mat::from_fn(4, 5, |i, j| {
        if i >= 2 && j >= 3 {
            kd[(i - 2, j - 3)]
        } else {
            0.0
        }
    });
    let k_ext = StateSpace::unnamed(ka, b_ext, c_ext, d_ext).unwrap();
    let cl = feedback(&p, &k_ext, FeedbackSign::Negative).unwrap();
    for w in [2.0, 17.0, 60.0] {
        let g = frf(&p, w);
        let blocks = LoopBlocks::split(g.as_ref(), 3, 2);
        let kw = frf(&k, w);
        let t = blocks.closed_transfer(kw.as_ref(), w).unwrap();
        let gcl = frf(&cl, w);
        let expect = Mat::from_fn(3, 2, |i, j| gcl[(i, j)]);
        close(&t, &expect, 1e-10);
    }
}

#[test]
fn ill_posed_loop_is_an_error() {
    // G_yu = 1 (a pure feedthrough) and K = −1: I + G K = 0.
    let g = StateSpace::unnamed(
        Mat::zeros(0, 0),
        Mat::zeros(0, 2),
        Mat::zeros(2, 0),
        faer::mat![[1.0, 1.0], [1.0, 1.0]],
    )
    .unwrap();
    let blocks = LoopBlocks::split(frf(&g, 1.0).as_ref(), 1, 1);
    let k = faer::mat![[c64::new(-1.0, 0.0)]];
    assert!(matches!(
        blocks.close(k.as_ref(), &[c64::new(1.0, 0.0)], 1.0),
        Err(SsError::IllPosedLoop { .. })
    ));
    let ks = static_gain(faer::mat![[0.0, 0.0], [0.0, 1.0]]).unwrap();
    let g2 = StateSpace::unnamed(
        Mat::zeros(0, 0),
        Mat::zeros(0, 2),
        Mat::zeros(2, 0),
        faer::mat![[0.0, 0.0], [0.0, 1.0]],
    )
    .unwrap();
    assert!(matches!(
        feedback(&g2, &ks, FeedbackSign::Positive),
        Err(SsError::IllPosedLoop { .. })
    ));
}

#[test]
fn poles_and_damping_of_an_oscillator() {
    let (wn, z) = (12.0, 0.03);
    let sys = StateSpace::unnamed(
        faer::mat![[0.0, 1.0], [-wn * wn, -2.0 * z * wn]],
        faer::mat![[0.0], [1.0]],
        faer::mat![[1.0, 0.0]],
        faer::mat![[0.0]],
    )
    .unwrap();
    let info = damp(&poles(&sys).unwrap(), 0.06);
    for p in &info {
        assert!((p.natural_freq_hz * 2.0 * std::f64::consts::PI - wn).abs() < 1e-12);
        assert!((p.damping_ratio - z).abs() < 1e-13);
    }
    let st = stability(&poles(&sys).unwrap(), 0.06);
    assert!(st.stable && st.unstable.is_empty());
    // Negative damping: unstable, and the unstable poles are listed.
    let un = StateSpace::unnamed(
        faer::mat![[0.0, 1.0], [-wn * wn, 2.0 * z * wn]],
        faer::mat![[0.0], [1.0]],
        faer::mat![[1.0, 0.0]],
        faer::mat![[0.0]],
    )
    .unwrap();
    let st = stability(&poles(&un).unwrap(), 0.06);
    assert!(!st.stable && st.unstable.len() == 2);
    assert!((st.unstable[0].value.re - z * wn).abs() < 1e-12);
}
