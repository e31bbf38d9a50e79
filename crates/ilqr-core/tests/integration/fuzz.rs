#![allow(clippy::needless_range_loop)]
//! Property tests over random small problems, for every method: random
//! linear-quadratic problems with and without bounds against dense
//! references (the KKT solve; a box QP solved by projected gradient), random
//! smooth nonlinear problems, and NaN injected into the derivatives.
//!
//! Properties: no panic and no hang; the cost never above the initial one;
//! the reported cost is the cost of the returned controls; bounds hold
//! exactly; gains are finite; success only when the projected gradient
//! test holds (checked here independently, from `Problem::gradient`) and,
//! on LQ problems, only at the reference optimum; non-finite derivatives
//! end `non_finite`; a batch (`solve_many` on two threads) gives exactly
//! the one-by-one solutions, and its converged starts agree on a convex
//! problem's optimum; iLQG with control-multiplicative noise converges to
//! the closed form's controls and gains; a receding-horizon controller's
//! every step is its window's optimum (and claims convergence only there); a
//! constrained solve claims convergence only where the KKT conditions hold,
//! never on infeasible constraints (`fuzz/constrained.rs`).
//!
//! `FUZZ_CASES` sets the cases per property, each solved by every method
//! (default 150, what `scripts/test` runs in about 15 s; CI runs 2 000 through
//! `scripts/fuzz`, whose own default is 5 000).

