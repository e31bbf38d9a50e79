#![allow(clippy::needless_range_loop)]
//! Regression tests for the defects fuzzing found: no false "converged",
//! no hang, no abort, and clear errors — each case for every method.

use crate::common;

use std::sync::mpsc;
use std::time::Duration;

use common::{box_qp_reference, row_major, Lq, NanJacobian};
use ilqr_core::{
    Bounds, Cost, Dynamics, Error, LinearDynamics, Method, ModelResult, Options, Problem,
    QuadraticCost, Solution, Solver, Status,
};
use nalgebra::{DMatrix, DVector};

/// Solves on another thread and fails the test if that takes longer than
/// `limit`: a hang is a failure, not a stuck test run.
fn solve_within<D, C>(problem: Problem<D, C>, options: Options, limit: Duration) -> Solution
where
    D: Dynamics + Send + 'static,
    C: Cost + Send + 'static,
{
    let (tx, rx) = mpsc::channel();
    let method = options.method;
    std::thread::spawn(move || {
        let sol = Solver::new(problem).unwrap().solve(None, &options);
        let _ = tx.send(sol);
    });
    match rx.recv_timeout(limit) {
        Ok(sol) => sol.unwrap(),
        Err(_) => panic!("{method}: no answer within {limit:?}"),
    }
}

fn options(method: Method) -> Options {
    Options {
        method,
        max_iter: 500,
        ..Options::default()
    }
}

/// Item 1: a tiny negative bound beside the starting control made the box
/// QP return no step, and the solve stopped at iteration 0 as "converged".
#[test]
fn a_bound_next_to_the_start_is_no_convergence() {
    let lq = Lq {
        n: 2,
        m: 3,
        horizon: 2,
        a: vec![DMatrix::zeros(2, 2); 2],
        b: vec![DMatrix::from_row_slice(2, 3, &[-0.8566, 0.0, 2.0, 1.9286, 0.0, 0.0]); 2],
        q: DMatrix::from_row_slice(2, 2, &[3.8182, -3.9080, -3.9080, 4.0]),
        r: DMatrix::from_row_slice(
            3,
            3,
            &[
                1.1248, 0.0794, -0.7513, 0.0794, 0.7705, -0.0340, -0.7513, -0.0340, 1.1636,
            ],
        ),
        qf: DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 2.07]),
        target: DVector::from_vec(vec![-2.0222, -4.8726]),
        x0: DVector::from_vec(vec![-2.6456, -2.6456]),
        dt: 1.0,
    };
    let inf = f64::INFINITY;
    let (lower, upper) = (vec![-1e-30, -1.5, -1.5], vec![inf; 3]);
    let problem = common::to_problem(&lq)
        .with_bounds(Bounds::new(lower.clone(), upper).unwrap())
        .unwrap();
    // the dense reference: the condensed QP over the box, by projected
    // gradient (all three controls share one box at both steps)
    let c = lq.condense();
    let j_ref = dense_box_cost(&problem, &c.h_mat, &c.g_vec, &lower);
    assert!((j_ref - 41.8474983320607).abs() < 1e-6, "{j_ref}");
    for method in Method::ALL {
        let sol = Solver::new(&problem)
            .unwrap()
            .solve(None, &options(method))
            .unwrap();
        if sol.status.is_converged() {
            assert!(
                (sol.cost - j_ref).abs() <= 1e-7 * j_ref,
                "{method}: {:?} at {} (optimum {j_ref})",
                sol.status,
                sol.cost
            );
        }
        if method != Method::IlqrPaper {
            // the Newton-type methods and CGD now solve it
            assert!(sol.status.is_converged(), "{method}: {:?}", sol.status);
        }
    }
}

