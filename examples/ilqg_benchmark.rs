//! Feedback under noise (issue 33): for each policy — open loop (ILQR's
//! controls, no gains), ILQR's gains, iLQG's (linearised expected cost) —
//! iLQG with its sampled objective (`noise_samples`) — the expected cost it
//! reports against the Monte-Carlo mean ± SEM of its
//! closed loop over 2000 trials, all policies on the same noise draws
//! (`simulate` with one seed), the paired difference to ILQR's gains, the
//! RMS joint-angle error at T, the solver's iterations, status and time
//! (median of 3 solves; the sampled iLQG's includes the linearised solve it
//! starts from, and so do its iterations). `--samples S` (default 100) sets the sampled
//! iLQG's `noise_samples`. Problems: the muscle arm reach under signal-
//! dependent motor noise on all six muscles at σ = 0.03, 0.1, 0.2, 0.5, and
//! the torque arm reach under additive velocity noise and under
//! multiplicative torque noise.
//!
//! `cargo run --release --example ilqg_benchmark [-- --trials T]`

use std::sync::Arc;
use std::time::Instant;

use ilqr::core::{
    simulate, solve, AdditiveNoise, Dynamics, Method, Noise, Options, Problem, QuadraticCost,
    SignalDependentNoise, SimulationOptions, Solution,
};
use ilqr::models::problems::{MuscleArmReach, TorqueArmReach};

/// The seed of every policy's trials (common draws).
const SEED: u64 = 2026;

/// A policy: its name, the solve it comes from, whether it ignores the gains.
struct Policy {
    name: &'static str,
    options: Options,
    open_loop: bool,
}

fn policies(samples: usize) -> Vec<Policy> {
    let with = |method| Options {
        method,
        ..Options::default()
    };
    vec![
        Policy {
            name: "open loop",
            options: with(Method::Ilqr),
            open_loop: true,
        },
        Policy {
            name: "ILQR gains",
            options: with(Method::Ilqr),
            open_loop: false,
        },
        Policy {
            name: "iLQG",
            options: with(Method::Ilqg),
            open_loop: false,
        },
        Policy {
            name: "iLQG sampled",
            options: Options {
                noise_samples: samples,
                ..with(Method::Ilqg)
            },
            open_loop: false,
        },
    ]
}

/// Mean and standard error of `v`.
fn mean_se(v: &[f64]) -> (f64, f64) {
    let t = v.len() as f64;
    let mean = v.iter().sum::<f64>() / t;
    let var = v.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (t - 1.0);
    (mean, (var / t).sqrt())
}

/// Solves `problem` with `options` three times; the last solution and the
/// median time (ms).
fn timed_solve<D, C>(
    problem: &Problem<D, C>,
    u0: &[f64],
    options: &Options,
) -> Result<(Solution, f64), Box<dyn std::error::Error>>
where
    D: Dynamics + Sync,
    C: ilqr::core::Cost + Sync,
{
    let mut times = Vec::new();
    let mut sol = None;
    for _ in 0..3 {
        let t = Instant::now();
        let mut s = if options.noise_samples > 0 {
            // the sampled objective from the linearised iLQG's solution
            let first = Options {
                noise_samples: 0,
                ..options.clone()
            };
            let warm = solve(problem, Some(u0), &first)?;
            let mut s = solve(problem, Some(&warm.controls), options)?;
            s.iterations += warm.iterations;
            s
        } else {
            solve(problem, Some(u0), options)?
        };
        times.push(t.elapsed().as_secs_f64() * 1e3);
        s.time = t.elapsed().as_secs_f64();
        sol = Some(s);
    }
    times.sort_by(f64::total_cmp);
    Ok((sol.ok_or("no solve")?, times[1]))
}

