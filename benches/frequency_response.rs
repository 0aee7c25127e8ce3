//! Frequency-response sweeps of structural-like plants: every kernel over a size ladder, one and
//! two threads, against the dense per-frequency LU as the in-house baseline.
//!
//! Plants: `rotorvib_ss::synth::structural` — lightly damped modes (0.5–3 %) between 1 and
//! 100 Hz, hidden behind a random similarity transform of condition 10 (or left in modal form
//! for the modal kernel); m = 6 inputs, p = 30 outputs; 1000 log-spaced ω from 0.5 to 150 Hz.
//! Kernels that cost O(n²) or O(n³) per frequency (Hessenberg at n ≥ 1000, dense LU at n ≥ 400)
//! are timed on 20 frequencies; divide by 20 for the per-frequency figure.
//!
//! Run: `cargo bench --bench frequency_response` (or `just bench`); a quick subset:
//! `cargo bench --bench frequency_response -- 'n=400'`; the exported-model plants alone, short:
//! `cargo bench --bench frequency_response -- --warm-up-time 1 --measurement-time 3 export/`
//! (`ROTORVIB_BENCH_LARGE=1` adds n = 2000 and 4000). docs/performance.md holds the tables.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rotorvib_ss::synth::{
    MckSpec, OutputKind, SecondOrderSpec, StructuralSpec, mck, second_order, structural,
};
use rotorvib_ss::{FrequencyResponse, FrfOptions, FrfPath, Parallelism, StateSpace};
use std::hint::black_box;
use std::time::Duration;

const SIZES: [usize; 4] = [100, 400, 1000, 2000];

fn plant(n: usize, dense: bool) -> StateSpace {
    structural(&StructuralSpec {
        n_states: n,
        n_inputs: 6,
        n_outputs: 30,
        freq_range_hz: (1.0, 100.0),
        damping_range: (0.005, 0.03),
        dense,
        seed: 20_261_213,
    })
    .expect("an even state count")
}

fn grid(count: usize) -> Vec<f64> {
    (0..count)
        .map(|k| {
            let t = k as f64 / (count - 1) as f64;
            2.0 * std::f64::consts::PI * 0.5 * 300f64.powf(t)
        })
        .collect()
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
}

fn sweep_on(frf: &FrequencyResponse, w: &[f64], threads: usize, pools: &[rayon::ThreadPool; 2]) {
    let out = if threads == 1 {
        frf.sweep(w, Parallelism::Sequential)
    } else {
        pools[1].install(|| frf.sweep(w, Parallelism::Rayon))
    };
    black_box(out.expect("no frequency on a pole"));
}

/// Preparation alone, per kernel.
fn prepare(c: &mut Criterion) {
    let mut g = c.benchmark_group("prepare");
    g.sample_size(10).measurement_time(Duration::from_secs(4));
    for n in SIZES {
        let dense = plant(n, true);
        let modal = plant(n, false);
        g.bench_with_input(
            BenchmarkId::new("modal", format!("n={n}")),
            &modal,
            |b, s| {
                b.iter(|| {
                    FrequencyResponse::prepare(s, &FrfOptions::forced(FrfPath::Modal)).unwrap()
                })
            },
        );
        g.bench_with_input(
            BenchmarkId::new("eigen", format!("n={n}")),
            &dense,
            |b, s| {
                b.iter(|| {
                    FrequencyResponse::prepare(s, &FrfOptions::forced(FrfPath::Eigen)).unwrap()
                })
            },
        );
        g.bench_with_input(
            BenchmarkId::new("hessenberg", format!("n={n}")),
            &dense,
            |b, s| {
                b.iter(|| {
                    FrequencyResponse::prepare(s, &FrfOptions::forced(FrfPath::Hessenberg)).unwrap()
                })
            },
        );
    }
    g.finish();
}