/// The cost at the box-QP optimum of a condensed LQ with per-component
/// lower bounds `lower` repeated at every step (upper bounds infinite).
fn dense_box_cost(
    problem: &Problem<LinearDynamics, QuadraticCost>,
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    lower: &[f64],
) -> f64 {
    // shift each component by its bound so that one scalar box serves
    let m = lower.len();
    let shift = DVector::from_fn(g.len(), |i, _| lower[i % m]);
    let g_shift = g + h * &shift;
    let v = box_qp_reference(h, &g_shift, 0.0, f64::INFINITY);
    let u: Vec<f64> = v.iter().zip(shift.iter()).map(|(a, b)| a + b).collect();
    problem.rollout(&u).unwrap().cost
}

fn double_integrator() -> LinearDynamics {
    LinearDynamics::new(vec![1.0, 0.1, 0.0, 1.0], vec![0.0, 0.1], 2, 1).unwrap()
}

fn lq_cost() -> QuadraticCost {
    QuadraticCost::diagonal(&[1.0, 1.0], &[0.1], &[10.0, 10.0], &[1.0, 0.0], 0.1).unwrap()
}

/// Items 2 and 3: NaN in a Jacobian was reported as converged (gradient
/// norm 0), with NaN gains; ODE hung on it.
#[test]
fn nan_derivatives_end_non_finite_with_a_finite_result() {
    for in_a in [false, true] {
        for method in Method::ALL {
            // entry 1 of [A B] is A's (0, 1); entry 4 is B's (0, 0)
            let dynamics = NanJacobian {
                inner: double_integrator(),
                knot: None,
                entry: if in_a { 1 } else { 4 },
            };
            let problem = Problem::new(dynamics, lq_cost(), vec![0.0, 0.0], 20).unwrap();
            let initial = problem.rollout(&[0.0; 20]).unwrap().cost;
            let sol = solve_within(problem, options(method), Duration::from_secs(20));
            assert_eq!(sol.status, Status::NonFinite, "{method}, NaN in A: {in_a}");
            assert!(sol.cost.is_finite() && sol.cost <= initial, "{method}");
            assert!(
                sol.gains.iter().all(|k| k.is_finite()),
                "{method}: NaN gains"
            );
            assert!(sol.controls.iter().all(|u| u.is_finite()), "{method}");
        }
    }
}

/// Item 4: a huge `mu_init` gave a zero step and "converged" at iteration 0.
#[test]
fn mu_init_above_mu_max_is_an_error() {
    let problem = Problem::new(double_integrator(), lq_cost(), vec![0.0, 0.0], 20).unwrap();
    let options = Options {
        mu_init: 1e300,
        ..Options::default()
    };
    match Solver::new(&problem).unwrap().solve(None, &options) {
        Err(Error::Invalid {
            what: "mu_init", ..
        }) => {}
        other => panic!("{other:?}"),
    }
    // a large μ within range does not fake convergence either
    let options = Options {
        mu_init: 1e9,
        ..Options::default()
    };
    let sol = Solver::new(&problem)
        .unwrap()
        .solve(None, &options)
        .unwrap();
    let optimum = Solver::new(&problem)
        .unwrap()
        .solve(None, &Options::default())
        .unwrap();
    assert!(sol.status.is_converged(), "{:?}", sol.status);
    assert!((sol.cost - optimum.cost).abs() <= 1e-9 * optimum.cost);
}

/// Item 5: ODE with `max_iter = 0` returned other controls at a higher
/// cost; no method may end above its initial cost.
#[test]
fn no_method_returns_more_than_its_initial_cost() {
    let problem = Problem::new(double_integrator(), lq_cost(), vec![0.0, 0.0], 30).unwrap();
    let u0: Vec<f64> = (0..30).map(|k| (k as f64 * 0.7).sin()).collect();
    let initial = problem.rollout(&u0).unwrap().cost;
    for method in Method::ALL {
        for max_iter in [0, 1, 2, 500] {
            let options = Options {
                method,
                max_iter,
                ..Options::default()
            };
            let sol = Solver::new(&problem)
                .unwrap()
                .solve(Some(&u0), &options)
                .unwrap();
            assert!(sol.cost <= initial, "{method}, max_iter {max_iter}");
            if max_iter == 0 {
                assert_eq!(sol.controls, u0, "{method}");
                assert_eq!(sol.cost, initial, "{method}");
                assert_eq!(sol.status, Status::MaxIterations, "{method}");
            }
            let j = problem.rollout(&sol.controls).unwrap().cost;
            assert!((j - sol.cost).abs() <= 1e-12 * j, "{method}");
        }
    }
}

