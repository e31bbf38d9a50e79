//! Sensitivities against the solve they differentiate, on the muscle arm's
//! default reach (10 states, 6 controls, 50 knots, controls bounded in
//! [0, 1]; those on a bound are held): the solve from the default initial
//! controls, the expansion at its solution (`Sensitivity::new`: Jacobians,
//! cost derivatives, the second derivatives contracted with the costates,
//! one backward pass to check the minimum), one VJP given the expansion
//! (one LQ solve) with the gradient of the cost's weights, and the two
//! together (what `ilqr.vjp` does per call). Issue 31's target: a VJP at
//! most 0.25× the solve.

use biomech_models::problems::MuscleArmReach;
use criterion::{criterion_group, criterion_main, Criterion};
use ilqr::core::sensitivity::Sensitivity;
use ilqr::core::{solve, Options};
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let setup = MuscleArmReach::default();
    let problem = setup.problem().unwrap();
    let u0 = setup.initial_controls();
    let options = Options::default();
    let solution = solve(&problem, Some(&u0), &options).unwrap();
    assert!(solution.status.is_converged(), "{:?}", solution.status);
    let sens = Sensitivity::new(&problem, &solution).unwrap();
    let n = problem.state_dim();
    let mut x_bar = vec![0.0; (setup.horizon + 1) * n];
    x_bar[setup.horizon * n] = 1.0; // the final shoulder angle
    let mut g = c.benchmark_group("sensitivity_muscle_arm");
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(5));
    g.bench_function("solve", |b| {
        b.iter(|| solve(black_box(&problem), Some(&u0), &options).unwrap())
    });
    g.bench_function("expansion", |b| {
        b.iter(|| Sensitivity::new(black_box(&problem), &solution).unwrap())
    });
    g.bench_function("vjp", |b| {
        b.iter(|| {
            let adjoint = sens.vjp(Some(black_box(&x_bar)), None, 1.0).unwrap();
            sens.gradient(&problem.cost, &adjoint).unwrap()
        })
    });
    g.bench_function("expansion_and_vjp", |b| {
        b.iter(|| {
            let sens = Sensitivity::new(black_box(&problem), &solution).unwrap();
            let adjoint = sens.vjp(Some(&x_bar), None, 1.0).unwrap();
            sens.gradient(&problem.cost, &adjoint).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
