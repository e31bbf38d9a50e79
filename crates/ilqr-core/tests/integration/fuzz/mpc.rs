//! Receding-horizon control with bad measurements injected (issue 34,
//! item 7): random closed loops of random LQ and smooth nonlinear problems
//! (bounded or not, either window, re-solving every 1–3 steps with 0–2
//! iterations, with or without the gains, every kind of fill — one that
//! makes every warm start overflow too), in which about a third of the
//! measurements are replaced by NaN, ±∞ or a finite state of 1e160 to
//! f64::MAX in one or all components.
//!
//! A control computed from a huge measurement may drive the plant (without
//! bounds) far away; the plant is then set down again at a random state
//! within [−1, 1], so that the measurements that are not replaced are
//! moderate states.
//!
//! Properties: a measurement that is not finite is an error naming `x` and
//! leaves the plan and the last step's record as they were; every other
//! step returns a finite control within the bounds; a re-solve at a good
//! measurement never ends `non_finite` (the controller recovers by
//! itself); on an unbounded LQ problem with at least one iteration per
//! re-solve, every re-solve at a good measurement is its window's optimum
//! (the dense reference), however bad the measurements before it.
//! A quarter of `FUZZ_CASES` closed loops (each one is cheap: small
//! windows, about 10 steps).

use std::sync::Arc;

use super::{cases, check, count, lq_case, lq_window, report, runner_of, smooth_case};
use crate::common::{dense_reference, rel_err, to_problem, Rng};
use ilqr_core::mpc::{Fill, Horizon, Mpc, MpcOptions};
use ilqr_core::{Cost, Dynamics, Error, Method, Options, Problem, Status, WarmStart};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// What one closed loop varies besides its problem.
#[derive(Debug, Clone, Copy)]
struct Loop {
    seed: u64,
    receding: bool,
    resolve_every: usize,
    max_iter: usize,
    keep_gains: bool,
    fill: u8,
}

impl Loop {
    fn options(&self, n: usize, m: usize) -> MpcOptions {
        let mut rng = Rng::new(self.seed ^ 0xf111);
        let fill = match self.fill {
            0 => Fill::RepeatLast,
            1 => Fill::Zero,
            2 => Fill::Constant(rng.vec(m, -1.0, 1.0)),
            3 => Fill::Policy(Arc::new(move |x: &[f64], _t: usize, u: &mut [f64]| {
                for (i, ui) in u.iter_mut().enumerate() {
                    *ui = -x[i % n].clamp(-1.0, 1.0);
                }
                Ok(())
            })),
            // every warm start with a vacated tail overflows
            _ => Fill::Policy(Arc::new(|_x: &[f64], _t: usize, u: &mut [f64]| {
                u.fill(1e200);
                Ok(())
            })),
        };
        MpcOptions {
            solver: Options {
                max_iter: self.max_iter,
                second_order_below: 0.0,
                ..Options::default()
            },
            horizon: if self.receding {
                Horizon::Receding
            } else {
                Horizon::Shrinking
            },
            resolve_every: self.resolve_every,
            warm: WarmStart {
                gains: self.keep_gains,
                regularization: true,
            },
            fill,
            ..MpcOptions::default()
        }
    }
}

/// A bad measurement in place of `x`, of kind `kind` (0–3).
fn bad_measurement(x: &[f64], kind: u64, rng: &mut Rng) -> Vec<f64> {
    let mut bad = x.to_vec();
    let i = (rng.next_u64() as usize) % x.len();
    let sign = if rng.uniform(0.0, 1.0) < 0.5 {
        -1.0
    } else {
        1.0
    };
    let huge = |rng: &mut Rng| {
        let e = rng.uniform(160.0, 309.0);
        sign * if e >= 308.25 { f64::MAX } else { 10f64.powf(e) }
    };
    match kind {
        0 => bad[i] = f64::NAN,
        1 => bad[i] = sign * f64::INFINITY,
        2 => bad[i] = huge(rng),
        _ => {
            for v in bad.iter_mut() {
                *v = huge(rng);
            }
        }
    }
    bad
}

/// The plan and the last step's record, to compare before and after an
/// error.
type Snapshot = (
    Option<(usize, Vec<f64>, Vec<f64>, Vec<f64>)>,
    ilqr_core::mpc::StepInfo,
);

fn snapshot<D: Dynamics, C: Cost>(mpc: &Mpc<D, C>) -> Snapshot {
    let plan = mpc.plan().map(|p| {
        (
            p.t,
            p.states.to_vec(),
            p.controls.to_vec(),
            p.gains.to_vec(),
        )
    });
    (plan, *mpc.last_step())
}

