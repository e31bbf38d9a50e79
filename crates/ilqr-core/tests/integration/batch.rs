//! Batches: `solve_many` gives exactly the solutions of solving its starts
//! one by one, in any number of threads; seeded random starts are
//! reproducible and stay in their range; the summary agrees with the
//! solutions; bad starts are named and failures and stops reach the caller.

use crate::common;

use std::sync::atomic::{AtomicBool, Ordering};

use common::Pendulum;
use ilqr_core::{
    random_initial_controls, solve, solve_batch, solve_many, Batch, Bounds, ContinuousDynamics,
    Error, Euler, Job, Method, ModelError, ModelResult, ObserverAction, Options, Problem,
    QuadraticCost, Solution, Status,
};
use std::f64::consts::PI;

/// The pendulum swing-up with the torque bounded, so that random starts
/// land in different minima.
fn swing_up() -> Problem<Euler<Pendulum>, QuadraticCost> {
    let dt = 0.01;
    let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt).unwrap();
    Problem::new(Euler::new(Pendulum, dt).unwrap(), cost, vec![PI, 0.0], 150)
        .unwrap()
        .with_bounds(Bounds::new(vec![-6.0], vec![6.0]).unwrap())
        .unwrap()
}

/// Everything a solve computes (not its wall-clock times), bit for bit.
fn assert_same(a: &Solution, b: &Solution, what: &str) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.states), bits(&b.states), "{what}: states");
    assert_eq!(bits(&a.controls), bits(&b.controls), "{what}: controls");
    assert_eq!(bits(&a.gains), bits(&b.gains), "{what}: gains");
    assert_eq!(bits(&a.feedforward), bits(&b.feedforward), "{what}: k");
    assert_eq!(bits(&a.cost_history), bits(&b.cost_history), "{what}");
    assert_eq!(a.cost.to_bits(), b.cost.to_bits(), "{what}: cost");
    assert_eq!(
        a.gradient_norm.to_bits(),
        b.gradient_norm.to_bits(),
        "{what}"
    );
    assert_eq!((a.iterations, a.status), (b.iterations, b.status), "{what}");
    assert_eq!(a.evaluations, b.evaluations, "{what}: evaluations");
    let steps = |s: &Solution| s.trace.iter().map(|r| r.step.to_bits()).collect::<Vec<_>>();
    assert_eq!(steps(a), steps(b), "{what}: steps");
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

#[test]
fn a_batch_equals_its_solves_one_by_one_in_one_and_two_threads() {
    let problem = swing_up();
    let starts = random_initial_controls(&problem, 6, 11, None).unwrap();
    for method in [Method::Ilqr, Method::Ddp, Method::Cgd] {
        let options = Options {
            method,
            max_iter: 60,
            ..Options::default()
        };
        let one = pool(1).install(|| solve_many(&problem, &starts, &options).unwrap());
        let two = pool(2).install(|| solve_many(&problem, &starts, &options).unwrap());
        assert_eq!(one.solutions.len(), 6);
        for (i, u) in starts.iter().enumerate() {
            let alone = solve(&problem, Some(u), &options).unwrap();
            assert_same(
                &one.solutions[i],
                &alone,
                &format!("{method} start {i}, 1 thread"),
            );
            assert_same(
                &two.solutions[i],
                &alone,
                &format!("{method} start {i}, 2 threads"),
            );
        }
    }
}

