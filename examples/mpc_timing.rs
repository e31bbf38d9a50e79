//! Receding-horizon control on the paper's arms after an elbow kick: the
//! per-step time of a warm-started `Mpc` and the closed-loop cost, against
//! re-solving to convergence at every step.
//!
//! The plant is the planning model itself (no noise) with the kick of
//! `tests/integration/mpc_models.rs`: +1 rad/s of elbow velocity after step 20. For
//! each arm, window (`receding`: 50 steps ahead at every step;
//! `shrinking`: the rest of the 50-step movement) and cap on iterations
//! per step (1, 3, and 200 = converged), the closed loop runs `R` times
//! (`simulate_policy` with `R` trials, the controller reset before each).
//! Times are `Mpc::last_step().time`; the first step of a loop is the cold
//! solve (to convergence from the default initial controls) and is
//! reported on its own. Δ cost is relative to the converged run of the
//! same window. The open-loop and fixed-law costs replay the unperturbed
//! optimum (without and with its gains) on the kicked plant.
//!
//! `cargo run --release --example mpc_timing [-- R]` (default R = 10,
//! ≈ 20 s; BENCHMARKS.md used 20);
//! with `MPC_TIMING_STEPS=1` in the environment it also prints each
//! step's iterations and time in the first loop of every run, and with
//! `MPC_TIMING_SECOND_ORDER=1` the warm steps switch to second-order terms
//! near convergence as a solve does (`second_order_below` of
//! `Options::default()`, instead of the controller's default 0).

use ilqr::core::mpc::{Horizon, Mpc, MpcOptions};
use ilqr::core::simulate::Policy;
use ilqr::core::{
    simulate_policy, simulate_solution, solve, Cost, Dynamics, Error, Options, Problem,
    SimulationOptions, Status,
};
use ilqr::models::problems::{MuscleArmReach, TorqueArmReach};

/// An `Mpc` that records every step's time, iterations and status.
struct Recorded<P> {
    mpc: P,
    /// (t, seconds, iterations, status) of every step of every trial.
    steps: Vec<(usize, f64, usize, Status)>,
}

impl<D: Dynamics, C: Cost> Policy for Recorded<Mpc<D, C>> {
    fn control(&mut self, x: &[f64], k: usize, u: &mut [f64]) -> Result<(), Error> {
        u.copy_from_slice(self.mpc.step(x, k)?);
        let s = self.mpc.last_step();
        self.steps.push((s.t, s.time, s.iterations, s.status));
        Ok(())
    }
    fn reset(&mut self) {
        self.mpc.reset();
    }
}

/// The `q`-quantile (0..=1, nearest rank) of sorted values.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let i = ((sorted.len() as f64 * q).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    quantile(values, 0.5)
}

struct Row {
    horizon: &'static str,
    iters: usize,
    first_ms: f64,
    median_ms: f64,
    p90_ms: f64,
    max_ms: f64,
    mean_iterations: f64,
    max_iterations: usize,
    statuses: String,
    cost: f64,
}

