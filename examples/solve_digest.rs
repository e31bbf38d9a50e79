//! A digest of many solves, bit for bit: for every method on the paper's
//! three problems (from their default starts and seeded random ones), on
//! random linear-quadratic problems with and without bounds, on the
//! 3-segment arm, under noise (iLQG, closed-loop simulation), warm starts,
//! batches and a receding-horizon controller, one line each with the status,
//! the iteration count, the cost and a hash of every bit of the result
//! (states, controls, gains, feedforward, costs, the trace but its times,
//! the evaluation counts).
//!
//! A refactoring that must not change any solve compares this output before
//! and after (`diff`): `cargo run --release --example solve_digest > a.txt`.

use biomech_models::reach::{ChainReach, Target};
use ilqr::bench_problems::{lq_problem, CONVERGENCE_SEED};
use ilqr::core::mpc::{Mpc, MpcOptions};
use ilqr::core::{
    simulate_policy, simulate_solution, solve_many, AdditiveNoise, Bounds, Cost, Dynamics, Method,
    Options, Problem, SignalDependentNoise, SimulationOptions, Solution, Solver, WarmStart,
};
use ilqr::models::{MuscleArmReach, PendulumSwingUp, TorqueArmReach};
use std::error::Error;

/// FNV-1a over the bits of a sequence of floats and counts.
#[derive(Default)]
struct Hash(u64);

impl Hash {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn floats(&mut self, v: &[f64]) {
        self.word(v.len() as u64);
        for x in v {
            self.word(x.to_bits());
        }
    }
}

fn digest(s: &Solution) -> u64 {
    let mut h = Hash::new();
    h.floats(&s.states);
    h.floats(&s.controls);
    h.floats(&s.gains);
    h.floats(&s.feedforward);
    h.floats(&[s.cost, s.gradient_norm, s.expected_cost.unwrap_or(f64::NAN)]);
    h.floats(&s.cost_history);
    h.word(s.iterations as u64);
    for r in &s.trace {
        h.word(r.iteration as u64);
        h.floats(&[
            r.cost,
            r.expected_reduction,
            r.actual_reduction,
            r.regularization,
            r.step,
            r.gradient_norm,
        ]);
        h.word(r.accepted as u64);
    }
    let e = &s.evaluations;
    for c in [
        e.dynamics,
        e.jacobians,
        e.second_derivatives,
        e.cost,
        e.cost_derivatives,
    ] {
        h.word(c as u64);
    }
    h.0
}

fn line(name: &str, s: &Solution) {
    println!(
        "{name}: {} {} its, cost {:e}, {:016x}",
        s.status.name(),
        s.iterations,
        s.cost,
        digest(s)
    );
}

