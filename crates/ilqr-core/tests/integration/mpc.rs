//! The receding-horizon controller: on linear-quadratic problems its
//! control at every step equals a cold solve of its window from the
//! measured state (shrinking and receding windows, time-varying dynamics
//! seen at the plant's time); the fill, the time cap and the feedback law
//! between re-solves do what they say; bad steps are named errors that
//! leave the controller usable.

use crate::common;

use common::{random_lq, row_major, to_problem, Lq, Pendulum, Rng};
use ilqr_core::mpc::{Fill, Horizon, Mpc, MpcOptions};
use ilqr_core::{
    solve, Dynamics, Error, Euler, LinearDynamics, Options, Problem, QuadraticCost, Status,
};
use std::sync::{Arc, Mutex};

/// The problem of `lq` over the steps `t .. t + horizon` (dynamics held at
/// their last step past N) from `x0`.
fn window(lq: &Lq, t: usize, horizon: usize, x0: &[f64]) -> Problem<LinearDynamics, QuadraticCost> {
    let at = |k: usize| (t + k).min(lq.horizon - 1);
    let a: Vec<f64> = (0..horizon).flat_map(|k| row_major(&lq.a[at(k)])).collect();
    let b: Vec<f64> = (0..horizon).flat_map(|k| row_major(&lq.b[at(k)])).collect();
    let mut p = to_problem(lq);
    p.dynamics = LinearDynamics::new(a, b, lq.n, lq.m).unwrap();
    p.horizon = horizon;
    p.x0 = x0.to_vec();
    p.validate().unwrap();
    p
}

/// Steps the plant `lq` (with a kick `kick[t]` added to the state after
/// step t) under `mpc` and checks each control against a cold solve of
/// the window from the measured state.
fn check_against_cold_solves(lq: &Lq, mode: Horizon, rng: &mut Rng) {
    let problem = to_problem(lq);
    let (n, big_n) = (lq.n, lq.horizon);
    let options = MpcOptions {
        horizon: mode,
        ..MpcOptions::default()
    };
    let mut mpc = Mpc::new(problem.clone(), options).unwrap();
    let mut x = problem.x0.clone();
    for t in 0..big_n {
        let u = mpc.step(&x, t).unwrap().to_vec();
        let h = match mode {
            Horizon::Shrinking => big_n - t,
            Horizon::Receding => big_n,
        };
        let cold = solve(&window(lq, t, h, &x), None, &Options::default()).unwrap();
        let err = u
            .iter()
            .zip(cold.u(0))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let scale = cold.u(0).iter().fold(1.0f64, |s, v| s.max(v.abs()));
        assert!(err <= 1e-9 * scale, "{mode:?} t = {t}: {err:e}");
        assert_eq!(mpc.plan().unwrap().horizon, h);
        let mut next = vec![0.0; n];
        problem.dynamics.step(&x, &u, t, &mut next).unwrap();
        for v in next.iter_mut() {
            *v += rng.uniform(-0.1, 0.1);
        }
        x = next;
    }
}

#[test]
fn on_lq_problems_every_step_equals_a_cold_solve_of_its_window() {
    let mut rng = Rng::new(15);
    for (n, m, big_n) in [(2, 1, 8), (4, 2, 12), (3, 3, 5)] {
        let lq = random_lq(&mut rng, n, m, big_n, true);
        check_against_cold_solves(&lq, Horizon::Shrinking, &mut rng);
        check_against_cold_solves(&lq, Horizon::Receding, &mut rng);
    }
}

fn pendulum(horizon: usize) -> Problem<Euler<Pendulum>, QuadraticCost> {
    let dt = 0.01;
    let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt).unwrap();
    Problem::new(
        Euler::new(Pendulum, dt).unwrap(),
        cost,
        vec![std::f64::consts::PI, 0.0],
        horizon,
    )
    .unwrap()
}