/// One problem's rows of the table.
fn rows<D>(
    label: &str,
    problem: &Problem<D, QuadraticCost>,
    u0: &[f64],
    target: [f64; 2],
    trials: usize,
    samples: usize,
) -> Result<(), Box<dyn std::error::Error>>
where
    D: Dynamics + Sync,
{
    let sim_options = |open_loop| SimulationOptions {
        trials,
        seed: SEED,
        open_loop,
        perturbation: None,
    };
    let mut reference: Option<Vec<f64>> = None;
    let mut ilqr_ms = f64::NAN;
    for policy in policies(samples) {
        let (sol, ms) = timed_solve(problem, u0, &policy.options)?;
        let sim = simulate(
            problem,
            &sol.states,
            &sol.controls,
            &sol.gains,
            &sim_options(policy.open_loop),
        )?;
        let (mean, se) = mean_se(&sim.costs);
        let sq: Vec<f64> = (0..trials)
            .map(|t| {
                let x = sim.final_state(t);
                (x[0] - target[0]).powi(2) + (x[1] - target[1]).powi(2)
            })
            .collect();
        let rms = (sq.iter().sum::<f64>() / trials as f64).sqrt();
        let paired = match &reference {
            Some(r) if policy.name != "ILQR gains" => {
                let d: Vec<f64> = sim.costs.iter().zip(r).map(|(a, b)| a - b).collect();
                let (m, s) = mean_se(&d);
                format!("{m:+.3e} ± {s:.1e} ({:+.1} SE)", m / s)
            }
            _ => "-".to_string(),
        };
        if policy.name == "ILQR gains" {
            reference = Some(sim.costs.clone());
            ilqr_ms = ms;
        }
        let (reported, ratio, noise_ratio) = match (policy.open_loop, sol.expected_cost) {
            (false, Some(e)) => (
                match sol.expected_cost_estimate.and_then(|e| e.std_error()) {
                    Some(se) => format!("{e:.4e} ± {se:.1e}"),
                    None => format!("{e:.4e}"),
                },
                format!("{:.3}", e / mean),
                format!("{:.3}", (e - sol.cost) / (mean - sol.cost)),
            ),
            _ => (format!("({:.4e})", sol.cost), "-".into(), "-".into()),
        };
        println!(
            "| {label} | {} | {reported} | {mean:.4e} ± {se:.1e} | {ratio} | {noise_ratio} | {paired} | {:.2} | {} | {} | {ms:.1} | {} |",
            policy.name,
            rms * 1e3,
            if policy.open_loop { 0 } else { sol.iterations },
            sol.status.name(),
            if policy.open_loop {
                "-".to_string()
            } else {
                format!("{:.1}", ms / ilqr_ms)
            },
        );
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let trials = match args.iter().position(|a| a == "--trials") {
        Some(i) => args.get(i + 1).ok_or("--trials needs a value")?.parse()?,
        None => 2000,
    };
    let samples = match args.iter().position(|a| a == "--samples") {
        Some(i) => args.get(i + 1).ok_or("--samples needs a value")?.parse()?,
        None => 100,
    };
    println!(
        "| problem | policy | reported expected cost | Monte Carlo mean ± SEM | reported / MC | \
         noise part, reported / MC | paired vs ILQR gains | RMS angle error at T (mrad) | its | \
         status | solve ms | × ILQR |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let reach = MuscleArmReach::default();
    for sigma in [0.03, 0.1, 0.2, 0.5] {
        let noise = SignalDependentNoise::new(&[sigma; 6], 10)?;
        let problem = reach.problem()?.with_noise(noise)?;
        rows(
            &format!("muscle arm σ = {sigma}"),
            &problem,
            &reach.initial_controls(),
            reach.target,
            trials,
            samples,
        )?;
    }
    let torque = TorqueArmReach::default();
    let noises: [(&str, Arc<dyn Noise>); 2] = [
        (
            "torque arm, additive (velocity sd 0.05 rad/s per step)",
            Arc::new(AdditiveNoise::diagonal(&[0.0, 0.0, 0.0025, 0.0025], 2)?),
        ),
        (
            "torque arm, multiplicative σ = 0.5",
            Arc::new(SignalDependentNoise::new(&[0.5, 0.5], 4)?),
        ),
    ];
    for (label, noise) in noises {
        let problem = torque.problem()?.with_shared_noise(noise)?;
        rows(
            label,
            &problem,
            &torque.initial_controls(),
            torque.target,
            trials,
            samples,
        )?;
    }
    Ok(())
}
