#![allow(clippy::needless_range_loop)]
//! One test set that every method of `Method::ALL` passes: the LQ optimum
//! of an independent dense solve, bounds held exactly at the box-QP
//! optimum, accepted costs that never increase, stopping by the observer,
//! and evaluation counts equal to the calls the model really saw.
//! (Allocation counts are in `allocations.rs`, which needs its own global
//! allocator.)

use crate::common;

use std::cell::Cell;

use common::{
    bounded_double_integrator, box_qp_reference, dense_reference, random_lq, rel_err, to_problem,
    Pendulum, Rng,
};
use ilqr_core::{
    Cost, Dynamics, Euler, Evaluations, Hessians, IterationRecord, LinearDynamics, Method,
    ModelResult, ObserverAction, Options, Problem, QuadraticCost, Solution, Solver, Status,
};

fn options(method: Method) -> Options {
    Options {
        method,
        max_iter: 3000,
        ..Options::default()
    }
}

/// The paper's pendulum swing-up over 1 s.
fn swing_up() -> Problem<Euler<Pendulum>, QuadraticCost> {
    let dt = 0.01;
    let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt).unwrap();
    let x0 = vec![std::f64::consts::PI, 0.0];
    Problem::new(Euler::new(Pendulum, dt).unwrap(), cost, x0, 100).unwrap()
}

/// The costs of the accepted iterations never increase (methods whose every
/// step is a descent step, and every method on an LQ problem).
fn assert_monotone(name: &str, method: Method, sol: &Solution) {
    let mut last = sol.cost_history[0];
    for r in sol.trace.iter().filter(|r| r.accepted) {
        assert!(
            r.cost <= last,
            "{name}, {method}: iteration {} raised the cost {last} → {}",
            r.iteration,
            r.cost
        );
        last = r.cost;
    }
}

#[test]
fn every_method_reaches_the_dense_lq_optimum() {
    let mut rng = Rng::new(2024);
    for &(n, m, horizon, tv) in &[(2, 1, 30, false), (4, 2, 20, true), (6, 3, 25, false)] {
        let lq = random_lq(&mut rng, n, m, horizon, tv);
        let problem = to_problem(&lq);
        let (x_ref, u_ref) = dense_reference(&lq);
        let u_init = rng.vec(horizon * m, -1.0, 1.0);
        for method in Method::ALL {
            let sol = Solver::new(&problem)
                .unwrap()
                .solve(Some(&u_init), &options(method))
                .unwrap();
            let name = format!("LQ ({n}, {m}, {horizon})");
            assert!(
                sol.status.is_converged(),
                "{name}, {method}: {:?}",
                sol.status
            );
            // CGD converges linearly and may stop on the cost change, whose
            // tolerance 1e-12 leaves an error in u of order √1e-12 times the
            // conditioning; the Newton-type methods reach rounding
            let tol = if method == Method::Cgd { 1e-4 } else { 1e-9 };
            let (eu, ex) = (rel_err(&sol.controls, &u_ref), rel_err(&sol.states, &x_ref));
            assert!(
                eu < tol && ex < tol,
                "{name}, {method}: u {eu:e}, x {ex:e} ({:?}, {} iterations)",
                sol.status,
                sol.iterations
            );
            assert_monotone(&name, method, &sol);
            // the reported cost is the cost of the reported controls
            let j = problem.rollout(&sol.controls).unwrap().cost;
            assert!((j - sol.cost).abs() <= 1e-12 * j, "{name}, {method}");
            assert_eq!(sol.cost_history.len(), sol.iterations + 1);
            assert_eq!(sol.trace.len(), sol.iterations);
        }
    }
}

#[test]
fn every_method_holds_the_bounds_exactly() {
    let (lq, problem) = bounded_double_integrator();
    let c = lq.condense();
    let u_ref = box_qp_reference(&c.h_mat, &c.g_vec, -1.0, 1.0);
    let j_ref = problem.rollout(&u_ref).unwrap().cost;
    for method in Method::ALL {
        let sol = Solver::new(&problem)
            .unwrap()
            .solve(None, &options(method))
            .unwrap();
        assert!(
            sol.controls.iter().all(|u| (-1.0..=1.0).contains(u)),
            "{method}"
        );
        // never below the box optimum: the controls are feasible
        assert!(sol.cost >= j_ref * (1.0 - 1e-9), "{method}: {}", sol.cost);
        if method == Method::IlqrPaper {
            // only clips u + δu, no line search: may stall short of the
            // optimum, its cost changing by rounding (documented)
            continue;
        }
        assert_monotone("bounded LQ", method, &sol);
        assert!(sol.status.is_converged(), "{method}: {:?}", sol.status);
        let e = rel_err(&sol.controls, &u_ref);
        assert!(e < 1e-5, "{method}: {e:e}");
    }
}

#[test]
fn descent_methods_never_raise_the_cost_on_a_nonlinear_problem() {
    let problem = swing_up();
    for method in Method::ALL {
        let sol = Solver::new(&problem)
            .unwrap()
            .solve(None, &options(method))
            .unwrap();
        // the paper's variant and ODE take full (Newton) steps that may
        // raise the cost; the others are descent methods
        if matches!(method, Method::IlqrPaper | Method::Ode) {
            continue;
        }
        assert_monotone("pendulum", method, &sol);
        assert!(sol.cost <= sol.cost_history[0], "{method}");
    }
}

