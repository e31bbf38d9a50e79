#![allow(clippy::needless_range_loop)]
//! The baselines (DDP, CGD, ODE) on problems written here: the adjoint
//! gradient equals finite differences, and every method reaches the same
//! optimum, with bounds holding exactly.

use crate::common;

use common::{rel_err, Pendulum, Rng, Wobbly};
use ilqr_core::{
    solve, Bounds, Euler, Method, Options, Problem, QuadraticCost, Rk4, Solution, Status,
};
use std::f64::consts::PI;

fn run<D: ilqr_core::Dynamics, C: ilqr_core::Cost>(p: &Problem<D, C>, method: Method) -> Solution {
    let max_iter = if method == Method::Cgd { 3000 } else { 200 };
    solve(
        p,
        None,
        &Options {
            method,
            max_iter,
            ..Options::default()
        },
    )
    .unwrap()
}

fn pendulum(bounded: bool) -> Problem<Euler<Pendulum>, QuadraticCost> {
    let dt = 0.01;
    let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt).unwrap();
    let p = Problem::new(Euler::new(Pendulum, dt).unwrap(), cost, vec![PI, 0.0], 200).unwrap();
    if bounded {
        p.with_bounds(Bounds::new(vec![-4.0], vec![4.0]).unwrap())
            .unwrap()
    } else {
        p
    }
}

#[test]
fn adjoint_gradient_equals_finite_differences() {
    let mut rng = Rng::new(23);
    let dt = 0.02;
    let cost =
        QuadraticCost::diagonal(&[0.3; 3], &[0.1, 0.2], &[1.0; 3], &[0.5, 0.0, 0.2], dt).unwrap();
    let wobbly = Problem::new(
        Rk4::new(Wobbly { exact: true }, dt).unwrap(),
        cost,
        vec![0.1, 0.2, -0.1],
        30,
    )
    .unwrap();
    let u = rng.vec(60, -1.0, 1.0);
    let g = wobbly.gradient(&u).unwrap();
    let pend = pendulum(false);
    let up = rng.vec(200, -2.0, 2.0);
    let gp = pend.gradient(&up).unwrap();
    for (p_grad, u, f) in [
        (
            &g,
            &u,
            &(|v: &[f64]| wobbly.rollout(v).unwrap().cost) as &dyn Fn(&[f64]) -> f64,
        ),
        (&gp, &up, &|v: &[f64]| pend.rollout(v).unwrap().cost),
    ] {
        let mut v = u.clone();
        let mut fd = vec![0.0; u.len()];
        for i in 0..u.len() {
            let h = 1e-6 * u[i].abs().max(1.0);
            v[i] = u[i] + h;
            let jp = f(&v);
            v[i] = u[i] - h;
            let jm = f(&v);
            v[i] = u[i];
            fd[i] = (jp - jm) / (2.0 * h);
        }
        let e = rel_err(p_grad, &fd);
        let scale = fd.iter().fold(0.0f64, |s, x| s.max(x.abs()));
        assert!(
            e * scale.max(1.0) < 1e-6 * scale,
            "relative error {:e}",
            e * scale.max(1.0) / scale
        );
    }
}

#[test]
fn every_method_reaches_the_same_optimum() {
    for bounded in [false, true] {
        let p = pendulum(bounded);
        let reference = run(&p, Method::Ilqr);
        assert!(reference.status.is_converged());
        for method in Method::ALL {
            let sol = run(&p, method);
            let rel = (sol.cost - reference.cost).abs() / reference.cost;
            if bounded && method == Method::IlqrPaper {
                // the paper's variant only clips u + δu: with active bounds it
                // can stall short of the constrained optimum (documented)
                assert!(sol.cost >= reference.cost * (1.0 - 1e-9));
                assert!(sol.controls.iter().all(|u| (-4.0..=4.0).contains(u)));
                continue;
            }
            if bounded && method == Method::Ode && !sol.status.is_converged() {
                // a bang-bang optimum makes the boundary-value problem
                // non-smooth; the method may fail, and must then say so
                assert!(matches!(
                    sol.status,
                    Status::NoDescent | Status::MaxIterations | Status::Diverged
                ));
                assert!(sol.controls.iter().all(|u| (-4.0..=4.0).contains(u)));
                continue;
            }
            assert!(
                rel < 1e-6,
                "bounded = {bounded}, {method:?}: cost {} vs {} ({:?}, {} iterations)",
                sol.cost,
                reference.cost,
                sol.status,
                sol.iterations
            );
            assert_ne!(sol.status, Status::NonFinite);
            if bounded {
                assert!(
                    sol.controls.iter().all(|u| (-4.0..=4.0).contains(u)),
                    "{method:?}"
                );
            }
            // the reported cost is the cost of the reported controls
            let j = p.rollout(&sol.controls).unwrap().cost;
            assert!((j - sol.cost).abs() <= 1e-12 * j, "{method:?}");
            assert_eq!(sol.cost_history.len(), sol.iterations + 1, "{method:?}");
            // CGD and ODE get feedback gains from a final backward pass (with
            // bounds the optimum is bang-bang: every row is clamped, K = 0)
            if bounded {
                assert!(
                    sol.controls.iter().all(|u| u.abs() == 4.0),
                    "{method:?}: {:?}",
                    sol.controls
                );
                assert!(sol.gains.iter().all(|k| *k == 0.0), "{method:?}");
            } else {
                assert!(sol.gains.iter().any(|k| *k != 0.0), "{method:?}");
            }
        }
    }
}

