//! ilqr's default ILQR on the muscle arm from the starts of the convergence
//! benchmark, for the muscle-arm comparison of `benches/peers/muscle.py`:
//! the default start (u = 0.1) and `STARTS` seeded random control sequences,
//! the same ones as `table1 --convergence` (seed 20261213 + i, uniform in
//! the bounds `[0, 1]`). Prints one JSON object per start and line: the
//! start's controls (knot-major), the cost after each iteration, the final
//! controls, status, and the solve's wall time. The first line also has
//! `rollout_check`, the cost of the open-loop rollout of u = 0.1, which a
//! peer compares with its own model (1.023968282 in the models' table).
//!
//! `cargo run --release --example muscle_convergence -- [STARTS (default 20)]`

use ilqr::bench_problems::CONVERGENCE_SEED as SEED;
use ilqr::core::{Options, Solver};
use ilqr::models::MuscleArmReach;
use std::error::Error;
use std::time::Instant;

/// `[a, b, …]` with every number in full precision (non-finite as `null`).
fn json_list(v: &[f64]) -> String {
    let items: Vec<String> = v
        .iter()
        .map(|x| {
            if x.is_finite() {
                format!("{x:e}")
            } else {
                "null".into()
            }
        })
        .collect();
    format!("[{}]", items.join(","))
}

fn main() -> Result<(), Box<dyn Error>> {
    let starts: u64 = match std::env::args().nth(1) {
        None => 20,
        Some(s) if s == "-h" || s == "--help" => {
            println!("usage: muscle_convergence [STARTS (default 20)]");
            return Ok(());
        }
        Some(s) => s
            .parse()
            .map_err(|e| format!("STARTS must be a non-negative integer, got {s:?}: {e}"))?,
    };
    let muscle = MuscleArmReach::default();
    let problem = muscle.problem()?;
    let mut solver = Solver::new(&problem)?;
    let options = Options::default();
    let check = problem.rollout(&muscle.initial_controls())?.cost;
    let mut inits = vec![("default".to_string(), muscle.initial_controls())];
    inits.extend((0..starts).map(|i| (i.to_string(), muscle.random_initial_controls(SEED + i))));
    for (k, (name, u0)) in inits.iter().enumerate() {
        let start = Instant::now();
        let sol = solver.solve(Some(u0), &options)?;
        let seconds = start.elapsed().as_secs_f64();
        let check_field = if k == 0 {
            format!(",\"rollout_check\":{check:e}")
        } else {
            String::new()
        };
        println!(
            "{{\"start\":\"{name}\",\"iterations\":{},\"status\":\"{}\",\"time_s\":{seconds:e},\
             \"cost_history\":{},\"u0\":{},\"u\":{}{check_field}}}",
            sol.iterations,
            sol.status.message(),
            json_list(&sol.cost_history),
            json_list(u0),
            json_list(&sol.controls),
        );
    }
    Ok(())
}