#[test]
fn bad_steps_are_named_errors_and_leave_the_controller_usable() {
    let problem = pendulum(60);
    let run = |with_errors: bool| {
        let mut mpc = Mpc::new(&problem, MpcOptions::default()).unwrap();
        let mut x = problem.x0.clone();
        let mut us = Vec::new();
        for t in 0..60 {
            if with_errors && t % 7 == 3 {
                let named = |e: Error, what: &str| {
                    assert!(
                        matches!(&e, Error::Dimension { what: w, .. } | Error::NonFinite { what: w, .. }
                            | Error::Invalid { what: w, .. } if *w == what),
                        "{e}"
                    );
                };
                named(mpc.step(&[0.0], t).unwrap_err(), "x");
                named(mpc.step(&[0.0, f64::NAN], t).unwrap_err(), "x");
                named(mpc.step(&[0.0, f64::INFINITY], t).unwrap_err(), "x");
                named(mpc.step(&x, 60).unwrap_err(), "t");
                // before the plan's step (t − 1)
                named(mpc.step(&x, t - 2).unwrap_err(), "t");
            }
            let u = mpc.step(&x, t).unwrap().to_vec();
            let mut next = vec![0.0; 2];
            problem.dynamics.step(&x, &u, t, &mut next).unwrap();
            next[1] += if t == 30 { 0.5 } else { 0.0 };
            x = next;
            us.extend(u);
        }
        us
    };
    assert_eq!(run(true), run(false));
}

/// A first solve after a reset past the horizon (receding window) starts
/// from zeros: the initial controls have no steps left there.
#[test]
fn a_reset_past_the_horizon_solves_from_scratch() {
    let problem = pendulum(20);
    let options = MpcOptions {
        horizon: Horizon::Receding,
        initial_controls: Some(vec![0.1; 20]),
        ..MpcOptions::default()
    };
    let mut mpc = Mpc::new(&problem, options).unwrap();
    mpc.step(&problem.x0, 0).unwrap();
    mpc.reset();
    mpc.step(&[0.1, 0.0], 45).unwrap();
    assert_eq!(mpc.plan().unwrap().t, 45);
    assert!(mpc.last_step().iterations > 0);
    // a step whose window would run past usize::MAX is refused
    let e = mpc.step(&[0.1, 0.0], usize::MAX - 5).unwrap_err();
    assert!(e.to_string().contains("t"), "{e}");
    mpc.step(&[0.1, 0.0], 46).unwrap();
}

#[test]
fn options_are_checked() {
    let problem = pendulum(20);
    let bad = [
        (
            MpcOptions {
                resolve_every: 0,
                ..MpcOptions::default()
            },
            "resolve_every",
        ),
        (
            MpcOptions {
                max_time: Some(0.0),
                ..MpcOptions::default()
            },
            "max_time",
        ),
        (
            MpcOptions {
                max_time: Some(f64::NAN),
                ..MpcOptions::default()
            },
            "max_time",
        ),
        (
            MpcOptions {
                fill: Fill::Constant(vec![0.0; 2]),
                ..MpcOptions::default()
            },
            "fill",
        ),
        (
            MpcOptions {
                initial_controls: Some(vec![0.0; 19]),
                ..MpcOptions::default()
            },
            "initial_controls",
        ),
        (
            MpcOptions {
                solver: Options {
                    alpha_factor: 2.0,
                    ..Options::default()
                },
                ..MpcOptions::default()
            },
            "alpha_factor",
        ),
    ];
    for (options, what) in bad {
        let e = Mpc::new(&problem, options).unwrap_err();
        assert!(e.to_string().contains(what), "{what}: {e}");
    }
}

#[test]
fn the_time_cap_stops_each_re_solve_after_one_iteration() {
    let problem = pendulum(100);
    let options = MpcOptions {
        solver: Options {
            max_iter: 50,
            ..Options::default()
        },
        max_time: Some(1e-12),
        horizon: Horizon::Receding,
        ..MpcOptions::default()
    };
    let mut mpc = Mpc::new(&problem, options).unwrap();
    let mut x = problem.x0.clone();
    let mut stopped = 0;
    for t in 0..40 {
        let u = mpc.step(&x, t).unwrap().to_vec();
        let info = *mpc.last_step();
        assert!(info.resolved);
        if t > 0 {
            assert!(info.iterations <= 1, "t = {t}: {info:?}");
            if info.iterations == 1 {
                assert_eq!(info.status, Status::Stopped, "t = {t}");
                stopped += 1;
            }
        }
        let mut next = vec![0.0; 2];
        problem.dynamics.step(&x, &u, t, &mut next).unwrap();
        next[1] += 0.3; // a steady push: every window has work to do
        x = next;
    }
    assert!(stopped > 10, "{stopped}");
}

