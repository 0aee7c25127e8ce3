//! Accuracy of the automatic frequency response on plants as real exports look (second-order
//! blocks behind a change of basis, M/C/K models in physical coordinates, free-free variants,
//! acceleration outputs), against an independent reference: a dense complex LU of `jωI − A`
//! on the unbalanced plant with one step of iterative refinement.

use faer::prelude::*;
use faer::{Mat, c64};
use rotorvib_ss::synth::{MckSpec, OutputKind, SecondOrderSpec, mck, second_order};
use rotorvib_ss::{FrequencyResponse, FrfOptions, FrfPath, Parallelism, StateSpace};

/// `C (jωI − A)⁻¹ B + D` by a dense LU with one refinement step.
fn reference(sys: &StateSpace, w: f64) -> Mat<c64> {
    let n = sys.n_states();
    let a = sys.a();
    let s = c64::new(0.0, w);
    let m_c = Mat::<c64>::from_fn(n, n, |i, j| {
        let v = c64::new(-a[(i, j)], 0.0);
        if i == j { v + s } else { v }
    });
    let b = Mat::<c64>::from_fn(n, sys.n_inputs(), |i, j| c64::new(sys.b()[(i, j)], 0.0));
    let lu = m_c.partial_piv_lu();
    let mut x = b.clone();
    lu.solve_in_place(x.as_mut());
    let mut r = &b - &m_c * &x;
    lu.solve_in_place(r.as_mut());
    x += &r;
    let c = Mat::<c64>::from_fn(sys.n_outputs(), n, |i, j| c64::new(sys.c()[(i, j)], 0.0));
    let d = Mat::<c64>::from_fn(sys.n_outputs(), sys.n_inputs(), |i, j| {
        c64::new(sys.d()[(i, j)], 0.0)
    });
    &c * &x + &d
}

fn log_grid(lo_hz: f64, hi_hz: f64, count: usize) -> Vec<f64> {
    (0..count)
        .map(|k| {
            let t = k as f64 / (count - 1) as f64;
            2.0 * std::f64::consts::PI * lo_hz * (hi_hz / lo_hz).powf(t)
        })
        .collect()
}

/// Largest error of each channel over the grid, relative to that channel's peak.
fn peak_relative_error(sys: &StateSpace, path: Option<FrfPath>, w: &[f64]) -> (f64, FrfPath) {
    let opts = path
        .map_or_else(FrfOptions::auto, FrfOptions::forced)
        .with_band(w);
    let frf = FrequencyResponse::prepare(sys, &opts).unwrap();
    let g = frf.sweep(w, Parallelism::Sequential).unwrap();
    let refs: Vec<Mat<c64>> = w.iter().map(|&om| reference(sys, om)).collect();
    let (p, m) = (sys.n_outputs(), sys.n_inputs());
    let peaks = Mat::<f64>::from_fn(p, m, |i, j| {
        refs.iter().map(|r| r[(i, j)].norm()).fold(0.0, f64::max)
    });
    let mut worst = 0.0f64;
    for i in 0..p {
        for j in 0..m {
            // A structurally zero channel (input and output on unconnected parts of a free-free
            // plant) is measured against 1e-6 of the largest peak of its row or column.
            let near = (0..m)
                .map(|jj| peaks[(i, jj)])
                .chain((0..p).map(|ii| peaks[(ii, j)]))
                .fold(0.0, f64::max);
            let peak = peaks[(i, j)].max(1e-6 * near);
            for (k, r) in refs.iter().enumerate() {
                worst = worst.max((g.get(k, i, j) - r[(i, j)]).norm() / peak);
            }
        }
    }
    (worst, frf.path())
}

fn kinds(n: usize) -> Vec<(&'static str, StateSpace)> {
    let so = |rigid: usize, outputs: OutputKind| {
        second_order(&SecondOrderSpec {
            n_states: n,
            n_inputs: 3,
            n_outputs: 5,
            freq_range_hz: (1.0, 100.0),
            damping_range: (0.005, 0.03),
            rigid_modes: rigid,
            outputs,
            basis_condition: 10.0,
            seed: 7,
        })
        .unwrap()
    };
    let mk = |rigid: usize, outputs: OutputKind| {
        mck(&MckSpec {
            dofs: n / 2,
            n_inputs: 3,
            n_outputs: 6,
            rigid_modes: rigid,
            outputs,
            seed: 11,
        })
        .unwrap()
    };
    vec![
        ("second-order", so(0, OutputKind::Displacement)),
        (
            "second-order, acceleration",
            so(0, OutputKind::Acceleration),
        ),
        ("second-order, free-free", so(3, OutputKind::Mixed)),
        ("mck", mk(0, OutputKind::Displacement)),
        ("mck, acceleration", mk(0, OutputKind::Acceleration)),
        ("mck, free-free", mk(3, OutputKind::Mixed)),
    ]
}

