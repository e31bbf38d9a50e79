//! Closed-loop simulation: the noise-free closed loop is the nominal, seeds
//! reproduce trials in any thread count, the Monte-Carlo cost of a linear
//! system matches the exact expected cost, bounds hold, inputs are checked.

use crate::common;

use common::Pendulum;
use ilqr_core::{
    simulate, simulate_solution, solve, AdditiveNoise, Bounds, Dynamics, Error, Euler,
    LinearDynamics, ModelError, ModelResult, Options, Problem, QuadraticCost, SignalDependentNoise,
    Simulation, SimulationOptions, Solution,
};

fn pendulum(bounds: Option<f64>) -> Problem<Euler<Pendulum>, QuadraticCost> {
    let dt = 0.01;
    let cost = QuadraticCost::diagonal(&[0.0; 2], &[1e-3], &[1.0; 2], &[0.0; 2], dt).unwrap();
    let p = Problem::new(
        Euler::new(Pendulum, dt).unwrap(),
        cost,
        vec![std::f64::consts::PI - 0.5, 0.0],
        150,
    )
    .unwrap();
    match bounds {
        Some(b) => p
            .with_bounds(Bounds::new(vec![-b], vec![b]).unwrap())
            .unwrap(),
        None => p,
    }
}

fn solved<D: Dynamics, C: ilqr_core::Cost>(p: &Problem<D, C>) -> Solution {
    let s = solve(p, None, &Options::default()).unwrap();
    assert!(s.status.is_converged(), "{:?}", s.status);
    s
}

fn opts(trials: usize, seed: u64) -> SimulationOptions {
    SimulationOptions {
        trials,
        seed,
        ..SimulationOptions::default()
    }
}

#[test]
fn without_noise_every_trial_is_the_nominal() {
    let p = pendulum(None);
    let s = solved(&p);
    for open_loop in [false, true] {
        let o = SimulationOptions {
            open_loop,
            ..opts(3, 5)
        };
        let sim = simulate_solution(&p, &s, &o).unwrap();
        for t in 0..3 {
            let err = sim
                .trial_states(t)
                .iter()
                .zip(&s.states)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err <= 1e-12, "open_loop = {open_loop}, trial {t}: {err:e}");
            assert_eq!(sim.trial_controls(t), &s.controls[..]);
            assert!((sim.costs[t] - s.cost).abs() <= 1e-12 * s.cost.abs());
        }
        assert_eq!(sim.cost_std_error(), 0.0);
    }
}

fn noisy_pendulum() -> (Problem<Euler<Pendulum>, QuadraticCost>, Solution) {
    let p = pendulum(None);
    let s = solved(&p);
    let p = p
        .with_noise(AdditiveNoise::diagonal(&[1e-6, 1e-4], 1).unwrap())
        .unwrap();
    (p, s)
}