/// The sweep on a prepared evaluator, per kernel and thread count.
fn sweep(c: &mut Criterion) {
    let pools = [pool(1), pool(2)];
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    let w1000 = grid(1000);
    for n in SIZES {
        let dense = plant(n, true);
        let modal = plant(n, false);
        let kernels = [
            (
                "modal",
                FrequencyResponse::prepare(&modal, &FrfOptions::forced(FrfPath::Modal)).unwrap(),
                1000,
            ),
            (
                "eigen",
                FrequencyResponse::prepare(&dense, &FrfOptions::forced(FrfPath::Eigen)).unwrap(),
                1000,
            ),
            (
                "hessenberg",
                FrequencyResponse::prepare(&dense, &FrfOptions::forced(FrfPath::Hessenberg))
                    .unwrap(),
                if n >= 1000 { 20 } else { 1000 },
            ),
            (
                "dense-lu",
                FrequencyResponse::prepare(&dense, &FrfOptions::forced(FrfPath::DenseLu)).unwrap(),
                if n >= 400 { 20 } else { 1000 },
            ),
        ];
        for (name, frf, count) in &kernels {
            let w = &w1000[..*count];
            for threads in [1, 2] {
                let id = BenchmarkId::new(format!("{name}/{count}w/{threads}t"), format!("n={n}"));
                g.bench_with_input(id, frf, |b, f| b.iter(|| sweep_on(f, w, threads, &pools)));
            }
        }
    }
    g.finish();
}

/// Preparation and sweep together on the automatic path: what a user waits for.
fn end_to_end(c: &mut Criterion) {
    let pools = [pool(1), pool(2)];
    let mut g = c.benchmark_group("end_to_end");
    g.sample_size(10).measurement_time(Duration::from_secs(6));
    for (n, count) in [
        (100, 1000),
        (400, 1000),
        (1000, 1000),
        (1000, 10_000),
        (2000, 1000),
    ] {
        let dense = plant(n, true);
        let w = grid(count);
        for threads in [1, 2] {
            let id = BenchmarkId::new(format!("auto/{count}w/{threads}t"), format!("n={n}"));
            g.bench_with_input(id, &dense, |b, s| {
                b.iter(|| {
                    let frf = FrequencyResponse::prepare(s, &FrfOptions::auto()).unwrap();
                    sweep_on(&frf, &w, threads, &pools)
                })
            });
        }
    }
    g.finish();
}

/// Plants as real exports look (`synth::second_order` behind a basis of condition 10, and the
/// free-free `synth::mck` in physical coordinates with mixed displacement and acceleration
/// outputs, D ≠ 0), n = 100, 400, 1000 (and 2000, 4000 with `ROTORVIB_BENCH_LARGE=1` in the
/// environment: minutes per sample): preparation with the accuracy check (automatic kernel,
/// band 0.5–150 Hz), and the sweep of 1000 ω on that kernel. Filter with e.g.
/// `export/.*n=1000`.
fn export_plants(c: &mut Criterion) {
    let pools = [pool(1), pool(2)];
    let mut g = c.benchmark_group("export");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    let w = grid(1000);
    let large = std::env::var_os("ROTORVIB_BENCH_LARGE").is_some_and(|v| v == "1");
    let sizes: &[usize] = if large {
        &[100, 400, 1000, 2000, 4000]
    } else {
        &[100, 400, 1000]
    };
    for &n in sizes {
        let plants = [
            (
                "second-order",
                second_order(&SecondOrderSpec {
                    n_states: n,
                    n_inputs: 6,
                    n_outputs: 30,
                    freq_range_hz: (1.0, 100.0),
                    damping_range: (0.005, 0.03),
                    rigid_modes: 0,
                    outputs: OutputKind::Displacement,
                    basis_condition: 10.0,
                    seed: 20_261_217,
                })
                .expect("an even state count"),
            ),
            (
                "mck-free",
                mck(&MckSpec {
                    dofs: n / 2,
                    n_inputs: 6,
                    n_outputs: 30,
                    rigid_modes: 6,
                    outputs: OutputKind::Mixed,
                    seed: 20_261_217,
                })
                .expect("enough DOFs"),
            ),
        ];
        for (name, sys) in &plants {
            let opts = FrfOptions::auto().with_band(&w);
            g.bench_with_input(
                BenchmarkId::new(format!("{name}/prepare"), format!("n={n}")),
                sys,
                |b, s| b.iter(|| FrequencyResponse::prepare(s, &opts).unwrap()),
            );
            let frf = FrequencyResponse::prepare(sys, &opts).unwrap();
            let count = if frf.path() == FrfPath::Hessenberg {
                20
            } else {
                1000
            };
            let id = BenchmarkId::new(
                format!("{name}/sweep-{}/{count}w/2t", frf.path().name()),
                format!("n={n}"),
            );
            g.bench_with_input(id, &frf, |b, f| {
                b.iter(|| sweep_on(f, &w[..count], 2, &pools))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, prepare, sweep, end_to_end, export_plants);
criterion_main!(benches);