#[test]
fn every_plant_kind_meets_1e8_of_the_channel_peak() {
    let w = log_grid(0.5, 150.0, 60);
    for (name, sys) in kinds(120) {
        let (e, path) = peak_relative_error(&sys, None, &w);
        assert!(
            e < 1e-8,
            "{name}: {path:?} error {e:.2e} of the channel peak"
        );
        // The fallback every plant can take meets the same bound.
        let (e, _) = peak_relative_error(&sys, Some(FrfPath::Hessenberg), &w);
        assert!(
            e < 1e-8,
            "{name}: Hessenberg error {e:.2e} of the channel peak"
        );
    }
}

/// An input and an output on unconnected parts of a free-free model have no transfer at all:
/// every kernel returns exactly `D` there (the dense LU keeps that zero; the others would return
/// rounding noise of the size of the neighbouring channels), and the channels with a response
/// keep the 1e-8 promise.
#[test]
fn unconnected_parts_give_exact_zeros_on_every_kernel() {
    let sys = mck(&MckSpec {
        dofs: 60,
        n_inputs: 3,
        n_outputs: 6,
        rigid_modes: 3,
        outputs: OutputKind::Mixed,
        seed: 11,
    })
    .unwrap();
    let w = log_grid(0.5, 150.0, 24);
    let refs: Vec<Mat<c64>> = w.iter().map(|&om| reference(&sys, om)).collect();
    let (p, m) = (sys.n_outputs(), sys.n_inputs());
    let zero: Vec<(usize, usize)> = (0..p)
        .flat_map(|i| (0..m).map(move |j| (i, j)))
        .filter(|&(i, j)| {
            refs.iter()
                .all(|r| r[(i, j)] == c64::new(sys.d()[(i, j)], 0.0))
        })
        .collect();
    assert!(
        !zero.is_empty() && zero.len() < p * m,
        "the plant must have both kinds of channel ({} of {} without response)",
        zero.len(),
        p * m
    );
    for path in [
        None,
        Some(FrfPath::Eigen),
        Some(FrfPath::BlockDiagonal),
        Some(FrfPath::Hessenberg),
    ] {
        let opts = path
            .map_or_else(FrfOptions::auto, FrfOptions::forced)
            .with_band(&w);
        let frf = FrequencyResponse::prepare(&sys, &opts).unwrap();
        // The report counts exactly the channels the dense LU finds without a response.
        assert_eq!(frf.report().zero_channels, zero.len(), "{path:?}");
        let g = frf.sweep(&w, Parallelism::Rayon).unwrap();
        for k in 0..w.len() {
            for &(i, j) in &zero {
                assert_eq!(g.get(k, i, j), c64::new(sys.d()[(i, j)], 0.0), "{path:?}");
            }
            let single = frf.eval(w[k]).unwrap();
            for &(i, j) in &zero {
                assert_eq!(single[(i, j)], c64::new(sys.d()[(i, j)], 0.0), "{path:?}");
            }
        }
    }
}

/// The preparation's reductions on two threads of a pool give the same kernel and a response
/// within the promised accuracy of the one-thread preparation and of the dense reference; the
/// stages it reports account for its time.
#[test]
fn a_two_thread_preparation_keeps_the_accuracy_and_reports_its_stages() {
    let (_, sys) = kinds(240).swap_remove(0);
    let w = log_grid(0.5, 150.0, 12);
    let opts = FrfOptions::auto().with_band(&w);
    let one = FrequencyResponse::prepare(&sys, &opts).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let two = pool
        .install(|| FrequencyResponse::prepare(&sys, &opts.with_prepare_threads(0)))
        .unwrap();
    assert_eq!(one.path(), two.path());
    let (g1, g2) = (
        one.sweep(&w, Parallelism::Sequential).unwrap(),
        two.sweep(&w, Parallelism::Sequential).unwrap(),
    );
    let refs: Vec<Mat<c64>> = w.iter().map(|&om| reference(&sys, om)).collect();
    let (p, m) = (sys.n_outputs(), sys.n_inputs());
    for i in 0..p {
        for j in 0..m {
            let peak = refs.iter().map(|r| r[(i, j)].norm()).fold(0.0, f64::max);
            for (k, r) in refs.iter().enumerate() {
                for g in [&g1, &g2] {
                    let e = (g.get(k, i, j) - r[(i, j)]).norm() / peak;
                    assert!(e < 1e-8, "channel ({i}, {j}) at {k}: {e:.2e}");
                }
            }
        }
    }
    for frf in [&one, &two] {
        let rep = frf.report();
        let names: Vec<&str> = rep.stages.iter().map(|s| s.0).collect();
        assert!(
            names.contains(&"eigendecomposition") && names.contains(&"check"),
            "{names:?}"
        );
        let sum: f64 = rep.stages.iter().map(|s| s.1).sum();
        assert!(
            sum <= rep.seconds * (1.0 + 1e-9) && sum >= 0.5 * rep.seconds,
            "{sum} of {}",
            rep.seconds
        );
    }
}
