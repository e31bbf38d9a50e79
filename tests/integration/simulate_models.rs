//! Closed-loop simulation on the paper's torque-driven arm: under additive
//! noise, and after a velocity kick, the feedback gains of an ILQR solve
//! bring the hand closer to the target than the open-loop controls.

use biomech_models::problems::TorqueArmReach;
use ilqr::core::{simulate_solution, solve, AdditiveNoise, Options, SimulationOptions};

/// Mean distance of the final joint angles to the target over the trials.
fn endpoint_error(sim: &ilqr::core::Simulation, target: [f64; 2]) -> f64 {
    (0..sim.trials)
        .map(|t| {
            let x = sim.final_state(t);
            ((x[0] - target[0]).powi(2) + (x[1] - target[1]).powi(2)).sqrt()
        })
        .sum::<f64>()
        / sim.trials as f64
}

#[test]
fn feedback_beats_open_loop_on_the_torque_arm_under_noise() {
    let setup = TorqueArmReach::default();
    let problem = setup.problem().unwrap();
    let solution = solve(&problem, None, &Options::default()).unwrap();
    assert!(solution.status.is_converged());
    let nominal_error = {
        let x = solution.final_state();
        ((x[0] - setup.target[0]).powi(2) + (x[1] - setup.target[1]).powi(2)).sqrt()
    };
    // velocity noise of 0.1 rad/s per 10 ms step (and a little on the angles)
    let noise = AdditiveNoise::diagonal(&[1e-6, 1e-6, 1e-2, 1e-2], 2).unwrap();
    let problem = problem.with_noise(noise).unwrap();
    let run = |open_loop| {
        let o = SimulationOptions {
            trials: 200,
            seed: 14,
            open_loop,
            perturbation: None,
        };
        simulate_solution(&problem, &solution, &o).unwrap()
    };
    let (closed, open) = (run(false), run(true));
    let (e_closed, e_open) = (
        endpoint_error(&closed, setup.target),
        endpoint_error(&open, setup.target),
    );
    println!(
        "torque arm, 200 trials: endpoint error closed loop {e_closed:.4} rad, open loop \
         {e_open:.4} rad (nominal {nominal_error:.4}); mean cost closed {:.3e} ± {:.1e}, open \
         {:.3e} ± {:.1e} (nominal {:.3e})",
        closed.mean_cost(),
        closed.cost_std_error(),
        open.mean_cost(),
        open.cost_std_error(),
        solution.cost
    );
    assert!(e_closed < 0.5 * e_open, "closed {e_closed}, open {e_open}");
    assert!(closed.mean_cost() < open.mean_cost());
}

#[test]
fn feedback_corrects_a_velocity_kick_on_the_torque_arm() {
    let setup = TorqueArmReach::default();
    let problem = setup.problem().unwrap();
    let solution = solve(&problem, None, &Options::default()).unwrap();
    let (n, big_n) = (4, setup.horizon);
    // a torque pulse midway, as a kick of −2 rad/s on the shoulder's velocity
    let mut kick = vec![0.0; big_n * n];
    kick[(big_n / 2) * n + 2] = -2.0;
    let run = |open_loop| {
        let o = SimulationOptions {
            trials: 1,
            seed: 0,
            open_loop,
            perturbation: Some(kick.clone()),
        };
        let sim = simulate_solution(&problem, &solution, &o).unwrap();
        endpoint_error(&sim, setup.target)
    };
    let (closed, open) = (run(false), run(true));
    println!(
        "torque arm kick: endpoint error closed loop {closed:.4} rad, open loop {open:.4} rad"
    );
    assert!(closed < 0.25 * open, "closed {closed}, open {open}");
}

/// The point of iLQG: on the muscle arm under signal-dependent motor noise
/// (σ = 0.03 per step), the policy of iLQG with its sampled objective
/// (`noise_samples = 100`, from the linearised iLQG's controls) costs less in
/// simulation than the ILQR policy on the same noise draws, by more than 2
/// standard errors of the paired difference (about 14 measured), and its
/// expected cost is what the simulation measures. (The linearised iLQG, whose
/// objective no longer depends on μ (issue 33), ends `no_descent` here and
/// its policy costs 1e-3 more than ILQR's, +25 paired SEs:
/// BENCHMARKS.md, "iLQG under simulation".)
#[test]
fn ilqg_beats_ilqr_under_motor_noise_on_the_muscle_arm() {
    use ilqr::core::{solve, Method, Options, SignalDependentNoise};
    use ilqr::models::problems::MuscleArmReach;
    let reach = MuscleArmReach::default();
    let problem = reach
        .problem()
        .unwrap()
        .with_noise(SignalDependentNoise::new(&[0.03; 6], 10).unwrap())
        .unwrap();
    let u0 = reach.initial_controls();
    let solve_with = |method| {
        let options = Options {
            method,
            ..Options::default()
        };
        solve(&problem, Some(&u0), &options).unwrap()
    };
    let (ilqr, linearised) = (solve_with(Method::Ilqr), solve_with(Method::Ilqg));
    let sampled = Options {
        method: Method::Ilqg,
        noise_samples: 100,
        ..Options::default()
    };
    let ilqg = solve(&problem, Some(&linearised.controls), &sampled).unwrap();
    // the sampled objective's stopping tests are the linearised model's
    assert!(ilqr.status.is_converged() && !ilqg.status.is_converged());
    let options = SimulationOptions {
        trials: 2000,
        seed: 1,
        ..SimulationOptions::default()
    };
    let a = simulate_solution(&problem, &ilqr, &options).unwrap();
    let b = simulate_solution(&problem, &ilqg, &options).unwrap();
    let d: Vec<f64> = a.costs.iter().zip(&b.costs).map(|(x, y)| x - y).collect();
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let se = (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
    assert!(mean > 2.0 * se, "ILQR − iLQG = {mean:e} ± {se:e}");
    // and iLQG's expected cost (100 fresh trials) is what the simulation
    // measures
    let expected = ilqg.expected_cost.unwrap();
    let own = ilqg
        .expected_cost_estimate
        .and_then(|e| e.std_error())
        .unwrap();
    let both = (own.powi(2) + b.cost_std_error().powi(2)).sqrt();
    assert!(
        (b.mean_cost() - expected).abs() < 3.0 * both,
        "{} ± {} vs {expected} ± {own}",
        b.mean_cost(),
        b.cost_std_error()
    );
}
