//! `Options::max_time`: a solve stops after the first iteration that ends
//! past it, with `Status::TimeLimit` and an iterate no worse than the start;
//! a limit it does not reach changes nothing; a non-positive or NaN limit is
//! an error naming it.

use crate::common;

use common::Pendulum;
use ilqr_core::{solve, Error, Euler, Method, Options, Problem, QuadraticCost, Status};
use std::f64::consts::PI;

fn swing_up() -> Problem<Euler<Pendulum>, QuadraticCost> {
    let dt = 0.01;
    let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt).unwrap();
    Problem::new(Euler::new(Pendulum, dt).unwrap(), cost, vec![PI, 0.0], 200).unwrap()
}

#[test]
fn a_solve_stops_within_one_iteration_of_its_time_limit() {
    let p = swing_up();
    let initial = p.rollout(&vec![0.0; 200]).unwrap().cost;
    for method in Method::DETERMINISTIC {
        let opts = Options {
            method,
            max_time: 1e-12,
            ..Options::default()
        };
        let sol = solve(&p, None, &opts).unwrap();
        assert_eq!(sol.status, Status::TimeLimit, "{method}");
        assert_eq!(sol.iterations, 1, "{method}");
        assert!(!sol.status.is_converged());
        assert!(sol.cost <= initial, "{method}: {} > {initial}", sol.cost);
    }
}

#[test]
fn a_limit_the_solve_does_not_reach_changes_nothing() {
    let p = swing_up();
    let free = solve(&p, None, &Options::default()).unwrap();
    let opts = Options {
        max_time: 1e6,
        ..Options::default()
    };
    let limited = solve(&p, None, &opts).unwrap();
    assert!(free.status.is_converged());
    assert_eq!(
        (limited.status, limited.iterations, limited.cost.to_bits()),
        (free.status, free.iterations, free.cost.to_bits())
    );
    assert_eq!(limited.controls, free.controls);
}

#[test]
fn a_time_limit_that_is_not_positive_is_an_error_naming_it() {
    let p = swing_up();
    for bad in [0.0, -1.0, f64::NAN, f64::NEG_INFINITY] {
        let opts = Options {
            max_time: bad,
            ..Options::default()
        };
        match solve(&p, None, &opts) {
            Err(Error::Invalid { what, .. }) => assert_eq!(what, "max_time"),
            other => panic!("max_time = {bad}: {other:?}"),
        }
    }
    let mut o = Options::default();
    o.set("max_time", 0.5).unwrap();
    assert_eq!(o.get("max_time"), Some(0.5));
}
