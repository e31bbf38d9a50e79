//! Runs the backward pass of the (10, 6, 100) LQ benchmark problem in a
//! loop, for profilers (`perf record`, `valgrind --tool=callgrind`).
//!
//! `cargo run --release --example profile_backward -- [ITERATIONS]`

use ilqr::bench_problems::lq_problem;
use ilqr::core::{stages::IterationStages, Options};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let reps: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(2000);
    let problem = lq_problem(10, 6, 100)?;
    let mut st = IterationStages::new(&problem, &vec![0.0; 600], Options::default())?;
    st.linearize()?;
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..reps {
        acc += st.backward_pass()?;
    }
    let per = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "backward pass: {:.2} µs per call, {:.3} µs per knot ({acc:e})",
        per * 1e6,
        per * 1e6 / 100.0
    );
    Ok(())
}
