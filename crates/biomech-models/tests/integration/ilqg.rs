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
