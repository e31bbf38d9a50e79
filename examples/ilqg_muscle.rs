//! iLQG on the muscle arm with signal-dependent motor noise
//! (`u' = u (1 + σ ξ)` on every muscle's neural input), against ILQR: for
//! each noise level, the iterations, the deterministic and the expected
//! cost, the size of the controls and the solve time (median of 5).
//!
//! `cargo run --release --example ilqg_muscle`

use std::time::Instant;

use ilqr::core::{solve, Method, Options, SignalDependentNoise};
use ilqr::models::problems::MuscleArmReach;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let reach = MuscleArmReach::default();
    let u0 = reach.initial_controls();
    println!(
        "{:>5} {:>6} {:>5} {:>16} {:>16} {:>10} {:>9} {:>11}",
        "sigma", "method", "its", "cost", "expected cost", "sum u^2", "ms", "status"
    );
    for sigma in [0.0, 0.1, 0.3, 0.5, 1.0] {
        let problem = reach
            .problem()?
            .with_noise(SignalDependentNoise::new(&[sigma; 6], 10)?)?;
        for method in [Method::Ilqr, Method::Ilqg] {
            let options = Options {
                method,
                ..Options::default()
            };
            let mut times = Vec::new();
            let mut sol = solve(&problem, Some(&u0), &options)?;
            for _ in 0..5 {
                let t = Instant::now();
                sol = solve(&problem, Some(&u0), &options)?;
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            times.sort_by(f64::total_cmp);
            let energy: f64 = sol.controls.iter().map(|u| u * u).sum();
            println!(
                "{sigma:>5} {:>6} {:>5} {:>16.9e} {:>16} {:>10.4} {:>9.2} {:>11}",
                method.name(),
                sol.iterations,
                sol.cost,
                sol.expected_cost
                    .map_or("-".to_string(), |e| format!("{e:.9e}")),
                energy,
                times[2],
                sol.status.name()
            );
        }
    }
    Ok(())
}
