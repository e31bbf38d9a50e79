#![allow(clippy::needless_range_loop)]
//! Linear-quadratic problems: ILQR equals an independent dense solve after
//! one iteration; DDP equals ILQR; box bounds hold exactly and match an
//! independent projected-gradient reference.

mod common;

use common::{random_psd, rel_err, row_major, Lq, Rng};
use ilqr_core::{solve, Bounds, LinearDynamics, Method, Options, Problem, QuadraticCost, Status};
use nalgebra::{DMatrix, DVector};

fn random_lq(rng: &mut Rng, n: usize, m: usize, horizon: usize, time_varying: bool) -> Lq {
    let mut a = Vec::new();
    let mut b = Vec::new();
    let base = DMatrix::from_row_slice(n, n, &rng.vec(n * n, -1.0, 1.0))
        * (0.3 / (n as f64).sqrt())
        + DMatrix::identity(n, n) * 0.9;
    let base_b = DMatrix::from_row_slice(n, m, &rng.vec(n * m, -1.0, 1.0));
    for _ in 0..horizon {
        if time_varying {
            a.push(&base + DMatrix::from_row_slice(n, n, &rng.vec(n * n, -0.05, 0.05)));
            b.push(&base_b + DMatrix::from_row_slice(n, m, &rng.vec(n * m, -0.2, 0.2)));
        } else {
            a.push(base.clone());
            b.push(base_b.clone());
        }
    }
    Lq {
        n,
        m,
        horizon,
        a,
        b,
        q: DMatrix::from_row_slice(n, n, &random_psd(rng, n, 0.5, 0.0)),
        r: DMatrix::from_row_slice(m, m, &random_psd(rng, m, 0.1, 0.05)),
        qf: DMatrix::from_row_slice(n, n, &random_psd(rng, n, 1.0, 0.1)),
        target: DVector::from_vec(rng.vec(n, -1.0, 1.0)),
        x0: DVector::from_vec(rng.vec(n, -1.0, 1.0)),
        dt: 0.1,
    }
}

fn to_problem(lq: &Lq) -> Problem<LinearDynamics, QuadraticCost> {
    let a: Vec<f64> = lq.a.iter().flat_map(row_major).collect();
    let b: Vec<f64> = lq.b.iter().flat_map(row_major).collect();
    let dynamics = LinearDynamics::new(a, b, lq.n, lq.m).unwrap();
    let cost = QuadraticCost::new(
        row_major(&lq.q),
        row_major(&lq.r),
        row_major(&lq.qf),
        lq.target.as_slice().to_vec(),
        lq.dt,
    )
    .unwrap();
    Problem::new(dynamics, cost, lq.x0.as_slice().to_vec(), lq.horizon).unwrap()
}

/// Gradient of the total cost by the adjoint recursion, written out here
/// independently of the library, for iterative refinement of the dense
/// solve (its residual is then as accurate as the recursion, not limited
/// by the conditioning of the condensed Hessian).
fn adjoint_residual(lq: &Lq, u: &DVector<f64>) -> (DVector<f64>, DVector<f64>) {
    let (n, m, big_n) = (lq.n, lq.m, lq.horizon);
    let mut xs = vec![lq.x0.clone()];
    for k in 0..big_n {
        let next = &lq.a[k] * &xs[k] + &lq.b[k] * u.rows(k * m, m);
        xs.push(next);
    }
    let mut g = DVector::zeros(big_n * m);
    let mut lam = &lq.qf * (&xs[big_n] - &lq.target);
    for k in (0..big_n).rev() {
        let gk = &lq.r * u.rows(k * m, m) * lq.dt + lq.b[k].transpose() * &lam;
        g.rows_mut(k * m, m).copy_from(&gk);
        lam = &lq.q * (&xs[k] - &lq.target) * lq.dt + lq.a[k].transpose() * &lam;
    }
    let mut x = DVector::zeros((big_n + 1) * n);
    for (k, xk) in xs.iter().enumerate() {
        x.rows_mut(k * n, n).copy_from(xk);
    }
    (x, g)
}

