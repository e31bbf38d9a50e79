//! Runs the stages of one ILQR iteration on an LQ benchmark problem in a
//! loop, for profilers (`perf record`, `valgrind --tool=callgrind`), and
//! prints the time per stage per knot.
//!
//! `cargo run --release --example profile_iteration -- [REPS [n m N]]`
//! (defaults: 2000 repetitions of (10, 6, 100))

use ilqr::bench_problems::lq_problem;
use ilqr::core::{stages::IterationStages, Options};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse())
        .collect::<Result<_, _>>()?;
    let reps = args.first().copied().unwrap_or(2000).max(1);
    let (n, m, horizon) = match args[..] {
        [_, n, m, horizon] => (n, m, horizon),
        _ => (10, 6, 100),
    };
    let problem = lq_problem(n, m, horizon)?;
    let mut st = IterationStages::new(&problem, &vec![0.0; horizon * m], Options::default())?;
    let mut times = [0.0f64; 3];
    for _ in 0..reps {
        let t = Instant::now();
        st.linearize()?;
        times[0] += t.elapsed().as_secs_f64();
        let t = Instant::now();
        st.backward_pass()?;
        times[1] += t.elapsed().as_secs_f64();
        let t = Instant::now();
        st.line_search()?;
        times[2] += t.elapsed().as_secs_f64();
    }
    let per_knot = |s: f64| s * 1e6 / (reps * horizon) as f64;
    println!(
        "(n, m, N) = ({n}, {m}, {horizon}): µs per knot: linearize {:.3}, backward {:.3}, line search {:.3}, total {:.3}",
        per_knot(times[0]),
        per_knot(times[1]),
        per_knot(times[2]),
        per_knot(times.iter().sum())
    );
    Ok(())
}