#[test]
fn between_re_solves_the_plans_feedback_law_gives_the_control() {
    let problem = pendulum(60);
    let options = MpcOptions {
        resolve_every: 4,
        ..MpcOptions::default()
    };
    let mut mpc = Mpc::new(&problem, options).unwrap();
    let mut x = problem.x0.clone();
    for t in 0..60 {
        let plan = mpc.plan().map(|p| {
            (
                p.t,
                p.states.to_vec(),
                p.controls.to_vec(),
                p.gains.to_vec(),
            )
        });
        let u = mpc.step(&x, t).unwrap()[0];
        let info = *mpc.last_step();
        assert_eq!(info.resolved, t % 4 == 0, "t = {t}");
        if !info.resolved {
            let (at, xs, us, gains) = plan.unwrap();
            let s = t - at;
            let law = us[s]
                + gains[2 * s] * (x[0] - xs[2 * s])
                + gains[2 * s + 1] * (x[1] - xs[2 * s + 1]);
            assert!((u - law).abs() <= 1e-15 * law.abs().max(1.0), "t = {t}");
            assert_eq!(mpc.plan().unwrap().t, at);
        }
        let mut next = vec![0.0; 2];
        problem.dynamics.step(&x, &[u], t, &mut next).unwrap();
        next[1] += if t == 10 { 0.4 } else { 0.0 };
        x = next;
    }
}

#[test]
fn the_shifted_plan_takes_the_fill_in_its_tail() {
    let problem = pendulum(30);
    let seen = Arc::new(Mutex::new(Vec::new()));
    let record = seen.clone();
    let fills = [
        (Fill::RepeatLast, None),
        (Fill::Zero, Some(0.0)),
        (Fill::Constant(vec![0.7]), Some(0.7)),
        (
            Fill::Policy(Arc::new(move |x: &[f64], t: usize, u: &mut [f64]| {
                record.lock().unwrap().push((x.to_vec(), t));
                u[0] = -x[0];
                Ok(())
            })),
            None,
        ),
    ];
    for (fill, expect) in fills {
        let options = MpcOptions {
            horizon: Horizon::Receding,
            solver: Options {
                max_iter: 0,
                ..Options::default()
            },
            fill: fill.clone(),
            ..MpcOptions::default()
        };
        let mut mpc = Mpc::new(&problem, options).unwrap();
        mpc.step(&problem.x0, 0).unwrap();
        let before = mpc.plan().unwrap();
        let (last_x, last_u) = (before.states[60..].to_vec(), before.controls[29]);
        let (before_states, before_controls) = (before.states.to_vec(), before.controls.to_vec());
        // two steps later, on the plan: two knots vacated; with no iteration
        // the plan is the shifted one rolled out, exact up to the first
        // vacated knot (after it the rollout leaves the repeated state)
        let x2 = before_states[4..6].to_vec();
        mpc.step(&x2, 2).unwrap();
        let after = mpc.plan().unwrap();
        assert_eq!(after.t, 2);
        assert_eq!(after.controls[..28], before_controls[2..]);
        let tail = after.controls[28];
        match (&fill, expect) {
            (Fill::RepeatLast, _) => assert_eq!(tail, last_u),
            (Fill::Policy(_), _) => {
                assert_eq!(tail, -last_x[0]);
                // called once, with the plan's last state, at the first vacated step
                assert_eq!(*seen.lock().unwrap(), vec![(last_x.clone(), 30)]);
            }
            (_, Some(v)) => assert_eq!(tail, v),
            _ => unreachable!(),
        }
    }
}

