//! The loop-closure kernel of rotorvib-ss on the tuning engine's case: 10 device terminals
//! (four two-terminal MSAs and a two-terminal mast absorber), 10 force channels, 30 performance
//! sensors, one load case.
//!
//! 1. `kernel`: one closure on cached blocks (scatter five 2 × 2 device matrices into
//!    `I + G_yu K`, LU, the ill-posedness estimate, y and z), with the caller's scratch.
//! 2. `kernel_without_devices`: the open-loop copy, the floor of any closure.
//! 3. `dense_baseline`: the same loop as a plain dense computation with faer (form K, `I + G_yu K`
//!    by a matrix product, `partial_piv_lu`, solve, z), allocating as it goes.
//!
//! Run: `cargo bench --bench loop_closure -- --warm-up-time 1 --measurement-time 3`.

use criterion::{Criterion, criterion_group, criterion_main};
use faer::linalg::solvers::Solve;
use faer::{Mat, c64};
use rotorvib_ss::synth::SplitMix64;
use rotorvib_ss::{ClosureScratch, LoopBlocks, LoopCache};
use std::hint::black_box;

const NZ: usize = 30;
const NY: usize = 10;
const NW: usize = 6;

fn random(rng: &mut SplitMix64, r: usize, c: usize) -> Mat<c64> {
    Mat::from_fn(r, c, |_, _| c64::new(rng.normal(), rng.normal()) * 1e-3)
}

fn bench(c: &mut Criterion) {
    let mut rng = SplitMix64::new(11);
    let blocks = LoopBlocks {
        gzw: random(&mut rng, NZ, NW),
        gzu: random(&mut rng, NZ, NY),
        gyw: random(&mut rng, NY, NW),
        gyu: random(&mut rng, NY, NY),
    };
    let loads = random(&mut rng, NW, 1);
    let devices: Vec<(Mat<c64>, [usize; 2])> = (0..5)
        .map(|d| {
            let k = Mat::from_fn(2, 2, |i, j| {
                c64::new(if i == j { 800.0 } else { -300.0 }, 15.0 * (d + 1) as f64)
            });
            (k, [2 * d, 2 * d + 1])
        })
        .collect();
    let cache = LoopCache::from_displacement_blocks(&blocks, loads.as_ref(), 157.08)
        .expect("consistent blocks");
    let mut scratch = ClosureScratch::for_cache(&cache);

    let mut group = c.benchmark_group("loop_closure");
    group.bench_function("kernel", |b| {
        b.iter(|| {
            let mut closing = cache.begin(&mut scratch);
            for (k, t) in &devices {
                closing
                    .add_device(black_box(k.as_ref()), t, t)
                    .expect("valid ties");
            }
            let out = closing.finish().expect("well-posed");
            black_box(out.z(0)[0])
        })
    });
    group.bench_function("kernel_without_devices", |b| {
        b.iter(|| {
            let out = cache.begin(&mut scratch).finish().expect("open loop");
            black_box(out.z(0)[0])
        })
    });
    group.bench_function("dense_baseline", |b| {
        b.iter(|| {
            let mut k = Mat::<c64>::zeros(NY, NY);
            for (kd, t) in &devices {
                for a in 0..2 {
                    for c in 0..2 {
                        k[(t[a], t[c])] += kd[(a, c)];
                    }
                }
            }
            let lhs = Mat::<c64>::identity(NY, NY) + &blocks.gyu * &k;
            let y = lhs.partial_piv_lu().solve(&blocks.gyw * &loads);
            let z = &blocks.gzw * &loads - &blocks.gzu * (&k * &y);
            black_box(z[(0, 0)])
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
