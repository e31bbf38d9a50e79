//! Tracking costs: a [`QuadraticCost`] with a per-step reference. Its value
//! and derivatives are exact (against a dense formula and central
//! differences) at steps inside and past the reference; tracking a feasible
//! reference reproduces it; shifting the reference in place gives the cost
//! built from the shifted rows, and a warm start from the shifted solution
//! reaches the same optimum as a cold solve; a reference of the wrong
//! length is refused with a message naming what is wrong.

use crate::common;

use common::{random_psd, rel_err, Pendulum, Rng};
use ilqr_core::{
    solve, Cost, Dynamics, Error, Euler, Hessians, LinearDynamics, Options, Problem, QuadraticCost,
    Solver, WarmStart,
};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// Row `k` (of `width` values) of a flat row-major array.
fn row(v: &[f64], width: usize, k: usize) -> &[f64] {
    &v[k * width..(k + 1) * width]
}

/// `½ dᵀ W d` by nalgebra.
fn half_quad(w: &[f64], d: &[f64]) -> f64 {
    let k = d.len();
    let w = DMatrix::from_row_slice(k, k, w);
    let d = DVector::from_column_slice(d);
    0.5 * d.dot(&(w * &d))
}

fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(a, b)| a - b).collect()
}

/// Central differences of `f` at `z`.
fn central_gradient(z: &[f64], f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    let h = 1e-6;
    (0..z.len())
        .map(|i| {
            let (mut p, mut q) = (z.to_vec(), z.to_vec());
            p[i] += h;
            q[i] -= h;
            (f(&p) - f(&q)) / (2.0 * h)
        })
        .collect()
}

/// A random tracking cost with full (`diagonal = false`) or diagonal weights.
fn random_tracking_cost(
    rng: &mut Rng,
    n: usize,
    m: usize,
    steps: usize,
    diagonal: bool,
) -> QuadraticCost {
    let x_target = rng.vec(n, -1.0, 1.0);
    let dt = rng.uniform(0.01, 0.5);
    let base = if diagonal {
        QuadraticCost::diagonal(
            &rng.vec(n, 0.0, 3.0),
            &rng.vec(m, 0.1, 2.0),
            &rng.vec(n, 0.0, 3.0),
            &x_target,
            dt,
        )
    } else {
        QuadraticCost::new(
            random_psd(rng, n, 1.0, 0.0),
            random_psd(rng, m, 1.0, 0.1),
            random_psd(rng, n, 2.0, 0.0),
            x_target,
            dt,
        )
    }
    .unwrap();
    base.with_reference(
        rng.vec((steps + 1) * n, -2.0, 2.0),
        rng.vec(steps * m, -2.0, 2.0),
    )
    .unwrap()
}

