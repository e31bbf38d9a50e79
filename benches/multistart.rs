//! 100 seeded random starts on the muscle arm (default ILQR): solved one by
//! one, and by `solve_many` on rayon pools of 1 and 2 threads. The three
//! give bit-identical solutions (tests/integration/batch.rs in ilqr-core); this measures
//! what the threads buy and what the batch costs over a plain loop.
//!
//! `cargo bench --bench multistart -- --warm-up-time 1 --measurement-time 20`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ilqr::core::{random_initial_controls, solve, solve_many, Options};
use ilqr::models::problems::MuscleArmReach;

const STARTS: usize = 100;

fn bench(c: &mut Criterion) {
    let problem = MuscleArmReach::default().problem().expect("muscle arm");
    let starts = random_initial_controls(&problem, STARTS, 0, None).expect("starts");
    let options = Options::default();
    let mut group = c.benchmark_group("multistart/muscle_100");
    group.sample_size(10);
    group.bench_function("serial_loop", |b| {
        b.iter(|| {
            starts
                .iter()
                .map(|u| solve(&problem, Some(u), &options).expect("solve").cost)
                .sum::<f64>()
        })
    });
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a rayon pool");
        group.bench_function(BenchmarkId::new("solve_many", threads), |b| {
            b.iter(|| pool.install(|| solve_many(&problem, &starts, &options).expect("batch")))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
