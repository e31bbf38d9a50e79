#![allow(clippy::needless_range_loop)]
//! A nonlinear problem (the paper's pendulum swing-up, written here): cost
//! never increases across accepted iterations, and the solve ends at a true
//! local optimum (projected gradient, computed independently by finite
//! differences of the total cost, below 1e-6 of its initial value).

use crate::common;

use common::Pendulum;
use ilqr_core::{
    solve, Bounds, Cost, Dynamics, Euler, IterationRecord, Method, ObserverAction, Options,
    Problem, QuadraticCost, Solver, Status,
};
use std::f64::consts::PI;

fn swing_up(horizon: usize) -> Problem<Euler<Pendulum>, QuadraticCost> {
    let dt = 0.01;
    let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt).unwrap();
    Problem::new(
        Euler::new(Pendulum, dt).unwrap(),
        cost,
        vec![PI, 0.0],
        horizon,
    )
    .unwrap()
}

/// Projected gradient of the total cost by central differences of
/// rollouts (independent of the solver's adjoint).
fn fd_projected_gradient<D: Dynamics, C: Cost>(p: &Problem<D, C>, u: &[f64]) -> f64 {
    let mut u = u.to_vec();
    let mut norm = 0.0f64;
    let m = p.control_dim();
    for i in 0..u.len() {
        let v = u[i];
        let h = 1e-6 * v.abs().max(1.0);
        u[i] = v + h;
        let jp = p.rollout(&u).unwrap().cost;
        u[i] = v - h;
        let jm = p.rollout(&u).unwrap().cost;
        u[i] = v;
        let g = (jp - jm) / (2.0 * h);
        let blocked = p.bounds.as_ref().is_some_and(|b| {
            (v <= b.lower()[i % m] && g > 0.0) || (v >= b.upper()[i % m] && g < 0.0)
        });
        if !blocked {
            norm = norm.max(g.abs());
        }
    }
    norm
}

#[test]
fn cost_is_monotone_and_solution_is_a_local_optimum() {
    let problem = swing_up(200);
    let u0 = vec![0.0; 200];
    let g_init = fd_projected_gradient(&problem, &u0);
    for method in [Method::Ilqr, Method::Ddp] {
        let mut seen = Vec::new();
        let sol = Solver::new(&problem)
            .unwrap()
            .solve_with_observer(
                Some(&u0),
                &Options {
                    method,
                    ..Options::default()
                },
                &mut |r: &IterationRecord| {
                    seen.push(*r);
                    ObserverAction::Continue
                },
            )
            .unwrap();
        assert!(sol.status.is_converged(), "{method:?}: {:?}", sol.status);
        assert_eq!(seen.len(), sol.iterations);
        assert_eq!(sol.cost_history.len(), sol.iterations + 1);
        for w in sol.cost_history.windows(2) {
            assert!(
                w[1] <= w[0],
                "{method:?}: cost rose from {} to {}",
                w[0],
                w[1]
            );
        }
        for r in &seen {
            if r.accepted {
                assert!(r.actual_reduction > 0.0 && r.step > 0.0);
            }
        }
        let g_final = fd_projected_gradient(&problem, &sol.controls);
        assert!(
            g_final < 1e-6 * g_init,
            "{method:?}: gradient {g_final:e} vs initial {g_init:e}"
        );
        // the solver's own adjoint gradient agrees with finite differences
        assert!((sol.gradient_norm - g_final).abs() < 1e-6 * g_init);
        // it swung up
        assert!(
            sol.final_state().iter().all(|v| v.abs() < 0.05),
            "{:?}",
            sol.final_state()
        );
        // the reported cost is the cost of the reported trajectory
        let j = problem.total_cost(&sol.states, &sol.controls).unwrap();
        assert!((j - sol.cost).abs() <= 1e-12 * j.abs());
        assert!(sol.evaluations.dynamics > 0 && sol.evaluations.jacobians > 0);
    }
}

#[test]
fn bounded_swing_up_respects_bounds_and_is_stationary() {
    let problem = swing_up(200)
        .with_bounds(Bounds::new(vec![-4.0], vec![4.0]).unwrap())
        .unwrap();
    let u0 = vec![0.0; 200];
    let g_init = fd_projected_gradient(&problem, &u0);
    let sol = solve(&problem, Some(&u0), &Options::default()).unwrap();
    assert!(sol.status.is_converged(), "{:?}", sol.status);
    assert!(sol.controls.iter().all(|u| (-4.0..=4.0).contains(u)));
    assert!(
        sol.controls.iter().any(|u| u.abs() == 4.0),
        "bounds inactive"
    );
    for w in sol.cost_history.windows(2) {
        assert!(w[1] <= w[0]);
    }
    let g_final = fd_projected_gradient(&problem, &sol.controls);
    assert!(
        g_final < 1e-6 * g_init,
        "gradient {g_final:e} vs initial {g_init:e}"
    );
}

#[test]
fn paper_variant_runs_and_reports() {
    let problem = swing_up(200);
    let sol = solve(
        &problem,
        None,
        &Options {
            method: Method::IlqrPaper,
            max_iter: 50,
            ..Options::default()
        },
    )
    .unwrap();
    // it either converges or says why not; the returned cost is the best seen
    let best = sol
        .cost_history
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    assert_eq!(sol.cost, best);
    let j = problem.total_cost(&sol.states, &sol.controls).unwrap();
    assert!((j - sol.cost).abs() <= 1e-12 * j.abs());
    assert!(matches!(
        sol.status,
        Status::ConvergedCost
            | Status::ConvergedGradient
            | Status::MaxIterations
            | Status::NonFinite
            | Status::Diverged
    ));
}

#[test]
fn observer_can_stop_and_warm_start_continues() {
    let problem = swing_up(200);
    let mut solver = Solver::new(&problem).unwrap();
    let first = solver
        .solve_with_observer(None, &Options::default(), &mut |r: &IterationRecord| {
            if r.iteration == 2 {
                ObserverAction::Stop
            } else {
                ObserverAction::Continue
            }
        })
        .unwrap();
    assert_eq!(first.status, Status::Stopped);
    assert_eq!(first.iterations, 2);
    let full = solver.solve(None, &Options::default()).unwrap();
    let warm = solver
        .solve(Some(&first.controls), &Options::default())
        .unwrap();
    assert!(warm.status.is_converged());
    assert!((warm.cost - full.cost).abs() < 1e-9 * full.cost);
    // the warm start begins where the stopped solve ended
    assert_eq!(warm.cost_history[0], first.cost);
    assert!(first.cost < first.cost_history[0]);
}