fn in_pool(threads: usize, f: impl FnOnce() -> Simulation + Send) -> Simulation {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn a_seed_gives_the_same_trials_in_any_thread_count() {
    let (p, s) = noisy_pendulum();
    let one = in_pool(1, || simulate_solution(&p, &s, &opts(40, 11)).unwrap());
    let two = in_pool(2, || simulate_solution(&p, &s, &opts(40, 11)).unwrap());
    assert_eq!(one, two); // bit for bit
                          // the noise does act, and each trial differs from the others
    assert!((one.final_state(0)[0] - s.final_state()[0]).abs() > 1e-6);
    assert_ne!(one.final_state(0), one.final_state(1));
    // the first trials of a larger run are the same
    let more = simulate_solution(&p, &s, &opts(60, 11)).unwrap();
    assert_eq!(&more.states[..one.states.len()], &one.states[..]);
    // another seed, other trials
    let other = simulate_solution(&p, &s, &opts(40, 12)).unwrap();
    assert_ne!(other.states, one.states);
    assert_ne!(other.costs, one.costs);
}

#[test]
fn feedback_reduces_the_spread_of_the_endpoint() {
    let (p, s) = noisy_pendulum();
    let spread = |open_loop| {
        let sim = simulate_solution(
            &p,
            &s,
            &SimulationOptions {
                open_loop,
                ..opts(200, 3)
            },
        )
        .unwrap();
        (0..200).map(|t| sim.final_state(t)[0].abs()).sum::<f64>() / 200.0
    };
    let (closed, open) = (spread(false), spread(true));
    assert!(closed < 0.5 * open, "closed {closed:e}, open {open:e}");
}

/// x⁺ = A x + B u + w, w ~ N(0, Σ), quadratic cost, any linear policy:
/// E J = J(x̄, ū) + ½ Σ_k tr(S_{k+1} Σ), with the closed-loop cost-to-go
/// Hessian S_k = Q' + (A+BK)ᵀ S_{k+1} (A+BK) + Kᵀ R' K, S_N = Q_f (Q' = dt Q,
/// R' = dt R, as QuadraticCost weights the running part).
#[test]
fn monte_carlo_cost_of_a_linear_system_matches_the_expected_cost() {
    let (dt, big_n) = (0.1, 30);
    let a = [1.0, dt, 0.0, 1.0];
    let b = [0.0, dt];
    let (q, r, qf) = ([1.0, 0.5], 0.2, [10.0, 2.0]);
    let cov = [4e-3, 1e-3, 1e-3, 2e-2];
    let cost = QuadraticCost::diagonal(&q, &[r], &qf, &[1.0, 0.0], dt).unwrap();
    let sys = LinearDynamics::new(a.to_vec(), b.to_vec(), 2, 1).unwrap();
    let p = Problem::new(sys, cost, vec![0.0, 0.0], big_n).unwrap();
    let s = solved(&p);
    let p = p.with_noise(AdditiveNoise::new(&cov, 1).unwrap()).unwrap();
    // S backwards, accumulating ½ tr(S_{k+1} Σ) for k = N−1 … 0
    let mut sm = [qf[0], 0.0, 0.0, qf[1]];
    let mut extra = 0.0;
    for k in (0..big_n).rev() {
        extra += 0.5
            * (0..2)
                .flat_map(|i| (0..2).map(move |j| (i, j)))
                .map(|(i, j)| sm[i * 2 + j] * cov[j * 2 + i])
                .sum::<f64>();
        let kg = s.gain(k);
        // closed loop F = A + B K
        let f: Vec<f64> = (0..4).map(|ij| a[ij] + b[ij / 2] * kg[ij % 2]).collect();
        let mut next = [0.0; 4];
        for i in 0..2 {
            for j in 0..2 {
                let mut v = (0..2)
                    .flat_map(|l| (0..2).map(move |o| (l, o)))
                    .map(|(l, o)| f[l * 2 + i] * sm[l * 2 + o] * f[o * 2 + j])
                    .sum::<f64>();
                v += kg[i] * dt * r * kg[j];
                if i == j {
                    v += dt * q[i];
                }
                next[i * 2 + j] = v;
            }
        }
        sm = next;
    }
    let expected = s.cost + extra;
    let trials = 20_000;
    let sim = simulate_solution(&p, &s, &opts(trials, 2026)).unwrap();
    let (mean, se) = (sim.mean_cost(), sim.cost_std_error());
    println!(
        "Monte Carlo {mean:.6} ± {se:.6} ({trials} trials), expected {expected:.6} \
         (nominal {:.6}), off by {:.2} standard errors",
        s.cost,
        (mean - expected) / se
    );
    assert!(
        extra > 0.1 * s.cost,
        "the noise must matter: {extra} vs {}",
        s.cost
    );
    assert!(
        (mean - expected).abs() < 3.0 * se,
        "{mean} vs {expected} ± {se}"
    );
}

#[test]
fn commanded_controls_stay_in_the_bounds_and_feedback_saturates() {
    let p = pendulum(Some(4.0));
    let s = solved(&p);
    let p = p
        .with_noise(AdditiveNoise::diagonal(&[1e-4, 1e-2], 1).unwrap())
        .unwrap();
    let sim = simulate_solution(&p, &s, &opts(50, 9)).unwrap();
    assert!(sim.controls.iter().all(|u| (-4.0..=4.0).contains(u)));
    assert!(sim.controls.iter().any(|u| u.abs() == 4.0));
    // control noise: the noisy control is clamped too, the commanded one stays
    let p = p
        .with_noise(SignalDependentNoise::new(&[0.5], 2).unwrap())
        .unwrap();
    let sim = simulate_solution(&p, &s, &opts(50, 9)).unwrap();
    assert!(sim.controls.iter().all(|u| (-4.0..=4.0).contains(u)));
    assert!(sim.controls.iter().any(|u| u.abs() == 4.0));
    assert!(sim.costs.iter().all(|c| c.is_finite()));
}

#[test]
fn a_perturbation_is_added_to_the_next_state() {
    // x⁺ = x + u open loop: a kick d at step 3 shifts every later state by d
    let sys = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1).unwrap();
    let cost = QuadraticCost::diagonal(&[0.0], &[1.0], &[1.0], &[0.0], 1.0).unwrap();
    let p = Problem::new(sys, cost, vec![1.0], 6).unwrap();
    let xs = [1.0; 7];
    let mut d = vec![0.0; 6];
    d[3] = 0.25;
    let o = SimulationOptions {
        trials: 1,
        open_loop: true,
        perturbation: Some(d.clone()),
        ..SimulationOptions::default()
    };
    let sim = simulate(&p, &xs, &[0.0; 6], &[-1.0; 6], &o).unwrap();
    assert_eq!(sim.trial_states(0), &[1.0, 1.0, 1.0, 1.0, 1.25, 1.25, 1.25]);
    // closed loop with u = −(x − x̄) cancels the kick in one step
    let o = SimulationOptions {
        open_loop: false,
        ..o
    };
    let sim = simulate(&p, &xs, &[0.0; 6], &[-1.0; 6], &o).unwrap();
    assert_eq!(sim.trial_states(0), &[1.0, 1.0, 1.0, 1.0, 1.25, 1.0, 1.0]);
    assert_eq!(sim.control(0, 4), &[-0.25]);
}

