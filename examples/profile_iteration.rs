//! Runs the stages of one ILQR iteration, each repeated at the same point
//! (the first iteration from the problem's initial controls), for profilers
//! (`perf record`, `valgrind --tool=callgrind`), and prints the time per
//! stage per knot.
//!
//! `cargo run --release --example profile_iteration -- [REPS [n m N | muscle]]`
//! (defaults: 2000 repetitions of the LQ problem (10, 6, 100); `muscle` is
//! the muscle arm's reach from u = 0.1)

use biomech_models::problems::MuscleArmReach;
use ilqr::bench_problems::lq_problem;
use ilqr::core::{stages::IterationStages, Cost, Dynamics, Options, Problem};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let reps = args
        .first()
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(2000usize)
        .max(1);
    if args.get(1).map(String::as_str) == Some("muscle") {
        let reach = MuscleArmReach::default();
        let problem = reach.problem()?;
        return report(
            "muscle arm (10, 6, 50)",
            &problem,
            &reach.initial_controls(),
            reps,
        );
    }
    let sizes: Vec<usize> = args
        .iter()
        .skip(1)
        .map(|s| s.parse())
        .collect::<Result<_, _>>()?;
    let (n, m, horizon) = match sizes[..] {
        [n, m, horizon] => (n, m, horizon),
        _ => (10, 6, 100),
    };
    let problem = lq_problem(n, m, horizon)?;
    report(
        &format!("(n, m, N) = ({n}, {m}, {horizon})"),
        &problem,
        &vec![0.0; horizon * m],
        reps,
    )
}

/// Times linearize, backward pass and line search, each `reps` times at
/// the first iteration from `u0`, and prints µs per knot.
fn report<D: Dynamics, C: Cost>(
    name: &str,
    problem: &Problem<D, C>,
    u0: &[f64],
    reps: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut st = IterationStages::new(problem, u0, Options::default())?;
    let mut times = [0.0f64; 3];
    let t = Instant::now();
    for _ in 0..reps {
        st.linearize()?;
    }
    times[0] = t.elapsed().as_secs_f64();
    let t = Instant::now();
    for _ in 0..reps {
        st.backward_pass()?;
    }
    times[1] = t.elapsed().as_secs_f64();
    for _ in 0..reps {
        // the line search does not move the nominal, so one set of stages
        // serves every repetition
        let t = Instant::now();
        st.line_search()?;
        times[2] += t.elapsed().as_secs_f64();
    }
    let per_knot = |s: f64| s * 1e6 / (reps * problem.horizon) as f64;
    println!(
        "{name}: µs per knot: linearize {:.3}, backward {:.3}, line search {:.3}, total {:.3}",
        per_knot(times[0]),
        per_knot(times[1]),
        per_knot(times[2]),
        per_knot(times.iter().sum())
    );
    Ok(())
}