/// A cost unbounded below: `−|u|²` plus a terminal term.
struct Unbounded;
impl Cost for Unbounded {
    fn running(&self, _x: &[f64], u: &[f64], _k: usize) -> ModelResult<f64> {
        Ok(-u[0] * u[0])
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        Ok(x[0] * x[0])
    }
}

/// Item 6: a cost unbounded below ended "converged" at −1.8e308.
#[test]
fn a_cost_unbounded_below_is_not_convergence() {
    for method in Method::ALL {
        let problem = Problem::new(double_integrator(), Unbounded, vec![0.0, 0.0], 10).unwrap();
        let u0 = vec![0.5; 10];
        let options = Options {
            method,
            max_iter: 5000,
            ..Options::default()
        };
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let sol = Solver::new(&problem).unwrap().solve(Some(&u0), &options);
            let _ = tx.send(sol);
        });
        let sol = rx
            .recv_timeout(Duration::from_secs(30))
            .unwrap_or_else(|_| panic!("{method}: no answer"))
            .unwrap();
        assert!(!sol.status.is_converged(), "{method}: {:?}", sol.status);
        assert!(
            matches!(
                sol.status,
                Status::Unbounded
                    | Status::NonFinite
                    | Status::NoDescent
                    | Status::Diverged
                    | Status::MaxIterations
                    | Status::Stalled
            ),
            "{method}: {:?}",
            sol.status
        );
    }
    // ILQR and CGD descend until the cost overflows
    for method in [Method::Ilqr, Method::Cgd] {
        let problem = Problem::new(double_integrator(), Unbounded, vec![0.0, 0.0], 10).unwrap();
        let options = Options {
            method,
            max_iter: 5000,
            ..Options::default()
        };
        let sol = Solver::new(&problem)
            .unwrap()
            .solve(Some(&[0.5; 10]), &options)
            .unwrap();
        assert_eq!(sol.status, Status::Unbounded, "{method}");
    }
}

/// Item 7: a horizon too long for the memory aborted the process.
#[test]
fn a_horizon_too_long_for_the_memory_is_an_error_naming_it() {
    for horizon in [usize::MAX / 2, 10_000_000_000] {
        let problem =
            Problem::new(double_integrator(), lq_cost(), vec![0.0, 0.0], horizon).unwrap();
        match Solver::new(problem) {
            Err(Error::Invalid {
                what: "horizon",
                reason,
            }) => assert!(reason.contains(&horizon.to_string()), "{reason}"),
            other => panic!("horizon {horizon}: {other:?}"),
        }
    }
}

/// Item 10 (core part): bounds no control satisfies, an accept ratio no
/// step meets, NaN controls in a rollout.
#[test]
fn values_that_cannot_work_are_rejected() {
    let inf = f64::INFINITY;
    for (lo, hi) in [(inf, inf), (-inf, -inf), (1e300, inf), (-1.0, 1e200)] {
        assert!(
            matches!(Bounds::new(vec![lo], vec![hi]), Err(Error::Invalid { .. })),
            "({lo}, {hi})"
        );
    }
    assert!(Bounds::new(vec![-1e150], vec![1e150]).is_ok());
    let options = Options {
        accept_ratio: 2.0,
        ..Options::default()
    };
    assert!(matches!(
        options.validate(),
        Err(Error::Invalid {
            what: "accept_ratio",
            ..
        })
    ));
    let problem = Problem::new(double_integrator(), lq_cost(), vec![0.0, 0.0], 3).unwrap();
    assert!(matches!(
        problem.rollout(&[0.0, f64::NAN, 0.0]),
        Err(Error::NonFinite {
            what: "u",
            index: 1,
            ..
        })
    ));
    let _ = row_major(&DMatrix::<f64>::zeros(1, 1));
}
