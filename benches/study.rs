//! Design-study throughput on the shipped example, scenarios/generic-5-blade-tolerances.toml
//! (the generic helicopter, 138-state plant, four strut MSAs tuned on J):
//!
//! - `harmonic`: samples of `spring-tolerances` (four MSA springs drawn; the prepared plant is
//!   reused, each sample builds its devices and closes the loop at N_b/rev);
//! - `structural`: samples of `scatter` (springs, the four struts and the airframe beams drawn;
//!   each sample rebuilds the gearbox and the airframe's Craig–Bampton reduction, assembles,
//!   exports and prepares the plant, then the harmonic response);
//! - `retuned`: samples of `scatter-retuned` (as `structural`, then the four springs re-tuned);
//!
//! each on 1 and 2 threads, a batch of samples per iteration (samples per second = batch /
//! median). Run: `cargo bench --bench study -- --warm-up-time 1 --measurement-time 3`;
//! docs/performance.md holds the medians.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rotorvib_assembly::load_scenario;
use rotorvib_assembly::study::study_plan;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/generic-5-blade-tolerances.toml");
    let model = load_scenario(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut g = c.benchmark_group("study");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(3));
    for (label, study, batch) in [
        ("harmonic", "spring-tolerances", 16),
        ("structural", "scatter", 4),
        ("retuned", "scatter-retuned", 4),
    ] {
        let plan = study_plan(&model, study).unwrap();
        for threads in [1, 2] {
            g.bench_with_input(
                BenchmarkId::new(format!("{label}/{batch}-samples"), threads),
                &threads,
                |b, &t| b.iter(|| black_box(plan.run_samples(0..batch, t).unwrap())),
            );
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
