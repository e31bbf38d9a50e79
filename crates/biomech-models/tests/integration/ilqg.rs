//! iLQG on the muscle arm under signal-dependent motor noise on all six
//! muscles: its objective (the expected cost, `cost_history`) never rises
//! and does not depend on the regularisation it starts from.

use biomech_models::MuscleArmReach;
use ilqr_core::{solve, Method, Options, SignalDependentNoise};

/// At σ = 0.5 the expected cost rose at 36 of 120 accepted steps before it
/// was measured with the unregularised backward pass (the same controls
/// reported 8.4e-6 with `mu_init = 0` and 8.3e-4 with `mu_init = 1e4`).
#[test]
fn the_muscle_arms_expected_cost_never_rises() {
    let reach = MuscleArmReach::default();
    let u0 = reach.initial_controls();
    for sigma in [0.2, 0.5] {
        let problem = reach
            .problem()
            .unwrap()
            .with_noise(SignalDependentNoise::new(&[sigma; 6], 10).unwrap())
            .unwrap();
        let options = Options {
            method: Method::Ilqg,
            ..Options::default()
        };
        let sol = solve(&problem, Some(&u0), &options).unwrap();
        let rises: Vec<usize> = (1..sol.cost_history.len())
            .filter(|&i| sol.cost_history[i] > sol.cost_history[i - 1])
            .collect();
        assert!(rises.is_empty(), "sigma {sigma}: rises at {rises:?}");
        assert_eq!(sol.cost_history.last().copied(), sol.expected_cost);
        assert_eq!(sol.deterministic_cost_history.last(), Some(&sol.cost));
        let at = |mu_init: f64| {
            let o = Options {
                mu_init,
                max_iter: 0,
                ..options.clone()
            };
            solve(&problem, Some(&sol.controls), &o)
                .unwrap()
                .expected_cost
                .unwrap()
        };
        assert_eq!(at(0.0), at(1e4), "sigma {sigma}");
    }
}

/// Mean and standard error of `v`.
fn mean_se(v: &[f64]) -> (f64, f64) {
    let t = v.len() as f64;
    let mean = v.iter().sum::<f64>() / t;
    let var = v.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (t - 1.0);
    (mean, (var / t).sqrt())
}

/// iLQG with its sampled objective (`noise_samples = 100`, started from
/// the linearised iLQG's controls) on the muscle arm at σ = 0.2 and 0.5:
/// its reported expected cost is within 10 % (or 2 standard errors) of a
/// seeded Monte Carlo estimate of its own policy (1000 trials on draws it
/// did not optimise on), and its closed loop costs no more than ILQR's
/// gains' on the same draws (paired). The linearised iLQG's expected cost
/// is 3× (σ = 0.2) to 170× (σ = 0.5) below its Monte Carlo mean.
#[test]
fn the_sampled_ilqg_expects_what_simulation_measures() {
    use ilqr_core::{simulate_solution, ExpectedCost, SimulationOptions};
    let reach = MuscleArmReach::default();
    let u0 = reach.initial_controls();
    for sigma in [0.2, 0.5] {
        let problem = reach
            .problem()
            .unwrap()
            .with_noise(SignalDependentNoise::new(&[sigma; 6], 10).unwrap())
            .unwrap();
        let linearised = Options {
            method: Method::Ilqg,
            ..Options::default()
        };
        let warm = solve(&problem, Some(&u0), &linearised).unwrap();
        let sampled = Options {
            noise_samples: 100,
            ..linearised.clone()
        };
        let sol = solve(&problem, Some(&warm.controls), &sampled).unwrap();
        assert!(!sol.status.is_converged(), "{:?}", sol.status);
        let Some(ExpectedCost::Sampled { trials, std_error }) = sol.expected_cost_estimate else {
            panic!("{:?}", sol.expected_cost_estimate)
        };
        assert_eq!(trials, 100);
        let expected = sol.expected_cost.unwrap();
        let mc = SimulationOptions {
            trials: 1000,
            seed: 1,
            ..SimulationOptions::default()
        };
        let (mean, se) = mean_se(&simulate_solution(&problem, &sol, &mc).unwrap().costs);
        let both = (std_error.powi(2) + se.powi(2)).sqrt();
        assert!(
            (expected - mean).abs() <= (0.1 * mean).max(2.0 * both),
            "sigma {sigma}: expected {expected:e} ± {std_error:e}, simulated {mean:e} ± {se:e}"
        );
        // the paired comparison with ILQR's gains on the same draws
        let ilqr = solve(&problem, Some(&u0), &Options::default()).unwrap();
        let theirs = simulate_solution(&problem, &ilqr, &mc).unwrap().costs;
        let ours = simulate_solution(&problem, &sol, &mc).unwrap().costs;
        let d: Vec<f64> = ours.iter().zip(&theirs).map(|(a, b)| a - b).collect();
        let (diff, diff_se) = mean_se(&d);
        assert!(
            diff <= 2.0 * diff_se,
            "sigma {sigma}: sampled iLQG − ILQR gains {diff:e} ± {diff_se:e}"
        );
    }
}
