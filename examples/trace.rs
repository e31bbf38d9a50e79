//! Solve one of the paper's problems with one method and print the
//! per-iteration log.
//!
//! `cargo run --release --example trace -- [ilqr|ilqr-paper|ddp|cgd|ode] [pendulum|torque|muscle]`

use biomech_models::problems::{MuscleArmReach, PendulumSwingUp, TorqueArmReach};
use ilqr::core::{Cost, Dynamics, Method, Options, PrintObserver, Problem, Solution, Solver};

fn run<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    u0: &[f64],
    opts: &Options,
) -> Result<Solution, ilqr::core::Error> {
    Solver::new(p)?.solve_with_observer(Some(u0), opts, &mut PrintObserver)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let method: Method = std::env::args().nth(1).unwrap_or("ilqr".into()).parse()?;
    let problem = std::env::args().nth(2).unwrap_or("muscle".into());
    let opts = Options {
        method,
        max_iter: 3000,
        ..Options::default()
    };
    let sol = match problem.as_str() {
        "pendulum" => {
            let s = PendulumSwingUp::default();
            run(&s.problem()?, &s.initial_controls(), &opts)?
        }
        "torque" => {
            let s = TorqueArmReach::default();
            run(&s.problem()?, &s.initial_controls(), &opts)?
        }
        "muscle" => {
            let s = MuscleArmReach::default();
            run(&s.problem()?, &s.initial_controls(), &opts)?
        }
        other => {
            return Err(format!("unknown problem {other:?}: pendulum, torque or muscle").into())
        }
    };
    println!(
        "{}: cost {:.10e} after {} iterations in {:.3} ms; evaluations {:?}",
        sol.status,
        sol.cost,
        sol.iterations,
        sol.time * 1e3,
        sol.evaluations
    );
    Ok(())
}