#[test]
fn random_starts_are_seeded_in_range_and_prefix_stable() {
    let problem = swing_up();
    let a = random_initial_controls(&problem, 5, 3, None).unwrap();
    assert_eq!(a.len(), 5);
    assert!(a.iter().all(|u| u.len() == 150));
    assert!(a.iter().flatten().all(|u| (-6.0..6.0).contains(u)));
    // spread over the range, not stuck in a corner of it
    let mean = a.iter().flatten().sum::<f64>() / 750.0;
    assert!(mean.abs() < 0.5, "mean {mean}");
    assert!(a.iter().flatten().any(|&u| u > 5.0) && a.iter().flatten().any(|&u| u < -5.0));
    assert_eq!(a, random_initial_controls(&problem, 5, 3, None).unwrap());
    assert_eq!(
        a[..2],
        random_initial_controls(&problem, 2, 3, None).unwrap()[..]
    );
    // sequence i is seed + i's first sequence
    assert_eq!(
        a[1],
        random_initial_controls(&problem, 1, 4, None).unwrap()[0]
    );
    assert_ne!(a[0], a[1]);
    let r = random_initial_controls(&problem, 3, 3, Some((0.25, 0.5))).unwrap();
    assert!(r.iter().flatten().all(|u| (0.25..0.5).contains(u)));
    assert!(random_initial_controls(&problem, 0, 3, None)
        .unwrap()
        .is_empty());
}

#[test]
fn random_starts_per_control_use_each_controls_bounds() {
    let dynamics =
        ilqr_core::LinearDynamics::new(vec![1.0, 0.0, 0.0, 1.0], vec![1.0, 0.0, 0.0, 1.0], 2, 2)
            .unwrap();
    let cost = QuadraticCost::diagonal(&[1.0; 2], &[1.0; 2], &[1.0; 2], &[0.0; 2], 1.0).unwrap();
    let problem = Problem::new(dynamics, cost, vec![1.0; 2], 40)
        .unwrap()
        .with_bounds(Bounds::new(vec![-1.0, 10.0], vec![0.0, 20.0]).unwrap())
        .unwrap();
    let u = &random_initial_controls(&problem, 1, 9, None).unwrap()[0];
    assert!(u
        .chunks(2)
        .all(|c| (-1.0..0.0).contains(&c[0]) && (10.0..20.0).contains(&c[1])));
}

#[test]
fn random_starts_name_what_is_missing() {
    let dt = 0.01;
    let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt).unwrap();
    let unbounded =
        Problem::new(Euler::new(Pendulum, dt).unwrap(), cost, vec![PI, 0.0], 10).unwrap();
    for (range, says) in [
        (None, "no finite bounds"),
        (Some((1.0, 0.0)), "lo <= hi"),
        (Some((f64::NAN, 1.0)), "finite"),
        (Some((0.0, f64::INFINITY)), "finite"),
    ] {
        match random_initial_controls(&unbounded, 2, 0, range) {
            Err(Error::Invalid {
                what: "range",
                reason,
            }) => assert!(reason.contains(says), "{reason}"),
            other => panic!("{range:?}: {other:?}"),
        }
    }
    match random_initial_controls(&unbounded, usize::MAX, 0, Some((0.0, 1.0))) {
        Err(Error::Invalid { what: "count", .. }) => {}
        other => panic!("{:?}", other.map(|v| v.len())),
    }
}

#[test]
fn the_summary_agrees_with_the_solutions() {
    let problem = swing_up();
    let starts = random_initial_controls(&problem, 8, 5, None).unwrap();
    let batch = solve_many(&problem, &starts, &Options::default()).unwrap();
    let costs = batch.costs();
    let best = batch.best().unwrap();
    assert!(costs.iter().all(|&c| costs[best] <= c));
    let mut sorted = costs.clone();
    sorted.sort_by(f64::total_cmp);
    assert_eq!(batch.sorted_costs(), sorted);
    assert_eq!(batch.sorted_costs()[0], costs[best]);
    for rtol in [0.0, 1e-6, 1e-3, 0.5, 10.0] {
        let near = costs
            .iter()
            .filter(|&&c| c <= costs[best] + rtol * costs[best].abs())
            .count();
        assert_eq!(
            batch.fraction_within(rtol),
            near as f64 / 8.0,
            "rtol {rtol}"
        );
        assert_eq!(batch.within(rtol).iter().filter(|&&w| w).count(), near);
    }
    assert_eq!(batch.fraction_within(10.0), 1.0);
    assert!(batch.within(0.0)[best]);
    assert_eq!(
        batch.iterations(),
        batch
            .solutions
            .iter()
            .map(|s| s.iterations)
            .collect::<Vec<_>>()
    );
    // a non-finite cost is never the best
    let mut with_nan = Batch {
        solutions: batch.solutions.clone(),
    };
    with_nan.solutions[0].cost = f64::NAN;
    let b = with_nan.best().unwrap();
    assert_ne!(b, 0);
    assert!(!with_nan.within(1e-3)[0]);
    assert!(with_nan.sorted_costs().last().unwrap().is_nan());
}

