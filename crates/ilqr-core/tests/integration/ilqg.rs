//! iLQG: without noise it is ILQR exactly; on a linear system with
//! control-multiplicative noise and a quadratic cost its gains, controls
//! and expected cost equal the closed-form recursion, and a Monte-Carlo
//! run of its closed loop costs what it expects.

use crate::common;

use common::{multiplicative_noise_reference, random_lq, rel_err, to_problem, Lq, Pendulum, Rng};
use ilqr_core::{
    solve, AdditiveNoise, Bounds, Euler, Method, Options, Problem, QuadraticCost,
    SignalDependentNoise, Solution,
};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

fn options(method: Method) -> Options {
    Options {
        method,
        ..Options::default()
    }
}

fn swing_up(bounded: bool) -> Problem<Euler<Pendulum>, QuadraticCost> {
    let dt = 0.01;
    let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt).unwrap();
    let p = Problem::new(Euler::new(Pendulum, dt).unwrap(), cost, vec![PI, 0.0], 120).unwrap();
    if bounded {
        p.with_bounds(Bounds::new(vec![-5.0], vec![5.0]).unwrap())
            .unwrap()
    } else {
        p
    }
}

fn assert_identical(a: &Solution, b: &Solution) {
    assert_eq!(a.controls, b.controls);
    assert_eq!(a.states, b.states);
    assert_eq!(a.gains, b.gains);
    assert_eq!(a.cost_history, b.cost_history);
    assert_eq!((a.iterations, a.status), (b.iterations, b.status));
}

#[test]
fn without_noise_ilqg_is_ilqr() {
    for bounded in [false, true] {
        let problem = swing_up(bounded);
        let ilqr = solve(&problem, None, &options(Method::Ilqr)).unwrap();
        let ilqg = solve(&problem, None, &options(Method::Ilqg)).unwrap();
        assert!(ilqg.status.is_converged());
        assert_identical(&ilqg, &ilqr);
        assert_eq!(ilqg.expected_cost, None);
        // ILQR ignores the noise of a noisy problem
        let noisy = problem
            .clone()
            .with_noise(SignalDependentNoise::new(&[0.5], 2).unwrap())
            .unwrap();
        assert_identical(&solve(&noisy, None, &options(Method::Ilqr)).unwrap(), &ilqr);
        // a noise model of zero size: the same solve up to rounding (its
        // backward pass is the general one; ILQR's unbounded (2, 1) one is
        // the fixed-size kernel, whose rounding moves where the two stop
        // within the cost tolerance: 1e-10 in u, 2e-8 in K measured), and
        // an expected cost equal to the cost. Its gains are those of the
        // unregularised Gauss–Newton pass at the returned controls (whose
        // expected cost it reports), ILQR's those of its last pass, which
        // near the minimum is second order (4e-3 apart unbounded, one knot's
        // gain 2× bounded): they are those of Gauss–Newton ILQR
        let gauss_newton = Options {
            second_order_below: 0.0,
            ..options(Method::Ilqr)
        };
        let ilqr_gn = solve(&problem, None, &gauss_newton).unwrap();
        let silent = problem
            .with_noise(SignalDependentNoise::new(&[0.0], 2).unwrap())
            .unwrap();
        let zero = solve(&silent, None, &options(Method::Ilqg)).unwrap();
        assert_eq!(
            (zero.iterations, zero.status),
            (ilqr.iterations, ilqr.status)
        );
        let tol = if bounded { 1e-12 } else { 1e-7 };
        let errors = (
            rel_err(&zero.controls, &ilqr.controls),
            rel_err(&zero.gains, &ilqr_gn.gains),
        );
        assert!(
            errors.0 < tol && errors.1 < 1e-6,
            "bounded {bounded}: {errors:?}"
        );
        assert!((zero.cost - ilqr.cost).abs() <= tol * ilqr.cost);
        assert_eq!(zero.expected_cost, Some(zero.cost));
    }
}