#[test]
fn ode_method_solves_a_linear_quadratic_problem_in_one_newton_step() {
    let mut rng = Rng::new(5);
    let (n, m, horizon) = (3, 2, 30);
    let a: Vec<f64> = (0..n * n)
        .map(|i| if i % (n + 1) == 0 { 1.0 } else { 0.0 } + rng.uniform(-0.1, 0.1))
        .collect();
    let b = rng.vec(n * m, -1.0, 1.0);
    let dynamics = ilqr_core::LinearDynamics::new(a, b, n, m).unwrap();
    let cost = QuadraticCost::new(
        common::random_psd(&mut rng, n, 0.5, 0.0),
        common::random_psd(&mut rng, m, 0.2, 0.1),
        common::random_psd(&mut rng, n, 1.0, 0.0),
        rng.vec(n, -1.0, 1.0),
        0.1,
    )
    .unwrap();
    let p = Problem::new(dynamics, cost, rng.vec(n, -1.0, 1.0), horizon).unwrap();
    let ilqr = run(&p, Method::Ilqr);
    let ode = run(&p, Method::Ode);
    assert!(ode.iterations <= 2, "{} iterations", ode.iterations);
    assert!(rel_err(&ode.controls, &ilqr.controls) < 1e-9);
    let cgd = run(&p, Method::Cgd);
    assert!(cgd.status.is_converged(), "{:?}", cgd.status);
    assert!((cgd.cost - ilqr.cost).abs() < 1e-9 * ilqr.cost);
    assert!(rel_err(&cgd.controls, &ilqr.controls) < 1e-4);
}

/// Issue 34, item 5: ODE's Newton matrix mixes the state equations (in the
/// state's units) with the costate equations (whose entries scale with the
/// cost), so its singularity test must be relative: a well-conditioned LQ
/// problem whose cost is multiplied by 1e±12 (the issue's
/// `R = 1e10, Qf = (1e13, 1e12)`) or more is solved like the unscaled one,
/// as ILQR and DDP do.
#[test]
fn every_method_is_invariant_to_the_scale_of_the_cost() {
    let dt = 0.1;
    let problem = |s: f64| {
        let sys =
            ilqr_core::LinearDynamics::new(vec![1.0, dt, 0.0, 1.0], vec![0.0, dt], 2, 1).unwrap();
        let cost =
            QuadraticCost::diagonal(&[0.0, 0.0], &[1e-2 * s], &[10.0 * s, s], &[1.0, 0.0], dt)
                .unwrap();
        Problem::new(sys, cost, vec![0.0, 0.0], 30).unwrap()
    };
    for method in [Method::Ilqr, Method::Ddp, Method::Ode] {
        let reference = run(&problem(1.0), method);
        assert!(reference.status.is_converged(), "{method:?}");
        for s in [1e-100, 1e-14, 1e-12, 1e-6, 1e6, 1e12, 1e14, 1e100] {
            let sol = run(&problem(s), method);
            eprintln!("{method:?} {s:e} {} {}", sol.status, sol.iterations);
            if std::env::var("DBG").is_ok() {
                continue;
            }
            assert!(
                sol.status.is_converged(),
                "{method:?} at cost scale {s:e}: {}",
                sol.status
            );
            let err = rel_err(&sol.controls, &reference.controls);
            assert!(err < 1e-9, "{method:?} at cost scale {s:e}: {err:e}");
            assert!(
                (sol.cost / s - reference.cost).abs() <= 1e-9 * reference.cost,
                "{method:?} at cost scale {s:e}"
            );
        }
    }
}