use crate::common;

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use common::{
    box_qp_reference_per_component, dense_reference, multiplicative_noise_reference, random_lq,
    rel_err, to_problem, Lq, NanJacobian, Rng,
};
use ilqr_core::{
    random_initial_controls, solve_many, Batch, Bounds, ContinuousDynamics, Cost, Dynamics, Euler,
    Method, ModelResult, NonFiniteAt, NonFiniteSource, Options, Problem, QuadraticCost,
    SignalDependentNoise, Solution, Solver, Status,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

fn cases() -> u32 {
    std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(150)
}

/// Counts of outcomes per method and status, printed at the end.
static COUNTS: Mutex<BTreeMap<(&'static str, String), usize>> = Mutex::new(BTreeMap::new());

fn count(property: &'static str, method: Method, status: Status) {
    let mut c = COUNTS.lock().unwrap();
    *c.entry((property, format!("{method} {}", status.name())))
        .or_default() += 1;
}

fn report(property: &'static str) {
    let c = COUNTS.lock().unwrap();
    let total: usize = c
        .iter()
        .filter(|(k, _)| k.0 == property)
        .map(|(_, v)| v)
        .sum();
    println!("{property}: {total} solves, 0 failures");
    for ((p, k), v) in c.iter().filter(|(k, _)| k.0 == property) {
        println!("  {p}: {k}: {v}");
    }
}

/// A runner with a fixed seed (`FUZZ_SEED`, default 0), so that a run is
/// reproducible and CI tests the same cases every time.
fn runner() -> TestRunner {
    runner_of(cases())
}

/// [`runner`] with `cases` cases.
fn runner_of(cases: u32) -> TestRunner {
    let seed: u64 = std::env::var("FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &bytes);
    TestRunner::new_with_rng(config, rng)
}

fn check(ok: bool, what: impl FnOnce() -> String) -> Result<(), TestCaseError> {
    if ok {
        Ok(())
    } else {
        Err(TestCaseError::fail(what()))
    }
}

/// The ∞-norm of the gradient, a component pushed toward a finite bound
/// discounted by `min(1, distance / (1e-8 max(1, |bound|)))`, written out
/// independently of the library.
fn criticality(g: &[f64], u: &[f64], bounds: Option<&Bounds>) -> f64 {
    let mut norm = 0.0f64;
    for i in 0..g.len() {
        let (lo, hi) = match bounds {
            Some(b) => {
                let m = b.lower().len();
                (b.lower()[i % m], b.upper()[i % m])
            }
            None => (f64::NEG_INFINITY, f64::INFINITY),
        };
        let bound = if g[i] > 0.0 { lo } else { hi };
        let share = if bound.is_finite() {
            ((u[i] - bound).abs() / (1e-8 * bound.abs().max(1.0))).min(1.0)
        } else {
            1.0
        };
        norm = norm.max(g[i].abs() * share);
    }
    norm
}

/// The lowest cost of the projected steepest-descent steps
/// `clamp(u − α g)` from `u` (gradient `g`) of length `α |g|∞` from
/// 1e-3 · (1 + |u|∞) down to 1e-12 of that: an independent bound below
/// which a local minimum's cost must not be reachable near it (longer
/// steps may reach another, lower minimum of a nonconvex problem).
fn steepest_descent_probe<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    u: &[f64],
    g: &[f64],
) -> f64 {
    let scale = g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if scale == 0.0 {
        return f64::INFINITY;
    }
    let reach = 1e-3 * (1.0 + u.iter().fold(0.0f64, |a, v| a.max(v.abs())));
    let mut best = f64::INFINITY;
    for e in 0..=24 {
        let alpha = reach * 10f64.powf(-e as f64 / 2.0) / scale;
        let mut trial: Vec<f64> = u.iter().zip(g).map(|(u, g)| u - alpha * g).collect();
        if let Some(b) = &problem.bounds {
            b.clamp(&mut trial);
        }
        if let Ok(r) = problem.rollout(&trial) {
            if r.cost.is_finite() {
                best = best.min(r.cost);
            }
        }
    }
    best
}

/// The properties every solve must have; `optimum` is the reference cost of
/// an LQ problem.
fn properties<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    u0: &[f64],
    method: Method,
    sol: &Solution,
    optimum: Option<f64>,
) -> Result<(), TestCaseError> {
    // the initial cost: of the initial controls clamped into the bounds
    let mut clamped = u0.to_vec();
    if let Some(b) = &problem.bounds {
        b.clamp(&mut clamped);
    }
    let initial = problem
        .rollout(&clamped)
        .map(|r| r.cost)
        .unwrap_or(f64::NAN);
    check(
        initial.to_bits() == sol.cost_history[0].to_bits() || initial.is_nan(),
        || {
            format!(
                "{method}: history starts at {} for an initial cost {initial}",
                sol.cost_history[0]
            )
        },
    )?;
    let name = || {
        format!(
            "{method} ({:?} after {} iterations)",
            sol.status, sol.iterations
        )
    };
    if !initial.is_finite() {
        return check(!sol.status.is_converged(), name);
    }
    check(sol.cost <= initial, || {
        format!("{}: cost {} above the initial {initial}", name(), sol.cost)
    })?;
    let j = problem.rollout(&sol.controls).unwrap().cost;
    check((j - sol.cost).abs() <= 1e-12 * j.abs().max(1e-300), || {
        format!(
            "{}: reported cost {} but the controls cost {j}",
            name(),
            sol.cost
        )
    })?;
    if let Some(b) = &problem.bounds {
        let m = b.lower().len();
        for (i, u) in sol.controls.iter().enumerate() {
            check(u >= &b.lower()[i % m] && u <= &b.upper()[i % m], || {
                format!("{}: u[{i}] = {u} outside the bounds", name())
            })?;
        }
    }
    check(sol.gains.iter().all(|k| k.is_finite()), || {
        format!("{}: non-finite gains", name())
    })?;
    if sol.status.is_converged() {
        // the stationarity the status claims, measured independently
        let g0 = sol
            .trace
            .first()
            .map(|r| r.gradient_norm)
            .unwrap_or(sol.gradient_norm);
        let gradient = problem.gradient(&sol.controls).unwrap();
        let g = criticality(&gradient, &sol.controls, problem.bounds.as_ref());
        let tol = match sol.status {
            Status::ConvergedGradient => 1e-9,
            _ => Options::default().cost_grad_tol,
        };
        // 1e-12 · (1 + g0) covers the rounding of the two gradient evaluations
        if g > tol * g0 * (1.0 + 1e-6) + 1e-12 * (1.0 + g0) {
            // only the Newton-decrement test (of ILQR and DDP) converges at
            // a larger gradient: it claims nothing is left to gain, so no
            // projected steepest-descent step may gain more than 1e-8
            check(sol.status == Status::ConvergedCost, || {
                format!(
                    "{}: claims convergence at a projected gradient of {g:e}, start {g0:e}",
                    name()
                )
            })?;
            let best = steepest_descent_probe(problem, &sol.controls, &gradient);
            check(best >= sol.cost - 1e-8 * sol.cost.abs(), || {
                format!(
                    "{}: claims convergence at cost {} (gradient {g:e}, start {g0:e}) but a \
                     steepest-descent step reaches {best}",
                    name(),
                    sol.cost
                )
            })?;
        }
        if let Some(opt) = optimum {
            check(sol.cost <= opt + 1e-6 * opt.abs().max(1e-12), || {
                format!(
                    "{}: claims convergence at {} above the optimum {opt}",
                    name(),
                    sol.cost
                )
            })?;
        }
    }
    Ok(())
}

fn solve<D: Dynamics, C: Cost>(problem: &Problem<D, C>, u0: &[f64], method: Method) -> Solution {
    let options = Options {
        method,
        max_iter: 300,
        ..Options::default()
    };
    let start = Instant::now();
    let sol = Solver::new(problem)
        .unwrap()
        .solve(Some(u0), &options)
        .unwrap();
    // a guard against hangs, not a speed test: the slowest case of the
    // default seed (ODE, 300 iterations with finite-difference second
    // derivatives) takes ≈ 3 s on a quiet machine and passed 10 s when the
    // two cores ran four jobs
    assert!(
        start.elapsed() < Duration::from_secs(60),
        "{method}: a small problem took {:?}",
        start.elapsed()
    );
    sol
}

/// A random LQ problem from a seed; bounded on a random subset of controls
/// around the unconstrained optimum (so that some bounds are active).
pub(crate) fn lq_case(
    seed: u64,
    n: usize,
    m: usize,
    horizon: usize,
    bounded: bool,
) -> (Lq, Vec<f64>, Option<Bounds>) {
    let mut rng = Rng::new(seed);
    let time_varying = rng.uniform(0.0, 1.0) < 0.3;
    let lq = random_lq(&mut rng, n, m, horizon, time_varying);
    let u0 = rng.vec(horizon * m, -1.0, 1.0);
    let bounds = bounded.then(|| {
        let (_, u_opt) = dense_reference(&lq);
        let scale = u_opt.iter().fold(0.1f64, |s, v| s.max(v.abs()));
        let mut lower = vec![f64::NEG_INFINITY; m];
        let mut upper = vec![f64::INFINITY; m];
        for i in 0..m {
            match (rng.next_u64() % 4) as u8 {
                0 => lower[i] = -rng.uniform(0.0, 0.8) * scale,
                1 => upper[i] = rng.uniform(0.0, 0.8) * scale,
                2 => {
                    lower[i] = -rng.uniform(0.0, 0.8) * scale;
                    upper[i] = rng.uniform(0.0, 0.8) * scale;
                }
                _ => {}
            }
        }
        Bounds::new(lower, upper).unwrap()
    });
    (lq, u0, bounds)
}

/// The optimum of a bounded LQ over its box: projected gradient (FISTA) on
/// the condensed QP.
fn box_reference(lq: &Lq, bounds: &Bounds) -> Vec<f64> {
    let c = lq.condense();
    let m = lq.m;
    let len = c.g_vec.len();
    let lo: Vec<f64> = (0..len).map(|i| bounds.lower()[i % m]).collect();
    let hi: Vec<f64> = (0..len).map(|i| bounds.upper()[i % m]).collect();
    box_qp_reference_per_component(&c.h_mat, &c.g_vec, &lo, &hi)
}

#[test]
fn lq_problems_match_the_dense_references() {
    let strategy = (
        any::<u64>(),
        1usize..=4,
        1usize..=3,
        1usize..=8,
        any::<bool>(),
    );
    runner()
        .run(&strategy, |(seed, n, m, horizon, bounded)| {
            let (lq, u0, bounds) = lq_case(seed, n, m, horizon, bounded);
            let mut problem = to_problem(&lq);
            let optimum = match &bounds {
                None => {
                    let (_, u) = dense_reference(&lq);
                    problem.rollout(&u).unwrap().cost
                }
                Some(b) => {
                    problem = problem.with_bounds(b.clone()).unwrap();
                    let u = box_reference(&lq, b);
                    problem.rollout(&u).unwrap().cost
                }
            };
            for method in Method::ALL {
                let sol = solve(&problem, &u0, method);
                count("lq", method, sol.status);
                properties(&problem, &u0, method, &sol, Some(optimum))?;
                // without bounds the Newton-type methods solve it exactly
                if bounds.is_none()
                    && matches!(method, Method::Ilqr | Method::Ddp | Method::IlqrPaper)
                {
                    let (_, u) = dense_reference(&lq);
                    check(
                        sol.status.is_converged() && rel_err(&sol.controls, &u) < 1e-6,
                        || {
                            format!(
                                "{method}: {:?}, u error {:e}",
                                sol.status,
                                rel_err(&sol.controls, &u)
                            )
                        },
                    )?;
                }
            }
            Ok(())
        })
        .unwrap();
    report("lq");
}

/// Batches: random LQ problems (bounded or not) from seeded random starts
/// through `solve_many` on two threads give exactly the one-by-one
/// solutions, every one keeps the properties above, and on these convex
/// problems every converged start is at the one optimum (the summary's
/// `within` says so). A tenth of the cases of the other properties.
#[test]
fn batches_equal_their_solves_and_agree_on_the_lq_optimum() {
    let strategy = (
        any::<u64>(),
        1usize..=4,
        1usize..=3,
        1usize..=8,
        any::<bool>(),
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    runner_of(cases().div_ceil(10))
        .run(&strategy, |(seed, n, m, horizon, bounded)| {
            let (lq, _, bounds) = lq_case(seed, n, m, horizon, bounded);
            let mut problem = to_problem(&lq);
            if let Some(b) = &bounds {
                problem = problem.with_bounds(b.clone()).unwrap();
            }
            let starts = random_initial_controls(&problem, 4, seed, Some((-1.0, 1.0))).unwrap();
            for method in [Method::Ilqr, Method::Ddp, Method::Cgd] {
                let options = Options {
                    method,
                    max_iter: 300,
                    ..Options::default()
                };
                let batch = pool.install(|| solve_many(&problem, &starts, &options).unwrap());
                for (u0, sol) in starts.iter().zip(&batch.solutions) {
                    count("batch", method, sol.status);
                    let alone = solve(&problem, u0, method);
                    check(
                        sol.controls == alone.controls
                            && sol.cost.to_bits() == alone.cost.to_bits()
                            && (sol.iterations, sol.status) == (alone.iterations, alone.status),
                        || format!("{method}: the batch's solution differs from the solve's"),
                    )?;
                    properties(&problem, u0, method, sol, None)?;
                }
                let converged: Vec<usize> = (0..starts.len())
                    .filter(|&i| batch.solutions[i].status.is_converged())
                    .collect();
                let within = Batch {
                    solutions: converged
                        .iter()
                        .map(|&i| batch.solutions[i].clone())
                        .collect(),
                }
                .within(1e-6);
                check(within.iter().all(|&w| w), || {
                    format!(
                        "{method}: converged starts of a convex problem disagree: {:?}",
                        batch.costs()
                    )
                })?;
            }
            Ok(())
        })
        .unwrap();
    report("batch");
}

/// iLQG on random LQ problems with control-multiplicative noise (`u' = u
/// (1 + σ ξ)`, random σ up to 1.5) and on the same problems bounded:
/// unbounded, it converges to the closed form's controls and gains (the
/// augmented-R optimum); bounded, every property above holds for its
/// deterministic cost except that the cost may rise (it trades cost for
/// less noise), and its expected cost is never below the cost. A tenth of
/// the cases of the other properties.
#[test]
fn ilqg_with_multiplicative_noise_matches_the_closed_form() {
    let strategy = (
        any::<u64>(),
        1usize..=4,
        1usize..=3,
        1usize..=8,
        any::<bool>(),
    );
    runner_of(cases().div_ceil(10))
        .run(&strategy, |(seed, n, m, horizon, bounded)| {
            let (lq, u0, bounds) = lq_case(seed, n, m, horizon, bounded);
            let sigma = Rng::new(seed ^ 0x5eed).vec(m, 0.0, 1.5);
            let noise = SignalDependentNoise::new(&sigma, n).unwrap();
            let mut problem = to_problem(&lq).with_noise(noise).unwrap();
            if let Some(b) = &bounds {
                problem = problem.with_bounds(b.clone()).unwrap();
            }
            let sol = solve(&problem, &u0, Method::Ilqg);
            count("ilqg", Method::Ilqg, sol.status);
            let expected = sol.expected_cost.unwrap_or(f64::NAN);
            check(expected >= sol.cost * (1.0 - 1e-12), || {
                format!("expected cost {expected} below the cost {}", sol.cost)
            })?;
            check(linalg_finite(&sol.gains), || "non-finite gains".into())?;
            if let Some(b) = &bounds {
                for (i, u) in sol.controls.iter().enumerate() {
                    let j = i % m;
                    check(b.lower()[j] <= *u && *u <= b.upper()[j], || {
                        format!("u[{i}] = {u} outside the bounds")
                    })?;
                }
            } else {
                let (u, l, _) = multiplicative_noise_reference(&lq, &sigma);
                let (eu, el) = (
                    rel_err(&sol.controls, u.as_slice()),
                    rel_err(&sol.gains, &l),
                );
                // success only at the reference optimum; and it succeeds
                check(sol.status.is_converged() && eu < 1e-6 && el < 1e-6, || {
                    format!("{:?}: u error {eu:e}, gain error {el:e}", sol.status)
                })?;
            }
            Ok(())
        })
        .unwrap();
    report("ilqg");
}

/// The problem `lq` over the steps `t .. t + horizon` (its dynamics held at
/// their last step past N) from `x0`.
fn lq_window(lq: &Lq, t: usize, horizon: usize, x0: &[f64]) -> Lq {
    let at = |k: usize| (t + k).min(lq.horizon - 1);
    Lq {
        n: lq.n,
        m: lq.m,
        horizon,
        a: (0..horizon).map(|k| lq.a[at(k)].clone()).collect(),
        b: (0..horizon).map(|k| lq.b[at(k)].clone()).collect(),
        q: lq.q.clone(),
        r: lq.r.clone(),
        qf: lq.qf.clone(),
        target: lq.target.clone(),
        x0: nalgebra::DVector::from_column_slice(x0),
        dt: lq.dt,
    }
}

/// Receding-horizon control of random LQ problems (bounded or not,
/// shrinking or receding window, one iteration per step, random kicks to
/// the state): unbounded, every step's control is the optimum of its
/// window from the measured state (the dense reference); bounded, the
/// controls hold the bounds exactly, and a step that reports convergence
/// is at its window's optimum (the box reference) — a warm start keeps
/// the previous solve's gradient reference, which must not make a step
/// claim success early. A twentieth of the cases of the other properties
/// (each case is a whole closed loop, with a box reference per converged
/// bounded step).
#[test]
fn mpc_steps_are_their_windows_optima() {
    use ilqr_core::mpc::{Horizon, Mpc, MpcOptions};
    let strategy = (
        any::<u64>(),
        1usize..=4,
        1usize..=3,
        1usize..=8,
        any::<bool>(),
        any::<bool>(),
    );
    runner_of(cases().div_ceil(20))
        .run(&strategy, |(seed, n, m, horizon, bounded, receding)| {
            let (lq, _, bounds) = lq_case(seed, n, m, horizon, bounded);
            let mut problem = to_problem(&lq);
            if let Some(b) = &bounds {
                problem = problem.with_bounds(b.clone()).unwrap();
            }
            let mode = if receding {
                Horizon::Receding
            } else {
                Horizon::Shrinking
            };
            let options = MpcOptions {
                horizon: mode,
                ..MpcOptions::default()
            };
            let mut mpc = Mpc::new(&problem, options).unwrap();
            let mut rng = Rng::new(seed ^ 0x3c);
            let mut x = problem.x0.clone();
            for t in 0..horizon {
                let u = mpc.step(&x, t).unwrap().to_vec();
                let info = *mpc.last_step();
                count("mpc", Method::Ilqr, info.status);
                let h = if receding { horizon } else { horizon - t };
                let window = lq_window(&lq, t, h, &x);
                match &bounds {
                    None => {
                        let (_, reference) = dense_reference(&window);
                        let e = rel_err(&u, &reference[..m]);
                        check(e < 1e-6, || {
                            format!(
                                "{mode:?} t = {t}, {:?}: control off the window's optimum by {e:e}",
                                info.status
                            )
                        })?;
                    }
                    Some(b) if info.status.is_converged() => {
                        // as for the solves above: a converged step's cost
                        // is at its window's optimum
                        let reference = box_reference(&window, b);
                        let opt = to_problem(&window).rollout(&reference).unwrap().cost;
                        check(info.cost <= opt + 1e-6 * opt.abs().max(1e-12), || {
                            format!(
                                "{mode:?} t = {t}: claims convergence at {} above the window's \
                                 optimum {opt}",
                                info.cost
                            )
                        })?;
                    }
                    Some(_) => {}
                }
                if let Some(b) = &bounds {
                    for (j, v) in u.iter().enumerate() {
                        check(b.lower()[j] <= *v && *v <= b.upper()[j], || {
                            format!("t = {t}: u[{j}] = {v} outside the bounds")
                        })?;
                    }
                }
                let mut next = vec![0.0; n];
                problem.dynamics.step(&x, &u, t, &mut next).unwrap();
                for v in next.iter_mut() {
                    *v += rng.uniform(-0.2, 0.2);
                }
                x = next;
            }
            Ok(())
        })
        .unwrap();
    report("mpc");
}

fn linalg_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// `ẋ_i = Σ_j a_ij sin(x_j) + b_ij tanh(u_j) + c_i x_i u_{i mod m}`: smooth,
/// nonlinear, random.
#[derive(Clone)]
struct RandomSmooth {
    n: usize,
    m: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
}

impl ContinuousDynamics for RandomSmooth {
    fn state_dim(&self) -> usize {
        self.n
    }
    fn control_dim(&self) -> usize {
        self.m
    }
    fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
        let (n, m) = (self.n, self.m);
        for i in 0..n {
            let mut v = self.c[i] * x[i] * u[i % m];
            for j in 0..n {
                v += self.a[i * n + j] * x[j].sin();
            }
            for j in 0..m {
                v += self.b[i * m + j] * u[j].tanh();
            }
            xd[i] = v;
        }
        Ok(())
    }
}

fn smooth_case(
    seed: u64,
    n: usize,
    m: usize,
    horizon: usize,
    nan: bool,
    bounded: bool,
) -> (
    Problem<NanJacobian<Euler<RandomSmooth>>, QuadraticCost>,
    Vec<f64>,
) {
    let mut rng = Rng::new(seed);
    let sys = RandomSmooth {
        n,
        m,
        a: rng.vec(n * n, -1.0, 1.0),
        b: rng.vec(n * m, -1.0, 1.0),
        c: rng.vec(n, -0.5, 0.5),
    };
    // without NaN: an entry past every knot
    let (knot, entry) = if nan {
        ((rng.next_u64() as usize) % horizon, rng.next_u64() as usize)
    } else {
        (usize::MAX, 0)
    };
    let dt = 0.1;
    let q = rng.vec(n, 0.0, 1.0);
    let r = rng.vec(m, 0.05, 1.0);
    let qf = rng.vec(n, 0.5, 5.0);
    let target = rng.vec(n, -1.0, 1.0);
    let cost = QuadraticCost::diagonal(&q, &r, &qf, &target, dt).unwrap();
    let x0 = rng.vec(n, -1.0, 1.0);
    let dynamics = NanJacobian {
        inner: Euler::new(sys, dt).unwrap(),
        knot: Some(knot),
        entry,
    };
    let mut problem = Problem::new(dynamics, cost, x0, horizon).unwrap();
    if bounded {
        problem = problem
            .with_bounds(Bounds::new(vec![-0.5; m], vec![0.5; m]).unwrap())
            .unwrap();
    }
    let u0 = rng.vec(horizon * m, -0.5, 0.5);
    (problem, u0)
}

#[test]
fn nonlinear_problems_keep_every_property() {
    let strategy = (
        any::<u64>(),
        1usize..=4,
        1usize..=3,
        1usize..=12,
        any::<bool>(),
    );
    runner()
        .run(&strategy, |(seed, n, m, horizon, bounded)| {
            let (problem, u0) = smooth_case(seed, n, m, horizon, false, bounded);
            for method in Method::ALL {
                let sol = solve(&problem, &u0, method);
                count("nonlinear", method, sol.status);
                properties(&problem, &u0, method, &sol, None)?;
            }
            Ok(())
        })
        .unwrap();
    report("nonlinear");
}

#[test]
fn nan_in_the_derivatives_ends_non_finite() {
    let strategy = (
        any::<u64>(),
        1usize..=3,
        1usize..=2,
        1usize..=8,
        any::<bool>(),
    );
    runner()
        .run(&strategy, |(seed, n, m, horizon, bounded)| {
            let (problem, u0) = smooth_case(seed, n, m, horizon, true, bounded);
            for method in Method::ALL {
                let sol = solve(&problem, &u0, method);
                count("nan", method, sol.status);
                check(sol.status == Status::NonFinite, || {
                    format!("{method}: {:?}", sol.status)
                })?;
                // the message names the Jacobian and its knot
                let at = NonFiniteAt {
                    source: NonFiniteSource::Jacobian,
                    knot: problem.dynamics.knot.unwrap_or(0),
                };
                check(sol.non_finite == Some(at), || {
                    format!("{method}: {:?}, not {at:?}", sol.non_finite)
                })?;
                check(sol.message().ends_with(&at.to_string()), || {
                    format!("{method}: message {:?}", sol.message())
                })?;
                properties(&problem, &u0, method, &sol, None)?;
            }
            Ok(())
        })
        .unwrap();
    report("nan");
}

/// A case the nonlinear property once found: ODE took 15.7 s (30 inner
/// Newton steps per knot against finite-difference noise, at every
/// residual evaluation).
#[test]
fn ode_with_finite_difference_derivatives_is_not_slow() {
    let (problem, u0) = smooth_case(1986082103544455246, 3, 3, 8, false, false);
    let start = Instant::now();
    let sol = solve(&problem, &u0, Method::Ode);
    println!(
        "{:?} in {:?}, {} iterations",
        sol.status,
        start.elapsed(),
        sol.iterations
    );
    assert!(
        start.elapsed() < Duration::from_secs(3),
        "{:?}",
        start.elapsed()
    );
}

/// Constrained LQ problems, feasible or not (`fuzz/constrained.rs`).
mod constrained;
/// Receding-horizon control with bad measurements (`fuzz/mpc.rs`).
mod mpc;