#[test]
fn multiplicative_noise_matches_the_closed_form() {
    let mut rng = Rng::new(21);
    for (n, m, horizon) in [(2, 1, 15), (3, 2, 20), (4, 3, 12)] {
        let lq = random_lq(&mut rng, n, m, horizon, true);
        let sigma = rng.vec(m, 0.3, 1.0);
        let problem = to_problem(&lq)
            .with_noise(SignalDependentNoise::new(&sigma, n).unwrap())
            .unwrap();
        let sol = solve(&problem, None, &options(Method::Ilqg)).unwrap();
        assert!(sol.status.is_converged(), "{:?}", sol.status);
        let (u, l, penalty) = multiplicative_noise_reference(&lq, &sigma);
        assert!(
            rel_err(&sol.controls, u.as_slice()) < 1e-9,
            "{}",
            rel_err(&sol.controls, u.as_slice())
        );
        assert!(
            rel_err(&sol.gains, &l) < 1e-9,
            "gains {}",
            rel_err(&sol.gains, &l)
        );
        // expected cost = J(ū) + ½ Σ ūᵀ W ū
        let j = problem.rollout(u.as_slice()).unwrap().cost;
        let extra: f64 = (0..horizon)
            .map(|k| {
                let uk = u.rows(k * m, m);
                0.5 * (uk.transpose() * &penalty[k] * uk)[(0, 0)]
            })
            .sum();
        let expected = sol.expected_cost.unwrap();
        assert!(
            (sol.cost - j).abs() <= 1e-9 * j.abs(),
            "{} vs {j}",
            sol.cost
        );
        assert!((expected - (j + extra)).abs() <= 1e-9 * (j + extra).abs());
        assert!(extra > 0.0 && expected > sol.cost);
        // ILQR ignores the noise: a smaller deterministic cost, a larger
        // expected one (with the same W: it does not depend on the controls)
        let ilqr = solve(&problem, None, &options(Method::Ilqr)).unwrap();
        let merit = |us: &[f64], j: f64| {
            j + (0..horizon)
                .map(|k| {
                    let uk = DVector::from_column_slice(&us[k * m..(k + 1) * m]);
                    0.5 * (uk.transpose() * &penalty[k] * &uk)[(0, 0)]
                })
                .sum::<f64>()
        };
        assert!(ilqr.cost < sol.cost);
        assert!(merit(&ilqr.controls, ilqr.cost) > expected);
    }
}

