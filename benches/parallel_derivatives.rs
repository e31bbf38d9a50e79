//! The linearisation (all knots' Jacobians and cost derivatives, one
//! `IterationStages::linearize`) sequential and through `Parallel` on
//! rayon pools of 1 and 2 threads, for the muscle arm at several horizons
//! (to find the horizon from which splitting pays: `Parallel`'s
//! `DEFAULT_MIN_KNOTS`) and two LQ problems; then whole muscle-arm solves.
//!
//! `cargo bench --bench parallel_derivatives -- --warm-up-time 1 --measurement-time 3`

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ilqr::bench_problems::{lq_problem, parallel};
use ilqr::core::{stages::IterationStages, Cost, Dynamics, Options, Parallel, Problem, Solver};
use ilqr::models::problems::MuscleArmReach;

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a rayon pool")
}

/// `iters` linearisations of `problem` at `u`, timed inside `pool`.
fn linearize_in<D: Dynamics + Sync, C: Cost + Sync>(
    pool: &rayon::ThreadPool,
    problem: &Problem<D, C>,
    u: &[f64],
    iters: u64,
) -> Duration {
    let mut st = IterationStages::new(problem, u, Options::default()).expect("stages");
    pool.install(|| {
        let t = Instant::now();
        for _ in 0..iters {
            st.linearize().expect("linearize");
        }
        t.elapsed()
    })
}

fn bench_linearize<D: Dynamics + Sync, C: Cost + Sync>(
    c: &mut Criterion,
    name: &str,
    problem: &Problem<D, C>,
    u: &[f64],
) {
    let mut group = c.benchmark_group(format!("linearize/{name}"));
    let one = pool(1);
    group.bench_function("sequential", |b| {
        b.iter_custom(|iters| linearize_in(&one, problem, u, iters))
    });
    let par = parallel(problem, 1);
    for threads in [1, 2] {
        let p = pool(threads);
        group.bench_function(BenchmarkId::new("parallel", threads), |b| {
            b.iter_custom(|iters| linearize_in(&p, &par, u, iters))
        });
    }
    group.finish();
}

fn linearize(c: &mut Criterion) {
    for horizon in [8, 16, 32, 50] {
        let reach = MuscleArmReach {
            horizon,
            ..MuscleArmReach::default()
        };
        let problem = reach.problem().expect("muscle arm");
        bench_linearize(
            c,
            &format!("muscle_N{horizon}"),
            &problem,
            &reach.initial_controls(),
        );
    }
    for (n, m, horizon) in [(10, 6, 500), (50, 20, 100)] {
        let problem = lq_problem(n, m, horizon).expect("lq problem");
        bench_linearize(
            c,
            &format!("lq_n{n}_m{m}_N{horizon}"),
            &problem,
            &vec![0.0; horizon * m],
        );
    }
}

/// Whole muscle-arm solves (N = 50, default options).
fn solve(c: &mut Criterion) {
    let reach = MuscleArmReach::default();
    let problem = reach.problem().expect("muscle arm");
    let u0 = reach.initial_controls();
    let opts = Options::default();
    let mut group = c.benchmark_group("solve/muscle_N50");
    group.sample_size(20);
    let one = pool(1);
    let mut seq = Solver::new(&problem).expect("solver");
    group.bench_function("sequential", |b| {
        b.iter(|| one.install(|| seq.solve(Some(&u0), &opts).expect("solve").cost))
    });
    let par = parallel(&problem, Parallel::<()>::DEFAULT_MIN_KNOTS);
    for threads in [1, 2] {
        let p = pool(threads);
        let mut solver = Solver::new(&par).expect("solver");
        group.bench_function(BenchmarkId::new("parallel", threads), |b| {
            b.iter(|| p.install(|| solver.solve(Some(&u0), &opts).expect("solve").cost))
        });
    }
    group.finish();
}

criterion_group!(benches, linearize, solve);
criterion_main!(benches);