/// Runs one closed loop of `problem` (the LQ `lq` if it is one: its
/// windows' optima are checked when unbounded) and checks the properties.
fn closed_loop<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    lq: Option<&crate::common::Lq>,
    setup: Loop,
) -> Result<(), TestCaseError> {
    let (n, m, big_n) = (problem.state_dim(), problem.control_dim(), problem.horizon);
    let mut mpc = Mpc::new(problem, setup.options(n, m)).unwrap();
    let mut rng = Rng::new(setup.seed ^ 0xbad);
    let steps = if setup.receding { 2 * big_n } else { big_n };
    let (lower, upper) = match &problem.bounds {
        Some(b) => (b.lower().to_vec(), b.upper().to_vec()),
        None => (vec![f64::NEG_INFINITY; m], vec![f64::INFINITY; m]),
    };
    let mut x = problem.x0.clone();
    for t in 0..steps {
        let what = || format!("{setup:?}, t = {t}");
        let kind = (rng.uniform(0.0, 1.0) < 0.35).then(|| rng.next_u64() % 4);
        let measured = match kind {
            Some(kind) => bad_measurement(&x, kind, &mut rng),
            None => x.clone(),
        };
        if measured.iter().any(|v| !v.is_finite()) {
            let before = snapshot(&mpc);
            let e = mpc.step(&measured, t);
            check(matches!(e, Err(Error::NonFinite { what: "x", .. })), || {
                format!("{}: {measured:?} gave {e:?}", what())
            })?;
            // compared as printed: the record's cost is NaN before a first step
            check(
                format!("{:?}", snapshot(&mpc)) == format!("{before:?}"),
                || format!("{}: the error changed the controller", what()),
            )?;
        } else {
            let u = match mpc.step(&measured, t) {
                Ok(u) => u.to_vec(),
                Err(e) => return Err(TestCaseError::fail(format!("{}: {e}", what()))),
            };
            let info = *mpc.last_step();
            if info.resolved {
                count("mpc_bad_measurements", Method::Ilqr, info.status);
            }
            for j in 0..m {
                check(
                    u[j].is_finite() && lower[j] <= u[j] && u[j] <= upper[j],
                    || {
                        format!(
                            "{}: u[{j}] = {} (bounds {}, {}) for {measured:?}",
                            what(),
                            u[j],
                            lower[j],
                            upper[j]
                        )
                    },
                )?;
            }
            if kind.is_none() && info.resolved {
                check(info.status != Status::NonFinite, || {
                    format!("{}: non_finite at a good measurement: {info:?}", what())
                })?;
                if let (Some(lq), None, true) = (lq, &problem.bounds, setup.max_iter >= 1) {
                    let h = if setup.receding { big_n } else { big_n - t };
                    let (_, reference) = dense_reference(&lq_window(lq, t, h, &x));
                    let e = rel_err(&u, &reference[..m]);
                    check(e < 1e-6, || {
                        format!(
                            "{}: {:?}, the control is off the window's optimum by {e:e}",
                            what(),
                            info
                        )
                    })?;
                }
            }
            let mut next = vec![0.0; n];
            problem.dynamics.step(&x, &u, t, &mut next).unwrap();
            for v in next.iter_mut() {
                *v += rng.uniform(-0.1, 0.1);
            }
            if next.iter().any(|v| v.is_nan() || v.abs() > 1e3) {
                // a control computed from a huge measurement (ū + K (x − x̄)
                // without bounds) drove the plant away: it is caught and
                // set down again, so that the good measurements are good
                next = rng.vec(n, -1.0, 1.0);
            }
            x = next;
        }
    }
    Ok(())
}

#[test]
fn mpc_with_bad_measurements_returns_finite_controls_within_the_bounds() {
    let strategy = (
        any::<u64>(),
        (1usize..=3, 1usize..=2, 2usize..=8),
        (any::<bool>(), any::<bool>(), any::<bool>()),
        (1usize..=3, 0usize..=2, any::<bool>(), 0u8..=4),
    );
    runner_of(cases().div_ceil(4))
        .run(
            &strategy,
            |(
                seed,
                (n, m, horizon),
                (nonlinear, bounded, receding),
                (every, iters, gains, fill),
            )| {
                let setup = Loop {
                    seed,
                    receding,
                    resolve_every: every,
                    max_iter: iters,
                    keep_gains: gains,
                    fill,
                };
                if nonlinear {
                    let (problem, _) = smooth_case(seed, n, m, horizon, false, bounded);
                    closed_loop(&problem, None, setup)
                } else {
                    let (lq, _, bounds) = lq_case(seed, n, m, horizon, bounded);
                    let mut problem = to_problem(&lq);
                    if let Some(b) = bounds {
                        problem = problem.with_bounds(b).unwrap();
                    }
                    closed_loop(&problem, Some(&lq), setup)
                }
            },
        )
        .unwrap();
    report("mpc_bad_measurements");
}
