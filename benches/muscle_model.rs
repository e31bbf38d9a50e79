//! One evaluation of the muscle arm's model (10 states, 6 controls): the
//! continuous `derivative` and `jacobians`, and the explicit-Euler `step`
//! and `jacobians` (dt = 0.01) that the ILQR stages call once per knot.
//!
//! Two sets of points, each timed as the mean over its points (criterion
//! reports the time of one call):
//! - `trajectory`: the 50 knots `(x_k, u_k)` of the default reach's
//!   solution (activations positive after the first knot);
//! - `random`: 64 seeded random states in the operating range (θ in
//!   [0, 3], θ̇ in [−5, 5], activations in [0.01, 1], so every `a > 0`
//!   branch and both signs of the muscle velocities run) with random
//!   controls in [0, 1].

use biomech_models::problems::{random_controls, MuscleArmReach};
use criterion::{criterion_group, criterion_main, Criterion};
use ilqr::core::{solve, ContinuousDynamics, Dynamics, Options};
use std::hint::black_box;
use std::time::{Duration, Instant};

const N: usize = 10;
const M: usize = 6;

/// Points `(x, u)` at which the model is evaluated.
type Points = Vec<(Vec<f64>, Vec<f64>)>;

/// Times `f` applied once to every point, per call.
fn per_call(
    c: &mut Criterion,
    group: &str,
    points: &[(Vec<f64>, Vec<f64>)],
    name: &str,
    mut f: impl FnMut(&[f64], &[f64]),
) {
    let mut g = c.benchmark_group(group);
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(3));
    g.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let start = Instant::now();
            for _ in 0..iters {
                for (x, u) in points {
                    f(black_box(x), black_box(u));
                }
            }
            start.elapsed() / points.len() as u32
        })
    });
    g.finish();
}

fn points() -> Vec<(&'static str, Points)> {
    let s = MuscleArmReach::default();
    let problem = s.problem().unwrap();
    let sol = solve(&problem, Some(&s.initial_controls()), &Options::default()).unwrap();
    let trajectory = (0..s.horizon)
        .map(|k| {
            (
                sol.states[k * N..(k + 1) * N].to_vec(),
                sol.controls[k * M..(k + 1) * M].to_vec(),
            )
        })
        .collect();
    let count = 64;
    let unit = random_controls(count * (N + M), 0.0, 1.0, 12);
    let random = unit
        .chunks_exact(N + M)
        .map(|r| {
            let mut x = vec![0.0; N];
            x[0] = 3.0 * r[0];
            x[1] = 3.0 * r[1];
            x[2] = -5.0 + 10.0 * r[2];
            x[3] = -5.0 + 10.0 * r[3];
            for i in 0..M {
                x[4 + i] = 0.01 + 0.99 * r[4 + i];
            }
            (x, r[N..].to_vec())
        })
        .collect();
    vec![("trajectory", trajectory), ("random", random)]
}

fn model(c: &mut Criterion) {
    let s = MuscleArmReach::default();
    let problem = s.problem().unwrap();
    let discrete = &problem.dynamics;
    let continuous = discrete.system();
    let mut xd = [0.0; N];
    let (mut fx, mut fu) = ([0.0; N * N], [0.0; N * M]);
    for (set, pts) in points() {
        let group = format!("muscle_model/{set}");
        per_call(c, &group, &pts, "derivative", |x, u| {
            continuous.derivative(x, u, &mut xd).unwrap();
            black_box(&xd);
        });
        per_call(c, &group, &pts, "jacobians", |x, u| {
            continuous.jacobians(x, u, &mut fx, &mut fu).unwrap();
            black_box((&fx, &fu));
        });
        per_call(c, &group, &pts, "euler_step", |x, u| {
            discrete.step(x, u, 0, &mut xd).unwrap();
            black_box(&xd);
        });
        per_call(c, &group, &pts, "euler_jacobians", |x, u| {
            discrete.jacobians(x, u, 0, &mut fx, &mut fu).unwrap();
            black_box((&fx, &fu));
        });
    }
}

criterion_group!(benches, model);
criterion_main!(benches);