/// The unconstrained optimum of the condensed QP, `H u = −g`, by a dense
/// Cholesky solve with iterative refinement against the adjoint residual.
fn dense_reference(lq: &Lq) -> (Vec<f64>, Vec<f64>) {
    let c = lq.condense();
    let chol = c
        .h_mat
        .clone()
        .cholesky()
        .expect("reference Hessian is positive definite");
    let mut u = chol.solve(&(-&c.g_vec));
    for _ in 0..3 {
        let (_, g) = adjoint_residual(lq, &u);
        u -= chol.solve(&g);
    }
    let (x, g) = adjoint_residual(lq, &u);
    assert!(
        g.amax() < 1e-12 * c.g_vec.amax().max(1.0),
        "reference residual {:e}",
        g.amax()
    );
    (x.as_slice().to_vec(), u.as_slice().to_vec())
}

#[test]
fn ilqr_matches_dense_kkt_solve_in_one_iteration() {
    let mut rng = Rng::new(7);
    for &(n, m, horizon, tv) in &[
        (1, 1, 10, false),
        (2, 1, 100, false),
        (4, 2, 50, true),
        (6, 3, 100, false),
        (12, 6, 40, true),
        (12, 6, 100, false),
    ] {
        let lq = random_lq(&mut rng, n, m, horizon, tv);
        let problem = to_problem(&lq);
        let (x_ref, u_ref) = dense_reference(&lq);
        let u_init = rng.vec(horizon * m, -1.0, 1.0);
        let sol = solve(&problem, Some(&u_init), &Options::default()).unwrap();
        assert_eq!(sol.iterations, 1, "(n, m, N) = ({n}, {m}, {horizon})");
        assert!(sol.status.is_converged(), "{:?}", sol.status);
        let eu = rel_err(&sol.controls, &u_ref);
        let ex = rel_err(&sol.states, &x_ref);
        assert!(
            eu < 1e-9 && ex < 1e-9,
            "(n, m, N) = ({n}, {m}, {horizon}): u {eu:e}, x {ex:e}"
        );
        // a single iteration already gives it
        let one = solve(
            &problem,
            Some(&u_init),
            &Options {
                max_iter: 1,
                ..Options::default()
            },
        )
        .unwrap();
        assert!(rel_err(&one.controls, &u_ref) < 1e-9);
        // DDP's second-order terms vanish on linear dynamics: the same answer
        let ddp = solve(
            &problem,
            Some(&u_init),
            &Options {
                method: Method::Ddp,
                ..Options::default()
            },
        )
        .unwrap();
        assert!(rel_err(&ddp.controls, &sol.controls) < 1e-9);
        assert!(rel_err(&ddp.gains, &sol.gains) < 1e-9);
        // and so does the paper's variant
        let paper = solve(
            &problem,
            Some(&u_init),
            &Options {
                method: Method::IlqrPaper,
                ..Options::default()
            },
        )
        .unwrap();
        assert!(rel_err(&paper.controls, &u_ref) < 1e-9);
    }
}

#[test]
fn feedback_gains_are_the_riccati_gains() {
    // With zero feedforward at the optimum, the backward pass's K must be
    // the LQR gain of eq. (13): K = -(R dt + BᵀSB)⁻¹ BᵀSA, S from eq. (16).
    let mut rng = Rng::new(11);
    let lq = random_lq(&mut rng, 3, 2, 20, false);
    let problem = to_problem(&lq);
    let sol = solve(&problem, None, &Options::default()).unwrap();
    let (a, b) = (&lq.a[0], &lq.b[0]);
    let mut s = lq.qf.clone();
    for k in (0..lq.horizon).rev() {
        let h = &lq.r * lq.dt + b.transpose() * &s * b;
        let gain = -h
            .clone()
            .cholesky()
            .unwrap()
            .solve(&(b.transpose() * &s * a));
        let got = DMatrix::from_row_slice(2, 3, sol.gain(k));
        assert!(
            (&got - &gain).amax() < 1e-9 * gain.amax().max(1.0),
            "step {k}"
        );
        s = &lq.q * lq.dt + a.transpose() * &s * (a + b * &gain);
        s = (&s + s.transpose()) * 0.5;
    }
    assert!(sol.feedforward.iter().all(|v| v.abs() < 1e-9));
}