#[test]
fn values_and_gradients_are_exact_inside_and_past_the_reference() {
    let mut rng = Rng::new(15);
    let (n, m, steps) = (4, 2, 6);
    for diagonal in [false, true] {
        for _ in 0..5 {
            let cost = random_tracking_cost(&mut rng, n, m, steps, diagonal);
            let (x_ref, u_ref) = cost.reference().unwrap();
            let (x_ref, u_ref) = (x_ref.to_vec(), u_ref.to_vec());
            let dt = cost.dt();
            for k in [0, 1, steps - 1, steps, steps + 1, 40] {
                let (x, u) = (rng.vec(n, -3.0, 3.0), rng.vec(m, -3.0, 3.0));
                let (j, i) = (k.min(steps), k.min(steps - 1));
                // the value, by the formula
                let expect = dt
                    * (half_quad(cost.q(), &diff(&x, row(&x_ref, n, j)))
                        + half_quad(cost.r(), &diff(&u, row(&u_ref, m, i))));
                let value = cost.running(&x, &u, k).unwrap();
                assert!(
                    (value - expect).abs() <= 1e-12 * expect.abs().max(1.0),
                    "k = {k}: {value} vs {expect}"
                );
                // the derivatives, against central differences
                let (mut lx, mut lu) = (vec![0.0; n], vec![0.0; m]);
                let (mut xx, mut ux, mut uu) =
                    (vec![0.0; n * n], vec![1.0; m * n], vec![0.0; m * m]);
                let hess = Hessians {
                    xx: &mut xx,
                    ux: &mut ux,
                    uu: &mut uu,
                };
                cost.running_derivatives(&x, &u, k, &mut lx, &mut lu, hess)
                    .unwrap();
                let fd_x = central_gradient(&x, |x| cost.running(x, &u, k).unwrap());
                let fd_u = central_gradient(&u, |u| cost.running(&x, u, k).unwrap());
                assert!(
                    rel_err(&lx, &fd_x) < 1e-7,
                    "l_x at k = {k}: {lx:?} vs {fd_x:?}"
                );
                assert!(
                    rel_err(&lu, &fd_u) < 1e-7,
                    "l_u at k = {k}: {lu:?} vs {fd_u:?}"
                );
                let dt_q: Vec<f64> = cost.q().iter().map(|q| dt * q).collect();
                let dt_r: Vec<f64> = cost.r().iter().map(|r| dt * r).collect();
                assert_eq!(xx, dt_q);
                assert_eq!(uu, dt_r);
                assert!(ux.iter().all(|&v| v == 0.0));
            }
            // the terminal cost is charged against x_ref[L]
            let x = rng.vec(n, -3.0, 3.0);
            let expect = half_quad(cost.qf(), &diff(&x, row(&x_ref, n, steps)));
            let value = cost.terminal(&x).unwrap();
            assert!((value - expect).abs() <= 1e-12 * expect.abs().max(1.0));
            let (mut vx, mut vxx) = (vec![0.0; n], vec![0.0; n * n]);
            cost.terminal_derivatives(&x, &mut vx, &mut vxx).unwrap();
            let fd = central_gradient(&x, |x| cost.terminal(x).unwrap());
            assert!(rel_err(&vx, &fd) < 1e-7, "v_x: {vx:?} vs {fd:?}");
            assert_eq!(vxx, cost.qf());
        }
    }
}

#[test]
fn tracking_a_feasible_reference_reproduces_it() {
    let mut rng = Rng::new(3);
    let (n, m, horizon) = (3, 2, 25);
    for diagonal in [false, true] {
        let a: Vec<f64> = (0..n * n)
            .map(|e| f64::from(u8::from(e % (n + 1) == 0)) + 0.1 * rng.uniform(-1.0, 1.0))
            .collect();
        let sys = LinearDynamics::new(a, rng.vec(n * m, -1.0, 1.0), n, m).unwrap();
        let x0 = rng.vec(n, -1.0, 1.0);
        let u_ref = rng.vec(horizon * m, -1.0, 1.0);
        let mut x_ref = x0.clone();
        for k in 0..horizon {
            let mut next = vec![0.0; n];
            sys.step(row(&x_ref, n, k), row(&u_ref, m, k), k, &mut next)
                .unwrap();
            x_ref.extend(next);
        }
        let cost = random_tracking_cost(&mut rng, n, m, horizon, diagonal)
            .with_reference(x_ref.clone(), u_ref.clone())
            .unwrap();
        let problem = Problem::new(sys, cost, x0, horizon).unwrap();
        let sol = solve(&problem, None, &Options::default()).unwrap();
        assert!(sol.status.is_converged(), "{}", sol.status);
        assert!(rel_err(&sol.controls, &u_ref) < 1e-8, "controls");
        assert!(rel_err(&sol.states, &x_ref) < 1e-8, "states");
        assert!(sol.cost.abs() < 1e-16, "cost {}", sol.cost);
    }
}

/// The pendulum around hanging down (θ = π from upright), asked to follow
/// a swing of 1.2 rad that it cannot follow exactly.
const DT: f64 = 0.02;
const N: usize = 60;
const SHIFT: usize = 12;

fn long_reference() -> (Vec<f64>, Vec<f64>) {
    let omega = 4.0;
    let x_ref = (0..=N + SHIFT)
        .flat_map(|k| {
            let t = k as f64 * DT;
            [
                PI + 1.2 * (omega * t).sin(),
                1.2 * omega * (omega * t).cos(),
            ]
        })
        .collect();
    let u_ref = (0..N + SHIFT)
        .map(|k| 0.3 * (k as f64 * DT).cos())
        .collect();
    (x_ref, u_ref)
}

