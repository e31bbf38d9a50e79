//! One warm-started receding-horizon step (`Mpc::step`) on the paper's
//! torque arm and muscle arm (N = 50, dt = 0.01), against a cold solve of
//! the same 50-step problem.
//!
//! The closed loop is that of `tests/integration/mpc_models.rs`: the plant is the
//! planning model with +1 rad/s of elbow velocity after step 20. Outside
//! the timing (`iter_batched`, one fresh controller per measured step) a
//! controller solves from the default initial controls at step 0 and runs
//! the kicked closed loop up to the measured step, whose call
//! `step(x, t)` on the plant's state is what is timed:
//!
//! - `kick`: t = 21, the first step after the kick, 1 rad/s away from the
//!   plan: the hardest step of the loop (all its iterations, 1 or 3, and
//!   the longest line search);
//! - `t30`: t = 30, nine re-plans later, a typical step (with one iteration
//!   per step the plant's state is the plan's prediction, and the re-solve
//!   goes on improving an unconverged plan; the shrinking window may find
//!   it converged and do 0 iterations).
//!
//! Windows: `receding` plans 50 steps ahead at every step (the issue's
//! "horizon 50"), `shrinking` the rest of the movement (29 knots at t = 21,
//! 20 at t = 30). The cold solve is `ilqr_core::solve` from the default
//! initial controls, to convergence (the first step of every loop).
//! `examples/mpc_timing.rs` reports every step's time of whole loops.
//!
//! `cargo bench -j2 --bench mpc`

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use ilqr::core::mpc::{Horizon, Mpc, MpcOptions};
use ilqr::core::{solve, Cost, Dynamics, Options, Problem};
use ilqr::models::problems::{MuscleArmReach, TorqueArmReach};
use std::hint::black_box;
use std::time::Duration;

/// The step whose state gets the kick (the perturbation after step 20 of
/// the tests lands in x[21]).
const KICK_AT: usize = 21;

/// A controller that has run the kicked closed loop through step `at − 1`,
/// and the plant's state at step `at`.
fn loop_until<'a, D: Dynamics, C: Cost>(
    problem: &'a Problem<D, C>,
    options: &MpcOptions,
    at: usize,
) -> (Mpc<&'a D, &'a C>, Vec<f64>) {
    let n = problem.state_dim();
    let mut mpc = Mpc::new(problem, options.clone()).expect("valid controller");
    let mut x = problem.x0.clone();
    let mut next = vec![0.0; n];
    for t in 0..at {
        let u = mpc.step(&x, t).expect("step").to_vec();
        problem
            .dynamics
            .step(&x, &u, t, &mut next)
            .expect("plant step");
        x.copy_from_slice(&next);
        if t + 1 == KICK_AT {
            x[3] += 1.0; // elbow velocity
        }
    }
    (mpc, x)
}

fn bench_arm<D: Dynamics, C: Cost>(
    c: &mut Criterion,
    name: &str,
    problem: &Problem<D, C>,
    u_init: &[f64],
) {
    let mut group = c.benchmark_group(format!("mpc/{name}"));
    // the setup (a cold solve and up to 30 steps) dominates the wall time
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(2));
    for (label, horizon) in [
        ("receding", Horizon::Receding),
        ("shrinking", Horizon::Shrinking),
    ] {
        for max_iter in [1, 3] {
            let options = MpcOptions {
                initial_controls: Some(u_init.to_vec()),
                horizon,
                solver: Options {
                    max_iter,
                    ..MpcOptions::default().solver
                },
                ..MpcOptions::default()
            };
            for (step, at) in [("kick", KICK_AT), ("t30", 30)] {
                group.bench_function(
                    BenchmarkId::new(format!("{label}_{step}"), format!("{max_iter}_iter")),
                    |b| {
                        b.iter_batched(
                            || loop_until(problem, &options, at),
                            |(mut mpc, x)| {
                                black_box(mpc.step(&x, at).expect("step")[0]);
                                mpc
                            },
                            BatchSize::PerIteration,
                        )
                    },
                );
            }
        }
    }
    let options = Options::default();
    group.bench_function("cold_solve", |b| {
        b.iter(|| black_box(solve(problem, Some(u_init), &options).expect("solve").cost))
    });
    group.finish();
}

fn mpc(c: &mut Criterion) {
    let s = TorqueArmReach::default();
    bench_arm(
        c,
        "torque_arm",
        &s.problem().expect("torque arm"),
        &s.initial_controls(),
    );
    let s = MuscleArmReach::default();
    bench_arm(
        c,
        "muscle_arm",
        &s.problem().expect("muscle arm"),
        &s.initial_controls(),
    );
}

criterion_group!(benches, mpc);
criterion_main!(benches);