#[test]
fn a_failing_or_non_finite_fill_policy_is_an_error_and_the_plan_stays() {
    let problem = pendulum(30);
    for (bad, what) in [(f64::NAN, "fill"), (1.0, "no fill today")] {
        let fill = Fill::Policy(Arc::new(move |_x: &[f64], _t: usize, u: &mut [f64]| {
            if bad.is_nan() {
                u[0] = bad;
                Ok(())
            } else {
                Err(ilqr_core::ModelError::msg("no fill today"))
            }
        }));
        let options = MpcOptions {
            fill,
            horizon: Horizon::Receding,
            ..MpcOptions::default()
        };
        let mut mpc = Mpc::new(&problem, options).unwrap();
        mpc.step(&problem.x0, 0).unwrap();
        let before = mpc.plan().unwrap().controls.to_vec();
        let e = mpc.step(&problem.x0, 1).unwrap_err();
        assert!(e.to_string().contains(what), "{e}");
        // the plan stays as it was; a reset lets the next step solve from
        // scratch (no shift, no fill)
        let plan = mpc.plan().unwrap();
        assert_eq!((plan.t, plan.controls), (0, &before[..]));
        mpc.reset();
        mpc.step(&problem.x0, 1).unwrap();
        assert_eq!(mpc.plan().unwrap().t, 1);
    }
}

/// A tracking reference is followed at the plant's time: with a receding
/// window the MPC's control at step t equals a cold solve of the window
/// whose reference is the original's rows t, t + 1, … held at the end —
/// that is, the cost shifted in place by t.
#[test]
fn a_tracking_reference_is_followed_at_the_plants_time() {
    let mut rng = Rng::new(77);
    let (n, m, big_n) = (3, 2, 10);
    let lq = random_lq(&mut rng, n, m, big_n, false);
    let x_ref = rng.vec((big_n + 1) * n, -1.0, 1.0);
    let u_ref = rng.vec(big_n * m, -0.5, 0.5);
    let mut problem = to_problem(&lq);
    problem.cost = problem
        .cost
        .clone()
        .with_reference(x_ref.clone(), u_ref.clone())
        .unwrap();
    for mode in [Horizon::Receding, Horizon::Shrinking] {
        let options = MpcOptions {
            horizon: mode,
            ..MpcOptions::default()
        };
        let mut mpc = Mpc::new(problem.clone(), options).unwrap();
        let mut x = problem.x0.clone();
        for t in 0..big_n {
            let u = mpc.step(&x, t).unwrap().to_vec();
            let h = match mode {
                Horizon::Shrinking => big_n - t,
                Horizon::Receding => big_n,
            };
            let mut window = window(&lq, t, h, &x);
            let mut cost = problem.cost.clone();
            cost.shift_reference(t);
            if mode == Horizon::Shrinking {
                // the rest of the reference: rows t..=N, the terminal one last
                let (xr, ur) = cost.reference().unwrap();
                let (xr, ur) = (xr[..(h + 1) * n].to_vec(), ur[..h * m].to_vec());
                cost = cost.with_reference(xr, ur).unwrap();
            }
            window.cost = cost;
            let cold = solve(&window, None, &Options::default()).unwrap();
            let err = u
                .iter()
                .zip(cold.u(0))
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err <= 1e-9, "{mode:?} t = {t}: {err:e}");
            let mut next = vec![0.0; n];
            problem.dynamics.step(&x, &u, t, &mut next).unwrap();
            next[0] += rng.uniform(-0.1, 0.1);
            x = next;
        }
    }
}

/// iLQG under MPC: with signal-dependent noise on an LQ problem, every
/// step re-solved to convergence gives the control of a cold iLQG solve of
/// its (shrinking) window from the measured state — the noise buffers
/// follow the window's length and the noise sees the plant's time.
#[test]
fn ilqg_re_solves_its_shrinking_window() {
    use ilqr_core::{Method, SignalDependentNoise};
    let mut rng = Rng::new(9);
    let (n, m, big_n) = (3, 2, 8);
    let lq = random_lq(&mut rng, n, m, big_n, true);
    let noise = Arc::new(SignalDependentNoise::new(&[0.4, 0.8], n).unwrap());
    let problem = to_problem(&lq).with_shared_noise(noise.clone()).unwrap();
    let ilqg = Options {
        method: Method::Ilqg,
        ..Options::default()
    };
    let options = MpcOptions {
        solver: ilqg.clone(),
        initial: ilqg.clone(),
        ..MpcOptions::default()
    };
    let mut mpc = Mpc::new(&problem, options).unwrap();
    let mut x = problem.x0.clone();
    for t in 0..big_n {
        let u = mpc.step(&x, t).unwrap().to_vec();
        assert!(mpc.last_step().status.is_converged(), "t = {t}");
        let w = window(&lq, t, big_n - t, &x)
            .with_shared_noise(noise.clone())
            .unwrap();
        let cold = solve(&w, None, &ilqg).unwrap();
        assert!(cold.status.is_converged());
        let err = u
            .iter()
            .zip(cold.u(0))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err <= 1e-7, "t = {t}: {err:e}");
        let mut next = vec![0.0; n];
        problem.dynamics.step(&x, &u, t, &mut next).unwrap();
        next[1] += rng.uniform(-0.1, 0.1);
        x = next;
    }
}