fn pendulum_cost() -> QuadraticCost {
    QuadraticCost::diagonal(&[10.0, 0.5], &[0.05], &[50.0, 2.0], &[0.0, 0.0], DT).unwrap()
}

#[test]
fn shifting_the_reference_moves_the_solution_consistently() {
    let (n, m) = (2, 1);
    let (x_long, u_long) = long_reference();
    // A: rows 0..=N of the long reference
    let mut cost_a = pendulum_cost()
        .with_reference(x_long[..(N + 1) * n].to_vec(), u_long[..N * m].to_vec())
        .unwrap();
    let x0 = vec![PI, 0.0];
    let dynamics = Euler::new(Pendulum, DT).unwrap();
    let problem_a = Problem::new(dynamics.clone(), cost_a.clone(), x0.clone(), N).unwrap();
    let options = Options::default();
    let first = solve(&problem_a, None, &options).unwrap();
    assert!(first.status.is_converged(), "{}", first.status);

    // A shifted in place by s, its tail rows written from the long reference
    cost_a.shift_reference(SHIFT);
    {
        let (x_ref, u_ref) = cost_a.reference_mut().unwrap();
        x_ref[(N + 1 - SHIFT) * n..].copy_from_slice(&x_long[(N + 1) * n..]);
        u_ref[(N - SHIFT) * m..].copy_from_slice(&u_long[N * m..]);
    }
    // B: rows s..=N + s directly
    let cost_b = pendulum_cost()
        .with_reference(x_long[SHIFT * n..].to_vec(), u_long[SHIFT * m..].to_vec())
        .unwrap();
    assert_eq!(cost_a.reference(), cost_b.reference());
    let mut rng = Rng::new(8);
    for k in (0..N + 5).chain([1000]) {
        let (x, u) = (rng.vec(n, -4.0, 4.0), rng.vec(m, -4.0, 4.0));
        let (a, b) = (
            cost_a.running(&x, &u, k).unwrap(),
            cost_b.running(&x, &u, k).unwrap(),
        );
        assert_eq!(a.to_bits(), b.to_bits(), "running at k = {k}");
        let (a, b) = (cost_a.terminal(&x).unwrap(), cost_b.terminal(&x).unwrap());
        assert_eq!(a.to_bits(), b.to_bits(), "terminal");
    }

    // warm: the previous solution shifted by s, its tail the last state
    // and control repeated, from the state it reached at step s
    let x_s = first.x(SHIFT).to_vec();
    let mut xs = first.states[SHIFT * n..].to_vec();
    let mut us = first.controls[SHIFT * m..].to_vec();
    for _ in 0..SHIFT {
        xs.extend_from_slice(first.final_state());
        us.extend_from_slice(first.u(N - 1));
    }
    let problem_a = Problem::new(dynamics.clone(), cost_a, x0, N).unwrap();
    let mut solver = Solver::new(&problem_a).unwrap();
    solver.set_initial_state(&x_s).unwrap();
    let cold_start = WarmStart {
        gains: false,
        regularization: false,
    };
    let warm = solver.solve_from(&xs, &us, cold_start, &options).unwrap();
    // cold: B from zero controls
    let problem_b = Problem::new(dynamics, cost_b, x_s, N).unwrap();
    let cold = solve(&problem_b, None, &options).unwrap();
    assert!(warm.status.is_converged() && cold.status.is_converged());
    assert!(
        (warm.cost - cold.cost).abs() <= 1e-8 * cold.cost,
        "{} vs {}",
        warm.cost,
        cold.cost
    );
    assert!(rel_err(&warm.controls, &cold.controls) < 1e-6);
    assert!(
        warm.iterations <= cold.iterations,
        "warm {} vs cold {} iterations",
        warm.iterations,
        cold.iterations
    );
}