#[test]
fn every_method_stops_when_the_observer_says_so() {
    let mut rng = Rng::new(5);
    let lq = random_lq(&mut rng, 3, 2, 20, false);
    let pendulum = swing_up();
    for method in Method::ALL {
        for stop_after in [1, 2] {
            let mut seen = 0;
            let mut stop = |_: &IterationRecord| {
                seen += 1;
                if seen == stop_after {
                    ObserverAction::Stop
                } else {
                    ObserverAction::Continue
                }
            };
            let sol = Solver::new(&pendulum)
                .unwrap()
                .solve_with_observer(None, &options(method), &mut stop)
                .unwrap();
            assert_eq!(sol.status, Status::Stopped, "{method}");
            assert_eq!(sol.iterations, stop_after, "{method}");
            assert_eq!(seen, stop_after, "{method}");
            let j = pendulum.rollout(&sol.controls).unwrap().cost;
            assert!((j - sol.cost).abs() <= 1e-12 * j, "{method}");
            assert!(sol.gains.iter().any(|k| *k != 0.0), "{method}: no gains");
        }
        // on an LQ problem a stop after one iteration keeps that iteration's
        // (optimal) result for the one-step methods
        let problem = to_problem(&lq);
        let sol = Solver::new(&problem)
            .unwrap()
            .solve_with_observer(None, &options(method), &mut |_: &IterationRecord| {
                ObserverAction::Stop
            })
            .unwrap();
        assert_eq!(
            (sol.status, sol.iterations),
            (Status::Stopped, 1),
            "{method}"
        );
    }
}

/// Dynamics that count their own calls, independently of the solver.
struct Counting<D> {
    inner: D,
    steps: Cell<usize>,
    jacobians: Cell<usize>,
    second: Cell<usize>,
}

fn bump(c: &Cell<usize>) {
    c.set(c.get() + 1);
}

impl<D: Dynamics> Dynamics for Counting<D> {
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.inner.control_dim()
    }
    fn step(&self, x: &[f64], u: &[f64], k: usize, out: &mut [f64]) -> ModelResult<()> {
        bump(&self.steps);
        self.inner.step(x, u, k, out)
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        bump(&self.jacobians);
        self.inner.jacobians(x, u, k, a, b)
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        bump(&self.second);
        self.inner.second_derivatives(x, u, k, w, out)
    }
}

/// A cost that counts its own calls.
struct CountingCost {
    inner: QuadraticCost,
    values: Cell<usize>,
    derivatives: Cell<usize>,
}

impl Cost for CountingCost {
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        bump(&self.values);
        self.inner.running(x, u, k)
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        bump(&self.values);
        self.inner.terminal(x)
    }
    fn running_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        bump(&self.derivatives);
        self.inner.running_derivatives(x, u, k, lx, lu, hess)
    }
    fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
        bump(&self.derivatives);
        self.inner.terminal_derivatives(x, vx, vxx)
    }
    fn steps(&self) -> Option<usize> {
        self.inner.steps()
    }
}

#[test]
fn evaluation_counts_are_exact() {
    let mut rng = Rng::new(77);
    let lq = random_lq(&mut rng, 2, 1, 5, false);
    let plain = to_problem(&lq);
    let big_n = plain.horizon;
    for method in Method::ALL {
        let dynamics = Counting {
            inner: plain.dynamics.clone(),
            steps: Cell::new(0),
            jacobians: Cell::new(0),
            second: Cell::new(0),
        };
        let cost = CountingCost {
            inner: plain.cost.clone(),
            values: Cell::new(0),
            derivatives: Cell::new(0),
        };
        let problem: Problem<Counting<LinearDynamics>, CountingCost> =
            Problem::new(dynamics, cost, plain.x0.clone(), big_n).unwrap();
        let sol = Solver::new(&problem)
            .unwrap()
            .solve(None, &options(method))
            .unwrap();
        let seen = Evaluations {
            dynamics: problem.dynamics.steps.get(),
            jacobians: problem.dynamics.jacobians.get(),
            second_derivatives: problem.dynamics.second.get(),
            cost: problem.cost.values.get(),
            cost_derivatives: problem.cost.derivatives.get(),
        };
        assert_eq!(sol.evaluations, seen, "{method}");
        // the Newton-type methods solve an LQ problem in one iteration: the
        // first rollout, one step, and the derivatives at both iterates
        let (n1, n2) = (big_n, big_n + 1);
        let expected = match method {
            Method::Ilqr | Method::IlqrPaper => Some(Evaluations {
                dynamics: 2 * n1,
                jacobians: 2 * n1,
                second_derivatives: 0,
                cost: 2 * n2,
                cost_derivatives: 2 * n2,
            }),
            Method::Ddp => Some(Evaluations {
                dynamics: 2 * n1,
                jacobians: 2 * n1,
                second_derivatives: 2 * n1,
                cost: 2 * n2,
                cost_derivatives: 2 * n2,
            }),
            _ => None,
        };
        if let Some(e) = expected {
            assert_eq!(sol.iterations, 1, "{method}");
            assert_eq!(sol.evaluations, e, "{method}");
        }
    }
}