fn run_arm<D: Dynamics + Sync, C: Cost + Sync>(
    name: &str,
    problem: &Problem<D, C>,
    u_init: &[f64],
    repeats: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let (n, big_n) = (problem.state_dim(), problem.horizon);
    let mut kick = vec![0.0; big_n * n];
    kick[20 * n + 3] = 1.0;
    let sim = SimulationOptions {
        trials: repeats,
        perturbation: Some(kick),
        ..SimulationOptions::default()
    };
    let optimum = solve(problem, Some(u_init), &Options::default())?;
    let one = SimulationOptions {
        trials: 1,
        ..sim.clone()
    };
    let open = simulate_solution(
        problem,
        &optimum,
        &SimulationOptions {
            open_loop: true,
            ..one.clone()
        },
    )?
    .costs[0];
    let fixed = simulate_solution(problem, &optimum, &one)?.costs[0];

    let second_order_below = if std::env::var_os("MPC_TIMING_SECOND_ORDER").is_some() {
        Options::default().second_order_below
    } else {
        MpcOptions::default().solver.second_order_below
    };
    let mut rows = Vec::new();
    for (label, horizon) in [
        ("receding", Horizon::Receding),
        ("shrinking", Horizon::Shrinking),
    ] {
        for iters in [1, 3, 200] {
            let options = MpcOptions {
                initial_controls: Some(u_init.to_vec()),
                horizon,
                solver: Options {
                    max_iter: iters,
                    second_order_below,
                    ..MpcOptions::default().solver
                },
                ..MpcOptions::default()
            };
            let mut policy = Recorded {
                mpc: Mpc::new(problem, options)?,
                steps: Vec::with_capacity(repeats * big_n),
            };
            let out = simulate_policy(problem, &mut policy, &sim)?;
            if std::env::var_os("MPC_TIMING_STEPS").is_some() {
                let its: Vec<String> = policy.steps[..big_n]
                    .iter()
                    .map(|s| format!("{}:{:.0}", s.2, s.1 * 1e6))
                    .collect();
                println!(
                    "{name}, {label}, cap {iters}: iterations:µs per step {}",
                    its.join(" ")
                );
            }
            let cost = out.costs[0];
            assert!(
                out.costs.iter().all(|&c| c == cost),
                "{name}: the loops differ between repeats"
            );
            let mut first: Vec<f64> = Vec::new();
            let mut later: Vec<f64> = Vec::new();
            let (mut its, mut max_its) = (0usize, 0usize);
            let mut statuses: Vec<(&'static str, usize)> = Vec::new();
            for &(t, time, i, status) in &policy.steps {
                if t == 0 {
                    first.push(time * 1e3);
                    continue;
                }
                later.push(time * 1e3);
                its += i;
                max_its = max_its.max(i);
                match statuses.iter_mut().find(|(s, _)| *s == status.name()) {
                    Some((_, count)) => *count += 1,
                    None => statuses.push((status.name(), 1)),
                }
            }
            later.sort_by(f64::total_cmp);
            let steps = later.len();
            rows.push(Row {
                horizon: label,
                iters,
                first_ms: median(&mut first),
                median_ms: quantile(&later, 0.5),
                p90_ms: quantile(&later, 0.9),
                max_ms: later[steps - 1],
                mean_iterations: its as f64 / steps as f64,
                max_iterations: max_its,
                statuses: statuses
                    .iter()
                    .map(|(s, c)| format!("{s} {:.0}%", 100.0 * *c as f64 / steps as f64))
                    .collect::<Vec<_>>()
                    .join(", "),
                cost,
            });
        }
    }

    println!(
        "\n### {name} (N = {big_n}, {repeats} loops; open loop {open:.6e}, fixed law \
         {fixed:.6e}, unperturbed optimum {:.6e})\n",
        optimum.cost
    );
    println!(
        "| window | its/step cap | first step (cold) ms | median ms | p90 ms | max ms | \
         mean its | max its | statuses (steps ≥ 1) | closed-loop cost | Δ vs converged |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let converged = rows
            .iter()
            .find(|c| c.horizon == r.horizon && c.iters == 200)
            .map_or(f64::NAN, |c| c.cost);
        println!(
            "| {} | {} | {:.3} | {:.4} | {:.4} | {:.4} | {:.2} | {} | {} | {:.6e} | {:+.2e} |",
            r.horizon,
            r.iters,
            r.first_ms,
            r.median_ms,
            r.p90_ms,
            r.max_ms,
            r.mean_iterations,
            r.max_iterations,
            r.statuses,
            r.cost,
            r.cost / converged - 1.0
        );
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repeats = match std::env::args().nth(1) {
        Some(r) => r.parse()?,
        None => 10,
    };
    let s = TorqueArmReach::default();
    run_arm("torque arm", &s.problem()?, &s.initial_controls(), repeats)?;
    let s = MuscleArmReach::default();
    run_arm("muscle arm", &s.problem()?, &s.initial_controls(), repeats)?;
    Ok(())
}