/// Checks that `u` is finite and within `[lo, hi]`.
fn finite_in_bounds(u: &[f64], lo: f64, hi: f64, what: &str) {
    assert!(
        u.iter().all(|v| v.is_finite() && (lo..=hi).contains(v)),
        "{what}: {u:?}"
    );
}

/// Issue 34, item 1: a measured state from which every rollout overflows
/// (a sensor glitch of 1e200: the cost's square is +∞, or an unstable
/// system's states reach ±∞) made the plan non-finite, and the warm start
/// `ū + K (x − x̄)` with `x̄ = ±∞` then gave NaN controls — outside the
/// bounds — or `non_finite` steps at the good states after it. Now every
/// control is finite and within the bounds, the glitch's step returns the
/// last plan's control and forgets the plan, and the first good state
/// after it is solved from scratch, exactly as a fresh controller would.
#[test]
fn a_measurement_whose_plan_overflows_gives_a_finite_control_and_the_controller_recovers() {
    use ilqr_core::Bounds;
    let bounds = || Bounds::new(vec![-4.0], vec![4.0]).unwrap();
    let pendulum = pendulum(60).with_bounds(bounds()).unwrap();
    let glitches = [
        vec![1e200, 0.0],
        vec![0.0, -1e200],
        vec![1e160, 1e160],
        vec![f64::MAX, -f64::MAX],
    ];
    check_glitches(&pendulum, &glitches);
    // ẋ = x³ + u: from 1e200 the next state is ±∞ (a running cost of the
    // control alone stays finite), so the warm start's x̄ is ±∞
    let cubic = Problem::new(
        Euler::new(Cubic, 0.01).unwrap(),
        QuadraticCost::diagonal(&[0.0], &[0.1], &[1.0], &[0.0], 0.01).unwrap(),
        vec![0.5],
        60,
    )
    .unwrap()
    .with_bounds(bounds())
    .unwrap();
    check_glitches(&cubic, &[vec![1e200], vec![-1e200], vec![1e120]]);
}

