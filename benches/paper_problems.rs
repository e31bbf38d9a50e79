//! Table 1 in criterion: the full solve of each paper problem by each
//! method, from the default start.

use biomech_models::problems::{MuscleArmReach, PendulumSwingUp, TorqueArmReach};
use criterion::{criterion_group, criterion_main, Criterion};
use ilqr::core::{Cost, Dynamics, Method, Options, Problem, Solver};
use std::hint::black_box;
use std::time::Duration;

fn bench_problem<D: Dynamics, C: Cost>(
    c: &mut Criterion,
    name: &str,
    problem: &Problem<D, C>,
    u0: &[f64],
) {
    let mut group = c.benchmark_group(name);
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(2));
    for method in Method::DETERMINISTIC {
        let options = Options {
            method,
            max_iter: 3000,
            ..Options::default()
        };
        let mut solver = Solver::new(problem).expect("valid problem");
        group.bench_function(method.name(), |b| {
            b.iter(|| black_box(solver.solve(Some(u0), &options).expect("solve runs").cost))
        });
    }
    group.finish();
}

fn paper_problems(c: &mut Criterion) {
    let s = TorqueArmReach::default();
    bench_problem(
        c,
        "torque_arm",
        &s.problem().unwrap(),
        &s.initial_controls(),
    );
    let s = MuscleArmReach::default();
    bench_problem(
        c,
        "muscle_arm",
        &s.problem().unwrap(),
        &s.initial_controls(),
    );
    let s = PendulumSwingUp::default();
    bench_problem(c, "pendulum", &s.problem().unwrap(), &s.initial_controls());
}

criterion_group!(benches, paper_problems);
criterion_main!(benches);