#[test]
fn a_bad_start_is_named_by_its_index_before_any_solve() {
    let problem = swing_up();
    let mut starts = random_initial_controls(&problem, 4, 1, None).unwrap();
    starts[2].pop();
    match solve_many(&problem, &starts, &Options::default()) {
        Err(Error::Invalid {
            what: "u_inits",
            reason,
        }) => assert!(
            reason.contains("start 2") && reason.contains("length"),
            "{reason}"
        ),
        other => panic!("{:?}", other.map(|b| b.solutions.len())),
    }
    starts[2].push(f64::NAN);
    match solve_many(&problem, &starts, &Options::default()) {
        Err(Error::Invalid {
            what: "u_inits",
            reason,
        }) => assert!(
            reason.contains("start 2") && reason.contains("not finite"),
            "{reason}"
        ),
        other => panic!("{:?}", other.map(|b| b.solutions.len())),
    }
}

/// ẋ = u, failing with its own message when `fail` is set.
struct Failing {
    fail: Option<&'static str>,
}
impl ContinuousDynamics for Failing {
    fn state_dim(&self) -> usize {
        1
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn derivative(&self, _x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
        if let Some(m) = self.fail {
            return Err(ModelError::msg(m));
        }
        xd[0] = u[0];
        Ok(())
    }
}

#[test]
fn a_failing_job_fails_the_batch_with_the_first_error() {
    let problems: Vec<_> = [None, Some("second"), None, Some("fourth")]
        .into_iter()
        .map(|fail| {
            let cost = QuadraticCost::diagonal(&[1.0], &[1.0], &[1.0], &[1.0], 0.1).unwrap();
            Problem::new(
                Euler::new(Failing { fail }, 0.1).unwrap(),
                cost,
                vec![0.0],
                5,
            )
            .unwrap()
        })
        .collect();
    let jobs: Vec<_> = problems
        .iter()
        .map(|p| Job {
            problem: p,
            u_init: None,
        })
        .collect();
    for threads in [1, 2] {
        let r = pool(threads).install(|| {
            solve_batch(&jobs, &Options::default(), |_| {
                |_: &_| ObserverAction::Continue
            })
        });
        match r {
            Err(Error::Model(e)) => assert_eq!(e.to_string(), "second", "{threads} threads"),
            other => panic!("{:?}", other.map(|b| b.solutions.len())),
        }
    }
    // a sweep without the failing ones solves
    let ok = solve_batch(&[jobs[0], jobs[2]], &Options::default(), |_| {
        |_: &_| ObserverAction::Continue
    })
    .unwrap();
    assert!(ok.solutions.iter().all(|s| s.status.is_converged()));
}

#[test]
fn a_shared_stop_flag_stops_every_solve() {
    let problem = swing_up();
    let starts = random_initial_controls(&problem, 5, 2, None).unwrap();
    let jobs: Vec<_> = starts
        .iter()
        .map(|u| Job {
            problem: &problem,
            u_init: Some(u.as_slice()),
        })
        .collect();
    let stop = AtomicBool::new(false);
    let batch = pool(1)
        .install(|| {
            solve_batch(&jobs, &Options::default(), |i| {
                let stop = &stop;
                move |_: &_| {
                    if i == 0 {
                        stop.store(true, Ordering::Relaxed);
                    }
                    if stop.load(Ordering::Relaxed) {
                        ObserverAction::Stop
                    } else {
                        ObserverAction::Continue
                    }
                }
            })
        })
        .unwrap();
    for s in &batch.solutions {
        assert_eq!((s.status, s.iterations), (Status::Stopped, 1));
    }
}