/// `ẋ = x³ + u`.
#[derive(Clone)]
struct Cubic;
impl ilqr_core::ContinuousDynamics for Cubic {
    fn state_dim(&self) -> usize {
        1
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ilqr_core::ModelResult<()> {
        xdot[0] = x[0].powi(3) + u[0];
        Ok(())
    }
}

/// The closed loop of `problem` under MPC (both windows, re-solving every
/// step and every third) with the measurement replaced by a glitch at
/// steps 0, 10, 11 and 20; see above.
fn check_glitches<D: Dynamics + Clone, C: ilqr_core::Cost + Clone>(
    problem: &Problem<D, C>,
    glitches: &[Vec<f64>],
) {
    let (lo, hi) = {
        let b = problem.bounds.as_ref().unwrap();
        (b.lower()[0], b.upper()[0])
    };
    for mode in [Horizon::Shrinking, Horizon::Receding] {
        for resolve_every in [1, 3] {
            for glitch in glitches {
                let what = format!("{mode:?}, resolve_every {resolve_every}, glitch {glitch:?}");
                let options = MpcOptions {
                    horizon: mode,
                    resolve_every,
                    ..MpcOptions::default()
                };
                let mut mpc = Mpc::new(problem, options.clone()).unwrap();
                let mut x = problem.x0.clone();
                let mut forgotten = false;
                for t in 0..40 {
                    let bad = [0, 10, 11, 20].contains(&t);
                    let measured = if bad { glitch.clone() } else { x.clone() };
                    let u = mpc.step(&measured, t).unwrap().to_vec();
                    let info = *mpc.last_step();
                    finite_in_bounds(&u, lo, hi, &format!("{what}, t = {t}"));
                    if bad && info.resolved {
                        // no finite plan from the glitch: the plan is forgotten
                        assert_eq!(info.status, Status::NonFinite, "{what}, t = {t}");
                        assert!(mpc.plan().is_none(), "{what}, t = {t}");
                    }
                    if !bad {
                        assert_ne!(info.status, Status::NonFinite, "{what}, t = {t}");
                        if forgotten {
                            // recovered: as a fresh controller from this state
                            let mut fresh = Mpc::new(problem, options.clone()).unwrap();
                            assert_eq!(u, fresh.step(&x, t).unwrap(), "{what}, t = {t}");
                            assert!(info.cold_start, "{what}, t = {t}");
                        } else if t > 0 {
                            assert!(!info.cold_start, "{what}, t = {t}");
                        }
                    }
                    forgotten = mpc.plan().is_none();
                    let mut next = vec![0.0; x.len()];
                    problem.dynamics.step(&x, &u, t, &mut next).unwrap();
                    x = next;
                }
            }
        }
    }
}

/// A finite state whose warm start overflows but from which a cold start
/// does not (here a fill of 1e200 in the shifted plan's tail, a receding
/// window with no iteration to repair it): the step solves from scratch
/// instead, its control that of a fresh controller, the plan finite.
#[test]
fn a_warm_start_that_overflows_falls_back_to_a_cold_start() {
    let problem = pendulum(30);
    let fill = Fill::Policy(Arc::new(|_x: &[f64], _t: usize, u: &mut [f64]| {
        u[0] = 1e200;
        Ok(())
    }));
    let options = MpcOptions {
        horizon: Horizon::Receding,
        fill,
        solver: Options {
            max_iter: 0,
            ..Options::default()
        },
        ..MpcOptions::default()
    };
    let mut mpc = Mpc::new(&problem, options.clone()).unwrap();
    let mut x = problem.x0.clone();
    for t in 0..10 {
        let u = mpc.step(&x, t).unwrap().to_vec();
        let info = *mpc.last_step();
        assert!(u[0].is_finite(), "t = {t}: {u:?}");
        assert!(
            info.cold_start && info.status.is_converged(),
            "t = {t}: {info:?}"
        );
        let plan = mpc.plan().unwrap();
        assert_eq!(plan.t, t);
        assert!(plan
            .states
            .iter()
            .chain(plan.controls)
            .all(|v| v.is_finite()));
        let mut fresh = Mpc::new(&problem, options.clone()).unwrap();
        assert_eq!(u, fresh.step(&x, t).unwrap(), "t = {t}");
        let mut next = vec![0.0; 2];
        problem.dynamics.step(&x, &u, t, &mut next).unwrap();
        x = next;
    }
}

/// Between re-solves a feedback control that overflows (a finite state
/// so large that `K (x − x̄)` is ±∞ or NaN) is the plan's `ū` instead; and a
/// state that is not finite is an error that leaves the plan as it was.
#[test]
fn a_feedback_control_that_overflows_is_the_plans_and_a_non_finite_state_changes_nothing() {
    let problem = pendulum(30);
    let options = MpcOptions {
        resolve_every: 5,
        ..MpcOptions::default()
    };
    let mut mpc = Mpc::new(&problem, options).unwrap();
    mpc.step(&problem.x0, 0).unwrap();
    let plan = mpc.plan().unwrap();
    let (xs, us, gains) = (
        plan.states.to_vec(),
        plan.controls.to_vec(),
        plan.gains.to_vec(),
    );
    let info = *mpc.last_step();
    for bad in [
        [f64::NAN, 0.0],
        [0.0, f64::INFINITY],
        [f64::NEG_INFINITY, 1.0],
    ] {
        assert!(mpc.step(&bad, 1).is_err());
        let plan = mpc.plan().unwrap();
        assert_eq!(
            (plan.t, plan.states, plan.controls, plan.gains),
            (0, &xs[..], &us[..], &gains[..])
        );
        assert_eq!(*mpc.last_step(), info);
    }
    // K (x − x̄) of ±f64::MAX in both components: inf − inf or overflow
    let huge = [f64::MAX, -f64::MAX];
    let u = mpc.step(&huge, 1).unwrap().to_vec();
    assert!(!mpc.last_step().resolved);
    assert_eq!(u, us[1..2]);
    assert_eq!(mpc.plan().unwrap().t, 0);
}
