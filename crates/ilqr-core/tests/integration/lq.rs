#![allow(clippy::needless_range_loop)]
//! Linear-quadratic problems: ILQR equals an independent dense solve after
//! one iteration; DDP equals ILQR; box bounds hold exactly and match an
//! independent projected-gradient reference.

use crate::common;

use common::{
    bounded_double_integrator, box_qp_reference, dense_reference, random_lq, rel_err, to_problem,
    Rng,
};
use ilqr_core::{solve, Method, Options, Status};
use nalgebra::DMatrix;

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
        // m ≥ 16: the gains come from faer's blocked triangular solves
        (20, 16, 20, true),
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

#[test]
fn box_bounds_hold_exactly_and_match_reference() {
    let (lq, problem) = bounded_double_integrator();
    let (lo, hi) = (-1.0, 1.0);
    let horizon = lq.horizon;
    let c = lq.condense();
    let u_ref = box_qp_reference(&c.h_mat, &c.g_vec, lo, hi);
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
