//! A solver owns its problem's initial state and can start from a previous
//! solution: re-solving from the optimum takes at most one iteration, a
//! warm start after moving the initial state needs fewer iterations than a
//! cold one and reaches the same optimum, and bad warm-start inputs are
//! named.

use crate::common;

use common::Pendulum;
use ilqr_core::{Error, Euler, Method, Options, Problem, QuadraticCost, Solver, WarmStart};
use std::f64::consts::PI;

fn swing_up() -> Problem<Euler<Pendulum>, QuadraticCost> {
    let dt = 0.01;
    let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt).unwrap();
    Problem::new(Euler::new(Pendulum, dt).unwrap(), cost, vec![PI, 0.0], 150).unwrap()
}

const KEEP: WarmStart = WarmStart {
    gains: true,
    regularization: true,
};

#[test]
fn a_re_solve_from_the_optimum_takes_at_most_one_iteration() {
    let problem = swing_up();
    for method in [Method::Ilqr, Method::Ddp] {
        let options = Options {
            method,
            ..Options::default()
        };
        let mut solver = Solver::new(&problem).unwrap();
        let first = solver.solve(None, &options).unwrap();
        assert!(first.status.is_converged(), "{method}");
        for warm in [KEEP, WarmStart::default()] {
            let again = solver
                .solve_from(&first.states, &first.controls, warm, &options)
                .unwrap();
            assert!(
                again.iterations <= 1,
                "{method} {warm:?}: {}",
                again.iterations
            );
            assert!(again.status.is_converged());
            assert!((again.cost - first.cost).abs() <= 1e-10 * first.cost);
        }
    }
}

#[test]
fn a_warm_start_after_moving_the_initial_state_is_faster_and_agrees() {
    let problem = swing_up();
    let options = Options::default();
    let mut solver = Solver::new(&problem).unwrap();
    let first = solver.solve(None, &options).unwrap();
    let moved = [PI - 0.05, 0.1];
    solver.set_initial_state(&moved).unwrap();
    assert_eq!(solver.problem().x0, moved);
    let warm = solver
        .solve_from(&first.states, &first.controls, KEEP, &options)
        .unwrap();
    assert_eq!(warm.x(0), moved);
    // the same problem from the moved state, solved cold
    let mut cold_problem = swing_up();
    cold_problem.x0 = moved.to_vec();
    let cold = Solver::new(&cold_problem)
        .unwrap()
        .solve(None, &options)
        .unwrap();
    assert!(warm.status.is_converged() && cold.status.is_converged());
    assert!(
        warm.iterations < cold.iterations,
        "warm {} vs cold {}",
        warm.iterations,
        cold.iterations
    );
    assert!((warm.cost - cold.cost).abs() <= 1e-6 * cold.cost);
    // the first iterate of the warm start is the closed-loop rollout: it is
    // already far better than the open-loop rollout of the old controls
    let open = cold_problem.rollout(&first.controls).unwrap().cost;
    assert!(
        warm.cost_history[0] < open,
        "{} vs {open}",
        warm.cost_history[0]
    );
}

#[test]
fn warm_start_inputs_are_checked() {
    let problem = swing_up();
    let mut solver = Solver::new(&problem).unwrap();
    let sol = solver.solve(None, &Options::default()).unwrap();
    let short = &sol.states[..10];
    match solver.solve_from(short, &sol.controls, KEEP, &Options::default()) {
        Err(Error::Dimension { what: "xs", .. }) => {}
        other => panic!("{other:?}"),
    }
    let mut bad = sol.controls.clone();
    bad[3] = f64::NAN;
    match solver.solve_from(&sol.states, &bad, KEEP, &Options::default()) {
        Err(Error::NonFinite {
            what: "us",
            index: 3,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        solver.set_initial_state(&[1.0]),
        Err(Error::Dimension { what: "x0", .. })
    ));
    // the solver still works after the refused calls
    assert!(solver
        .solve(None, &Options::default())
        .unwrap()
        .status
        .is_converged());
}

/// A guess of the movement (issue 27, `x_init`): the optimum's own states
/// and controls are kept exactly (converged at once); its states alone,
/// with zero controls, are tracked into a start far closer than the
/// zero-control rollout, which the solve then needs fewer iterations from,
/// to the same optimum; bad guesses are named.
#[test]
fn a_guess_of_the_states_is_tracked_into_the_first_nominal() {
    let problem = swing_up();
    let mut watch = |_: &_| ilqr_core::ObserverAction::Continue;
    for method in [Method::Ilqr, Method::Ddp] {
        let options = Options {
            method,
            ..Options::default()
        };
        let mut solver = Solver::new(problem.clone()).unwrap();
        let cold = solver.solve(None, &options).unwrap();
        assert!(cold.status.is_converged());
        let kept = solver
            .solve_from_guess(&cold.states, Some(&cold.controls), &options, &mut watch)
            .unwrap();
        assert!(
            kept.iterations <= 1 && kept.status.is_converged(),
            "{method}"
        );
        assert_eq!(kept.cost_history[0], cold.cost, "{method}");
        let guided = solver
            .solve_from_guess(&cold.states, None, &options, &mut watch)
            .unwrap();
        assert!(guided.status.is_converged(), "{method}");
        assert!(
            guided.cost_history[0] < 0.01 * cold.cost_history[0],
            "{method}"
        );
        assert!(
            guided.iterations < cold.iterations,
            "{method}: {} vs {}",
            guided.iterations,
            cold.iterations
        );
        assert!(
            (guided.cost - cold.cost).abs() <= 1e-8 * cold.cost,
            "{method}"
        );
    }
    let mut solver = Solver::new(problem).unwrap();
    let e = solver
        .solve_from_guess(&[0.0; 5], None, &Options::default(), &mut watch)
        .unwrap_err();
    assert!(
        matches!(e, Error::Dimension { what: "x_init", .. }),
        "{e:?}"
    );
    let mut nan = vec![0.0; 151 * 2];
    nan[7] = f64::NAN;
    let e = solver
        .solve_from_guess(&nan, None, &Options::default(), &mut watch)
        .unwrap_err();
    assert!(
        matches!(e, Error::NonFinite { what: "x_init", .. }),
        "{e:?}"
    );
}