#[test]
fn a_reference_must_span_the_horizon() {
    let cost = pendulum_cost()
        .with_reference(vec![0.0; 2 * 11], vec![0.0; 10])
        .unwrap();
    let dynamics = Euler::new(Pendulum, DT).unwrap();
    for horizon in [9, 11] {
        let err = Problem::new(dynamics.clone(), cost.clone(), vec![0.0; 2], horizon).unwrap_err();
        match &err {
            Error::Invalid {
                what: "cost",
                reason,
            } => {
                assert!(
                    reason.contains("10") && reason.contains(&horizon.to_string()),
                    "{err}"
                );
            }
            other => panic!("expected an invalid cost, got {other:?}"),
        }
    }
    let problem = Problem::new(dynamics.clone(), &cost, vec![0.0; 2], 10).unwrap();
    assert_eq!(problem.cost.steps(), Some(10));
    // a boxed or shared cost forwards its steps
    let boxed: Box<dyn Cost> = Box::new(cost.clone());
    assert!(Problem::new(dynamics, boxed, vec![0.0; 2], 9).is_err());
}

#[test]
fn a_bad_reference_is_named() {
    let base = || pendulum_cost();
    let what = |r: Result<QuadraticCost, Error>| match r {
        Err(Error::Invalid { what, .. } | Error::NonFinite { what, .. }) => what,
        other => panic!("expected an error, got {other:?}"),
    };
    // not a multiple of n = 2, or of m = 1 (always is) / too few rows
    assert_eq!(
        what(base().with_reference(vec![0.0; 5], vec![0.0; 2])),
        "x_ref"
    );
    assert_eq!(what(base().with_reference(vec![0.0; 2], vec![])), "x_ref");
    assert_eq!(what(base().with_reference(vec![0.0; 4], vec![])), "u_ref");
    assert_eq!(
        what(base().with_reference(vec![0.0; 6], vec![0.0; 3])),
        "u_ref"
    );
    let mut x = vec![0.0; 6];
    x[3] = f64::NAN;
    assert_eq!(what(base().with_reference(x, vec![0.0; 2])), "x_ref");
    assert_eq!(
        what(base().with_reference(vec![0.0; 6], vec![0.0, f64::INFINITY])),
        "u_ref"
    );
    let two_controls = QuadraticCost::diagonal(&[1.0], &[1.0, 1.0], &[1.0], &[0.0], 0.1).unwrap();
    let err = two_controls
        .with_reference(vec![0.0; 3], vec![0.0; 3])
        .unwrap_err();
    assert!(err.to_string().starts_with("u_ref:"), "{err}");
}

#[test]
fn shifting_by_zero_is_the_identity_and_by_much_fills_with_the_last_row() {
    let (x_ref, u_ref): (Vec<f64>, Vec<f64>) =
        ((0..8).map(f64::from).collect(), vec![10.0, 11.0, 12.0]);
    let make = || {
        pendulum_cost()
            .with_reference(x_ref.clone(), u_ref.clone())
            .unwrap()
    };
    let mut cost = make();
    cost.shift_reference(0);
    assert_eq!(cost.reference(), Some((&x_ref[..], &u_ref[..])));
    for big in [3, 4, 100, usize::MAX] {
        let mut cost = make();
        cost.shift_reference(big);
        let (x, u) = cost.reference().unwrap();
        assert_eq!(
            x,
            [6.0, 7.0, 6.0, 7.0, 6.0, 7.0, 6.0, 7.0],
            "shift by {big}"
        );
        assert_eq!(u, [12.0; 3], "shift by {big}");
        assert_eq!(cost.reference_steps(), Some(3));
    }
    let mut cost = make();
    cost.shift_reference(1);
    let (x, u) = cost.reference().unwrap();
    assert_eq!(x, [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 6.0, 7.0]);
    assert_eq!(u, [11.0, 12.0, 12.0]);
    // a shift by one then one is a shift by two
    cost.shift_reference(1);
    let mut two = make();
    two.shift_reference(2);
    assert_eq!(cost.reference(), two.reference());
    // without a reference, nothing to shift; clearing brings back x*
    let mut plain = pendulum_cost();
    plain.shift_reference(3);
    assert!(plain.reference().is_none() && plain.reference_mut().is_none());
    let mut cleared = make();
    cleared.clear_reference();
    assert_eq!(cleared.steps(), None);
    let x = [0.3, -0.2];
    assert_eq!(
        cleared.running(&x, &[0.1], 2).unwrap(),
        plain.running(&x, &[0.1], 2).unwrap()
    );
}