/// A standard normal from two uniforms (Box–Muller).
fn normal(rng: &mut Rng) -> f64 {
    let u1 = rng.uniform(f64::MIN_POSITIVE, 1.0);
    let u2 = rng.uniform(0.0, 1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// The cost of one noisy closed-loop run of `lq` under `u = ū + L (x − x̄)`
/// with `u' = u (1 + σ ξ)` applied; the cost charges the commanded `u`.
fn noisy_run(lq: &Lq, sol: &Solution, sigma: &[f64], rng: &mut Rng) -> f64 {
    let (n, m) = (lq.n, lq.m);
    let mut x = lq.x0.clone();
    let mut cost = 0.0;
    for k in 0..lq.horizon {
        let dx = &x - DVector::from_column_slice(sol.x(k));
        let l = DMatrix::from_row_slice(m, n, sol.gain(k));
        let u = DVector::from_column_slice(sol.u(k)) + l * dx;
        let e = &x - &lq.target;
        cost += lq.dt
            * 0.5
            * ((e.transpose() * &lq.q * &e)[(0, 0)] + (u.transpose() * &lq.r * &u)[(0, 0)]);
        let applied =
            DVector::from_iterator(m, (0..m).map(|i| u[i] * (1.0 + sigma[i] * normal(rng))));
        x = &lq.a[k] * x + &lq.b[k] * applied;
    }
    let e = &x - &lq.target;
    cost + 0.5 * (e.transpose() * &lq.qf * &e)[(0, 0)]
}

#[test]
fn the_noisy_closed_loop_costs_what_ilqg_expects() {
    let mut rng = Rng::new(5);
    let lq = random_lq(&mut rng, 3, 2, 15, false);
    let sigma = [0.8, 0.5];
    let problem = to_problem(&lq)
        .with_noise(SignalDependentNoise::new(&sigma, 3).unwrap())
        .unwrap();
    let sol = solve(&problem, None, &options(Method::Ilqg)).unwrap();
    let expected = sol.expected_cost.unwrap();
    let trials = 40_000;
    let costs: Vec<f64> = (0..trials)
        .map(|_| noisy_run(&lq, &sol, &sigma, &mut rng))
        .collect();
    let mean = costs.iter().sum::<f64>() / trials as f64;
    let var = costs.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (trials - 1) as f64;
    let se = (var / trials as f64).sqrt();
    assert!(
        (mean - expected).abs() < 3.0 * se,
        "mean {mean} ± {se}, expected {expected}"
    );
    // and the noise matters at this level: the expectation is well above J
    assert!(
        expected - sol.cost > 10.0 * se,
        "{expected} vs {}",
        sol.cost
    );
}

#[test]
fn additive_noise_leaves_the_policy_and_adds_a_constant() {
    let mut rng = Rng::new(8);
    let lq = random_lq(&mut rng, 3, 2, 10, false);
    let problem = to_problem(&lq);
    let cov = common::random_psd(&mut rng, 3, 0.01, 0.001);
    let noisy = problem
        .clone()
        .with_noise(AdditiveNoise::new(&cov, 2).unwrap())
        .unwrap();
    let ilqr = solve(&problem, None, &options(Method::Ilqr)).unwrap();
    let ilqg = solve(&noisy, None, &options(Method::Ilqg)).unwrap();
    assert!(rel_err(&ilqg.controls, &ilqr.controls) < 1e-9);
    assert!(rel_err(&ilqg.gains, &ilqr.gains) < 1e-9);
    assert!((ilqg.cost - ilqr.cost).abs() <= 1e-9 * ilqr.cost);
    // ½ Σ_k tr(S_{k+1} Σ) > 0
    assert!(ilqg.expected_cost.unwrap() > ilqg.cost);
}

/// Whether `history` never rises from one entry to the next.
fn monotone(history: &[f64]) -> bool {
    history.windows(2).all(|w| w[1] <= w[0])
}

/// The objective (`cost_history`) does not depend on the regularisation
/// and never rises: on 60 random LQ problems with control-multiplicative
/// noise, bounded or not (the fuzz's cases), and on the bounded swing-up
/// with motor noise. Before the objective was the unregularised pass's it
/// rose at an accepted step in most of them (its `S` was that of the
/// regularised gains), and the same controls reported expected costs that
/// differed by orders of magnitude with μ.
#[test]
fn the_expected_cost_is_monotone_and_independent_of_mu() {
    let mut rises = Vec::new();
    for case in 0..60u64 {
        let mut rng = Rng::new(case);
        let (n, m, horizon) = (
            1 + (rng.next_u64() % 4) as usize,
            1 + (rng.next_u64() % 3) as usize,
            2 + (rng.next_u64() % 12) as usize,
        );
        let bounded = case % 2 == 1;
        let (lq, u0, bounds) = crate::fuzz::lq_case(case, n, m, horizon, bounded);
        let sigma = rng.vec(m, 0.2, 1.5);
        let mut problem = to_problem(&lq)
            .with_noise(SignalDependentNoise::new(&sigma, n).unwrap())
            .unwrap();
        if let Some(b) = bounds {
            problem = problem.with_bounds(b).unwrap();
        }
        let opts = Options {
            mu_init: 1.0,
            ..options(Method::Ilqg)
        };
        let sol = solve(&problem, Some(&u0), &opts).unwrap();
        if !monotone(&sol.cost_history) {
            rises.push(case);
        }
        assert_eq!(sol.cost_history.len(), sol.iterations + 1);
        assert_eq!(sol.deterministic_cost_history.len(), sol.cost_history.len());
        assert_eq!(sol.cost_history.last().copied(), sol.expected_cost);
        assert_eq!(sol.deterministic_cost_history.last(), Some(&sol.cost));
        // the same controls, the same expected cost at any μ
        let at = |mu_init: f64| {
            let o = Options {
                mu_init,
                max_iter: 0,
                ..options(Method::Ilqg)
            };
            solve(&problem, Some(&sol.controls), &o)
                .unwrap()
                .expected_cost
                .unwrap()
        };
        let (e0, e4) = (at(0.0), at(1e4));
        assert_eq!(e0, e4, "case {case}: {e0} at mu 0, {e4} at mu 1e4");
    }
    assert!(rises.is_empty(), "the objective rose in cases {rises:?}");
    // the swing-up with 30 % motor noise, from a large μ
    let problem = swing_up(true)
        .with_noise(SignalDependentNoise::new(&[0.3], 2).unwrap())
        .unwrap();
    for mu_init in [0.0, 1.0, 1e4] {
        let opts = Options {
            mu_init,
            ..options(Method::Ilqg)
        };
        let sol = solve(&problem, None, &opts).unwrap();
        assert!(
            monotone(&sol.cost_history),
            "mu_init {mu_init}: {:?}",
            sol.cost_history
        );
        assert!(sol.cost_history.last() > sol.deterministic_cost_history.last());
    }
}

/// The sampled objective (`noise_samples`) is `simulate`'s mean over its
/// trials with `NOISE_SAMPLE_SEED`, for the returned policy; its history
/// never rises; the expected cost is that of fresh trials with a standard
/// error; and the status is never a converged one (the stopping rule's
/// tests are the linearised model's).
#[test]
fn the_sampled_objective_is_simulates_mean() {
    use ilqr_core::{simulate_solution, ExpectedCost, SimulationOptions, NOISE_SAMPLE_SEED};
    let problem = swing_up(true)
        .with_noise(SignalDependentNoise::new(&[0.3], 2).unwrap())
        .unwrap();
    let warm = solve(&problem, None, &options(Method::Ilqg)).unwrap();
    let opts = Options {
        noise_samples: 50,
        ..options(Method::Ilqg)
    };
    let sol = solve(&problem, Some(&warm.controls), &opts).unwrap();
    assert!(monotone(&sol.cost_history), "{:?}", sol.cost_history);
    let own = SimulationOptions {
        trials: 50,
        seed: NOISE_SAMPLE_SEED,
        ..SimulationOptions::default()
    };
    let mean = simulate_solution(&problem, &sol, &own).unwrap().mean_cost();
    let last = *sol.cost_history.last().unwrap();
    assert!((last - mean).abs() <= 1e-12 * mean, "{last} vs {mean}");
    assert!(!sol.status.is_converged());
    match sol.expected_cost_estimate {
        Some(ExpectedCost::Sampled {
            trials: 50,
            std_error,
        }) => {
            assert!(std_error > 0.0 && std_error.is_finite())
        }
        other => panic!("{other:?}"),
    }
    assert_ne!(sol.expected_cost, Some(last));
    assert_eq!(warm.expected_cost_estimate, Some(ExpectedCost::Linearized));
    // without noise the option changes nothing
    let plain = swing_up(true);
    let a = solve(&plain, None, &options(Method::Ilqg)).unwrap();
    let b = solve(&plain, None, &opts).unwrap();
    assert_identical(&a, &b);
    assert_eq!(b.expected_cost_estimate, None);
}
