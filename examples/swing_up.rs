//! Swing the paper's inverted pendulum (eq. 33–35) up from hanging straight
//! down with ILQR, printing the iteration log.
//!
//! `cargo run --release --example swing_up`

use ilqr::core::{
    ContinuousDynamics, Euler, Method, ModelResult, Options, PrintObserver, Problem, QuadraticCost,
    Solver,
};
use std::f64::consts::PI;

/// θ measured from upright; m = l = 1, g = 9.8, μ = 0.01 (docs/models.md, section 1).
struct Pendulum;

impl ContinuousDynamics for Pendulum {
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        xdot[0] = x[1];
        xdot[1] = 9.8 * x[0].sin() - 0.01 * x[1] + u[0];
        Ok(())
    }
}

fn main() -> Result<(), ilqr::core::Error> {
    let dt = 0.01;
    let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt)?;
    let problem = Problem::new(Euler::new(Pendulum, dt)?, cost, vec![PI, 0.0], 200)?;
    let mut solver = Solver::new(&problem)?;
    for method in Method::ALL {
        println!("\n== {} ==", method.name());
        let options = Options {
            method,
            ..Options::default()
        };
        let sol = solver.solve_with_observer(None, &options, &mut PrintObserver)?;
        println!(
            "{}: cost {:.10} after {} iterations in {:.2} ms; final state ({:+.2e}, {:+.2e})",
            sol.status,
            sol.cost,
            sol.iterations,
            sol.time * 1e3,
            sol.final_state()[0],
            sol.final_state()[1]
        );
    }
    Ok(())
}