fn every_method<D: Dynamics, C: Cost>(
    name: &str,
    problem: &Problem<D, C>,
    starts: &[(String, Vec<f64>)],
    options: &Options,
) -> Result<(), Box<dyn Error>> {
    let mut solver = Solver::new(problem)?;
    for method in Method::ALL {
        let options = Options {
            method,
            ..options.clone()
        };
        for (start, u0) in starts {
            let sol = solver.solve(Some(u0), &options)?;
            line(&format!("{name} {method} {start}"), &sol);
        }
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn Error>> {
    let quick = std::env::args().any(|a| a == "--quick");
    let randoms = if quick { 1 } else { 3 };
    let opts = Options::default();

    // the paper's problems, every method, default and random starts
    let pend = PendulumSwingUp::default();
    let starts = vec![("default".to_string(), pend.initial_controls())];
    every_method("pendulum", &pend.problem()?, &starts, &opts)?;
    let torque = TorqueArmReach::default();
    let starts = vec![("default".to_string(), torque.initial_controls())];
    every_method("torque", &torque.problem()?, &starts, &opts)?;
    let muscle = MuscleArmReach::default();
    let mut starts = vec![("default".to_string(), muscle.initial_controls())];
    for i in 0..randoms {
        starts.push((
            format!("random{i}"),
            muscle.random_initial_controls(CONVERGENCE_SEED + i),
        ));
    }
    let muscle_problem = muscle.problem()?;
    every_method("muscle", &muscle_problem, &starts, &opts)?;
    // the better setting for musculoskeletal models, and Gauss-Newton only
    let tuned = Options {
        mu_init: 1.0,
        first_step_ratio: 0.0,
        ..Options::default()
    };
    let gn = Options {
        second_order_below: 0.0,
        ..Options::default()
    };
    for (tag, o) in [("tuned", &tuned), ("gn", &gn)] {
        let sol = Solver::new(&muscle_problem)?.solve(Some(&starts[0].1), o)?;
        line(&format!("muscle ilqr {tag}"), &sol);
    }

    // random LQ problems, unbounded and bounded
    for (n, m, horizon) in [(2, 1, 30), (4, 2, 40), (5, 3, 25), (10, 6, 40), (20, 8, 20)] {
        let p = lq_problem(n, m, horizon)?;
        let u0: Vec<f64> = (0..horizon * m)
            .map(|i| ((i * 7919) % 13) as f64 / 13.0 - 0.5)
            .collect();
        let starts = vec![("u0".to_string(), u0)];
        every_method(&format!("lq{n}x{m}x{horizon}"), &p, &starts, &opts)?;
        let b = p
            .clone()
            .with_bounds(Bounds::new(vec![-0.3; m], vec![0.2; m])?)?;
        every_method(&format!("lq{n}x{m}x{horizon} bounded"), &b, &starts, &opts)?;
    }

    // the 3-segment arm from its model file, ILQR and DDP
    let arm = biomech_models::load("models/three_segment_arm.json")?;
    let reach = ChainReach::new(arm, vec![0.2, 0.5, 0.0], Target::Hand([0.1, 0.5]));
    let problem = reach.problem()?;
    for method in [Method::Ilqr, Method::Ddp] {
        let o = Options {
            method,
            max_iter: if quick { 20 } else { 60 },
            ..Options::default()
        };
        let sol = Solver::new(&problem)?.solve(Some(&reach.initial_controls()), &o)?;
        line(&format!("three-segment {method}"), &sol);
    }

    // noise: iLQG and closed-loop simulation
    let noisy = muscle_problem
        .clone()
        .with_noise(SignalDependentNoise::new(&[0.5; 6], 10)?)?;
    for method in [Method::Ilqg, Method::Ilqr] {
        let o = Options {
            method,
            ..Options::default()
        };
        let sol = Solver::new(&noisy)?.solve(Some(&muscle.initial_controls()), &o)?;
        line(&format!("muscle noisy {method}"), &sol);
        let sim = simulate_solution(
            &noisy,
            &sol,
            &SimulationOptions {
                trials: 20,
                seed: 3,
                ..Default::default()
            },
        )?;
        let mut h = Hash::new();
        h.floats(&sim.costs);
        h.floats(&sim.states);
        println!("muscle noisy {method} simulated: {:016x}", h.0);
    }
    let torque_problem = torque.problem()?;
    let noisy_torque = torque_problem
        .clone()
        .with_noise(AdditiveNoise::diagonal(&[1e-6, 1e-6, 1e-2, 1e-2], 2)?)?;
    let o = Options {
        method: Method::Ilqg,
        ..Options::default()
    };
    let sol = Solver::new(&noisy_torque)?.solve(None, &o)?;
    line("torque additive ilqg", &sol);

    // warm starts
    let mut solver = Solver::new(&muscle_problem)?;
    let first = solver.solve(Some(&muscle.initial_controls()), &opts)?;
    let mut shifted = first.controls.clone();
    for u in &mut shifted {
        *u *= 1.03;
    }
    for warm in [
        WarmStart::default(),
        WarmStart {
            gains: true,
            regularization: true,
        },
    ] {
        let sol = solver.solve_from(&first.states, &shifted, warm, &opts)?;
        line(&format!("muscle warm {warm:?}"), &sol);
    }

    // a batch
    let randoms: Vec<Vec<f64>> = starts[1..].iter().map(|s| s.1.clone()).collect();
    let batch = solve_many(&muscle_problem, &randoms, &opts)?;
    for (i, s) in batch.solutions.iter().enumerate() {
        line(&format!("muscle batch {i}"), s);
    }

    // MPC after a kick, one iteration per step and converged steps
    for max_iter in [1, 200] {
        let mut options = MpcOptions {
            initial_controls: Some(muscle.initial_controls()),
            ..Default::default()
        };
        options.solver.max_iter = max_iter;
        let mut mpc = Mpc::new(&muscle_problem, options)?;
        let (n, steps) = (muscle_problem.state_dim(), muscle_problem.horizon);
        let mut kick = vec![0.0; steps * n];
        kick[20 * n + 3] = 1.0;
        let sim = simulate_policy(
            &muscle_problem,
            &mut mpc,
            &SimulationOptions {
                trials: 1,
                perturbation: Some(kick),
                ..Default::default()
            },
        )?;
        let mut h = Hash::new();
        h.floats(&sim.costs);
        h.floats(&sim.states);
        h.floats(&sim.controls);
        println!(
            "muscle mpc max_iter {max_iter}: cost {:e}, {:016x}",
            sim.costs[0], h.0
        );
    }
    Ok(())
}
