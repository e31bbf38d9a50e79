//! Timings of ilqr's default ILQR on the problems of the peer comparison
//! (`benches/peers/`): the shared LQ problems, the frictionless torque arm
//! with semi-implicit Euler and the pendulum swing-up. Prints one JSON
//! object per problem and line.
//!
//! `cargo run --release --example peer_timings -- [REPEATS] [--only NAME]`
//!
//! Each problem is solved `REPEATS` times (default 20) from zero controls
//! with one [`Solver`] (its workspace reused); the wall time of each
//! `solve` call is recorded. `rollout_check` is the cost of the open-loop
//! rollout of the fixed controls `u = 0.1 · values(7, N m)`, so that a peer
//! can check its dynamics and cost against ours independently of
//! convergence.

use ilqr::bench_problems::{lq_problem, values, LQ_SIZES};
use ilqr::core::{Cost, Dynamics, Options, Problem, Solver};
use ilqr::models::{Integrator, PendulumSwingUp, TorqueArmReach};
use std::error::Error;
use std::time::Instant;

type Result<T> = std::result::Result<T, Box<dyn Error>>;

fn median(sorted: &[f64]) -> f64 {
    let k = sorted.len();
    if k % 2 == 1 {
        sorted[k / 2]
    } else {
        0.5 * (sorted[k / 2 - 1] + sorted[k / 2])
    }
}

/// A JSON string literal (names here are plain ASCII; quotes and
/// backslashes are escaped anyway).
fn json_str(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A JSON number (non-finite values become `null`).
fn json_num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:e}")
    } else {
        "null".to_string()
    }
}

fn run<D: Dynamics, C: Cost>(
    name: &str,
    problem: &Problem<D, C>,
    repeats: usize,
) -> Result<String> {
    let (n, m, horizon) = (problem.state_dim(), problem.control_dim(), problem.horizon);
    let options = Options::default();
    let mut solver = Solver::new(problem)?;
    // One untimed warm-up solve (page faults, caches).
    let mut solution = solver.solve(None, &options)?;
    let mut times = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        let start = Instant::now();
        solution = solver.solve(None, &options)?;
        times.push(start.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let med = median(&times);
    let iterations = solution.iterations;
    let per_iter_knot = if iterations > 0 {
        med / (iterations as f64 * horizon as f64)
    } else {
        f64::NAN
    };
    let check_controls: Vec<f64> = values(7, horizon * m).iter().map(|v| 0.1 * v).collect();
    let check = problem.rollout(&check_controls)?.cost;
    Ok(format!(
        "{{\"problem\":{},\"solver\":\"ilqr\",\"n\":{n},\"m\":{m},\"N\":{horizon},\
         \"repeats\":{repeats},\"median_s\":{},\"min_s\":{},\"max_s\":{},\
         \"iterations\":{iterations},\"cost\":{},\"status\":{},\
         \"s_per_iter_knot\":{},\"rollout_check\":{}}}",
        json_str(name),
        json_num(med),
        json_num(times[0]),
        json_num(times[times.len() - 1]),
        json_num(solution.cost),
        json_str(solution.status.message()),
        json_num(per_iter_knot),
        json_num(check),
    ))
}

fn parse_args() -> Result<(usize, Option<String>)> {
    let mut repeats = 20;
    let mut only = None;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--only" => {
                only = Some(args.next().ok_or("--only needs a problem name")?);
            }
            "-h" | "--help" => {
                println!("usage: peer_timings [REPEATS (default 20)] [--only NAME]");
                std::process::exit(0);
            }
            s => {
                repeats = s
                    .parse()
                    .map_err(|e| format!("REPEATS must be a positive integer, got {s:?}: {e}"))?;
                if repeats == 0 {
                    return Err("REPEATS must be at least 1".into());
                }
            }
        }
    }
    Ok((repeats, only))
}

fn main() -> Result<()> {
    let (repeats, only) = parse_args()?;
    let wanted = |name: &str| only.as_deref().is_none_or(|o| o == name);

    for (n, m, horizon) in LQ_SIZES {
        let name = format!("lq_{n}_{m}_{horizon}");
        if wanted(&name) {
            println!("{}", run(&name, &lq_problem(n, m, horizon)?, repeats)?);
        }
    }

    let mut arm = TorqueArmReach {
        integrator: Integrator::SemiImplicitEuler,
        ..TorqueArmReach::default()
    };
    arm.arm.friction = [0.0; 4];
    arm.initial_control = [0.0, 0.0];
    if wanted("torque_arm_sie") {
        println!("{}", run("torque_arm_sie", &arm.problem()?, repeats)?);
    }

    let pendulum = PendulumSwingUp::default();
    if wanted("pendulum_euler") {
        println!("{}", run("pendulum_euler", &pendulum.problem()?, repeats)?);
    }
    let pendulum_sie = PendulumSwingUp {
        integrator: Integrator::SemiImplicitEuler,
        ..PendulumSwingUp::default()
    };
    if wanted("pendulum_sie") {
        println!(
            "{}",
            run("pendulum_sie", &pendulum_sie.problem()?, repeats)?
        );
    }
    Ok(())
}