#[test]
fn bad_inputs_are_named() {
    let sys = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1).unwrap();
    let cost = QuadraticCost::diagonal(&[0.0], &[1.0], &[1.0], &[0.0], 1.0).unwrap();
    let p = Problem::new(sys, cost, vec![1.0], 4).unwrap();
    let (xs, us, ks) = (vec![0.0; 5], vec![0.0; 4], vec![0.0; 4]);
    let o = SimulationOptions::default();
    let name = |r: Result<Simulation, Error>| match r {
        Err(Error::Dimension { what, .. })
        | Err(Error::NonFinite { what, .. })
        | Err(Error::Invalid { what, .. }) => what,
        other => panic!("expected an input error, got {other:?}"),
    };
    assert_eq!(name(simulate(&p, &xs[..4], &us, &ks, &o)), "states");
    assert_eq!(name(simulate(&p, &xs, &us[..3], &ks, &o)), "controls");
    assert_eq!(name(simulate(&p, &xs, &us, &[0.0; 8], &o)), "gains");
    let mut bad = ks.clone();
    bad[2] = f64::NAN;
    assert_eq!(name(simulate(&p, &xs, &us, &bad, &o)), "gains");
    let mut bad = xs.clone();
    bad[4] = f64::INFINITY;
    assert_eq!(name(simulate(&p, &bad, &us, &ks, &o)), "states");
    let zero = SimulationOptions {
        trials: 0,
        ..SimulationOptions::default()
    };
    assert_eq!(name(simulate(&p, &xs, &us, &ks, &zero)), "trials");
    let short = SimulationOptions {
        perturbation: Some(vec![0.0; 3]),
        ..SimulationOptions::default()
    };
    assert_eq!(name(simulate(&p, &xs, &us, &ks, &short)), "perturbation");
    let nan = SimulationOptions {
        perturbation: Some(vec![0.0, f64::NAN, 0.0, 0.0]),
        ..SimulationOptions::default()
    };
    assert_eq!(name(simulate(&p, &xs, &us, &ks, &nan)), "perturbation");
    let huge = SimulationOptions {
        trials: usize::MAX / 2,
        ..SimulationOptions::default()
    };
    assert_eq!(name(simulate(&p, &xs, &us, &ks, &huge)), "trials");
}

/// x⁺ = x + u, undefined (a domain error) beyond |x| = 1, and a plain error
/// beyond |x| = 10.
struct Fragile;
impl Dynamics for Fragile {
    fn state_dim(&self) -> usize {
        1
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn step(&self, x: &[f64], u: &[f64], _k: usize, next: &mut [f64]) -> ModelResult<()> {
        if x[0].abs() > 10.0 {
            return Err(ModelError::msg("far out"));
        }
        if x[0].abs() > 1.0 {
            return Err(ModelError::domain("outside"));
        }
        next[0] = x[0] + u[0];
        Ok(())
    }
}

#[test]
fn a_failed_trial_stops_with_an_infinite_cost_and_other_errors_are_returned() {
    let cost = QuadraticCost::diagonal(&[0.0], &[1.0], &[1.0], &[0.0], 1.0).unwrap();
    let p = Problem::new(Fragile, cost, vec![0.0], 5).unwrap();
    let (xs, ks) = (vec![0.0; 6], vec![0.0; 5]);
    let o = SimulationOptions {
        trials: 2,
        ..SimulationOptions::default()
    };
    // u = 0.6: x = 0, 0.6, 1.2, then the step from 1.2 is outside the domain
    let sim = simulate(&p, &xs, &[0.6; 5], &ks, &o).unwrap();
    assert_eq!(sim.costs, [f64::INFINITY; 2]);
    assert_eq!(&sim.trial_states(1)[..3], &[0.0, 0.6, 1.2]);
    assert!(sim.trial_states(1)[3..].iter().all(|v| v.is_nan()));
    assert_eq!(&sim.trial_controls(1)[..2], &[0.6, 0.6]);
    assert!(sim.trial_controls(1)[2..].iter().all(|v| v.is_nan()));
    assert!(sim.mean_cost().is_infinite() && sim.cost_std_error().is_nan());
    // a plain model error ends the simulation with it
    match simulate(&p, &xs, &[0.6, 10.0, 0.0, 0.0, 0.0], &ks, &o) {
        Err(Error::Model(e)) => assert_eq!(e.to_string(), "far out"),
        other => panic!("expected the model error, got {other:?}"),
    }
}