/// Accelerated projected gradient (FISTA with restarts) on the condensed
/// QP with a box, run to convergence: an independent reference.
fn projected_gradient_reference(h: &DMatrix<f64>, g: &DVector<f64>, lo: f64, hi: f64) -> Vec<f64> {
    let lmax = h.clone().symmetric_eigenvalues().max();
    let step = 1.0 / lmax;
    let proj = |v: &DVector<f64>| v.map(|x| x.clamp(lo, hi));
    let mut u = DVector::zeros(g.len());
    let mut y = u.clone();
    let mut t = 1.0f64;
    let value = |v: &DVector<f64>| 0.5 * v.dot(&(h * v)) + g.dot(v);
    for _ in 0..400_000 {
        let u_new = proj(&(&y - (h * &y + g) * step));
        if value(&u_new) > value(&u) {
            // restart
            y = u.clone();
            t = 1.0;
            continue;
        }
        let t_new = 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt());
        y = &u_new + (&u_new - &u) * ((t - 1.0) / t_new);
        let change = (&u_new - &u).amax();
        u = u_new;
        t = t_new;
        if change < 1e-15 {
            break;
        }
    }
    u.as_slice().to_vec()
}

#[test]
fn box_bounds_hold_exactly_and_match_reference() {
    // double integrator pushed to a far target: |u| <= 1 is active over part
    // of the horizon
    let dt = 0.1;
    let horizon = 40;
    let lq = Lq {
        n: 2,
        m: 1,
        horizon,
        a: vec![DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]); horizon],
        b: vec![DMatrix::from_row_slice(2, 1, &[0.0, dt]); horizon],
        q: DMatrix::zeros(2, 2),
        r: DMatrix::from_row_slice(1, 1, &[1.0]),
        qf: DMatrix::from_row_slice(2, 2, &[10.0, 0.0, 0.0, 10.0]),
        target: DVector::from_vec(vec![5.0, 0.0]),
        x0: DVector::from_vec(vec![0.0, 0.0]),
        dt,
    };
    let (lo, hi) = (-1.0, 1.0);
    let problem = to_problem(&lq)
        .with_bounds(Bounds::new(vec![lo], vec![hi]).unwrap())
        .unwrap();
    let c = lq.condense();
    let u_ref = projected_gradient_reference(&c.h_mat, &c.g_vec, lo, hi);
    let active = u_ref.iter().filter(|u| **u == lo || **u == hi).count();
    assert!(
        active >= 3 && active < horizon,
        "bounds active at {active} steps"
    );
    for method in [Method::Ilqr, Method::Ddp] {
        let sol = solve(
            &problem,
            None,
            &Options {
                method,
                ..Options::default()
            },
        )
        .unwrap();
        assert!(sol.status.is_converged(), "{:?}", sol.status);
        assert!(sol.controls.iter().all(|u| (lo..=hi).contains(u)));
        assert!(
            sol.controls
                .iter()
                .filter(|u| **u == lo || **u == hi)
                .count()
                >= active
        );
        let e = rel_err(&sol.controls, &u_ref);
        assert!(e < 1e-6, "{method:?}: {e:e}");
        // rows of K at clamped steps are zero
        for k in 0..horizon {
            if sol.controls[k] == lo || sol.controls[k] == hi {
                assert!(
                    sol.gain(k).iter().all(|v| *v == 0.0),
                    "K[{k}] = {:?}",
                    sol.gain(k)
                );
            }
        }
    }
    // the gradient baselines keep the bounds exactly and find the same QP
    // optimum
    for method in [Method::Cgd, Method::Ode] {
        let sol = solve(
            &problem,
            None,
            &Options {
                method,
                max_iter: 2000,
                ..Options::default()
            },
        )
        .unwrap();
        assert!(
            sol.controls.iter().all(|u| (lo..=hi).contains(u)),
            "{method:?}"
        );
        assert!(sol.status.is_converged(), "{method:?}: {:?}", sol.status);
        let e = rel_err(&sol.controls, &u_ref);
        assert!(e < 1e-5, "{method:?}: {e:e}");
    }
    // the paper's variant clips u + δu: bounds hold too
    let paper = solve(
        &problem,
        None,
        &Options {
            method: Method::IlqrPaper,
            max_iter: 20,
            ..Options::default()
        },
    )
    .unwrap();
    assert!(paper.controls.iter().all(|u| (lo..=hi).contains(u)));
    assert_ne!(paper.status, Status::NonFinite);
}
