//! A tuning as a scenario runs it, end to end through the library's public API: example 1 of
//! the generic 5-blade helicopter (`scenarios/generic-5-blade-msa.toml`: four MSAs on the
//! gearbox struts, their four spring stiffnesses tuned by multi-start Nelder–Mead on J at
//! N_b/rev, then the harmonic response with the tuned values), on one thread.
//!
//! 1. `validate`: reading and validating the scenario (the structure plant built and exported,
//!    every device described).
//! 2. `run`: the run of the validated model (the plant's frequency response prepared, the
//!    devices built, the tuning, the harmonic analysis).
//!
//! The bench uses only `load_scenario` and `run`, so the same file measures any revision of the
//! library: docs/performance.md compares one revision with another in one session.
//!
//! Run: `cargo bench --bench tuning_run -- --warm-up-time 1 --measurement-time 3`.

use criterion::{Criterion, criterion_group, criterion_main};
use rotorvib_assembly::run::RunOptions;
use rotorvib_assembly::{load_scenario, run};
use std::hint::black_box;
use std::path::PathBuf;

fn bench(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/generic-5-blade-msa.toml");
    let text = std::fs::read_to_string(&file).expect("the scenario");
    let model = load_scenario(&file, &text).expect("a valid scenario");
    let opts = RunOptions {
        parallelism: rotorvib_ss::Parallelism::Sequential,
    };
    let out = run(&model, &opts).expect("runs");
    eprintln!(
        "tuning run: {} analyses, {} report items",
        out.summary.analyses.len(),
        out.report.len()
    );
    let mut group = c.benchmark_group("tuning_run");
    group.sample_size(10);
    group.bench_function("validate", |b| {
        b.iter(|| black_box(load_scenario(&file, &text).expect("a valid scenario")))
    });
    group.bench_function("run", |b| {
        b.iter(|| black_box(run(black_box(&model), &opts).expect("runs")))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
