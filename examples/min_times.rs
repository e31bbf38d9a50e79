//! Minimum wall times over repeated runs — full solves of the paper problems
//! by every method, and one ILQR iteration of the LQ scaling problems — the
//! least noisy comparison on a shared machine (criterion's medians move
//! with the load). `ONLY=muscle_arm/ilqr` restricts it to one solve (for
//! `perf record`).
//!
//! `cargo run --release --example min_times`
use biomech_models::problems::{MuscleArmReach, PendulumSwingUp, TorqueArmReach};
use ilqr::bench_problems::{lq_problem, LQ_SIZES};
use ilqr::core::{stages::IterationStages, Cost, Dynamics, Method, Options, Problem, Solver};
use std::time::Instant;
fn solves<D: Dynamics, C: Cost>(name: &str, p: &Problem<D, C>, u0: &[f64], reps: usize) {
    let only = std::env::var("ONLY").unwrap_or_default();
    for method in [
        Method::Ode,
        Method::Cgd,
        Method::Ddp,
        Method::Ilqr,
        Method::IlqrPaper,
    ] {
        if !only.is_empty() && format!("{name}/{}", method.name()) != only {
            continue;
        }
        let o = Options {
            method,
            max_iter: 3000,
            ..Options::default()
        };
        let mut solver = Solver::new(p).unwrap();
        let mut best = f64::INFINITY;
        for _ in 0..reps {
            let t = Instant::now();
            solver.solve(Some(u0), &o).unwrap();
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!("{name}/{} {:.6e}", method.name(), best);
    }
}
fn main() {
    let only = std::env::var("ONLY").unwrap_or_default();
    let s = TorqueArmReach::default();
    solves(
        "torque_arm",
        &s.problem().unwrap(),
        &s.initial_controls(),
        40,
    );
    let s = MuscleArmReach::default();
    solves(
        "muscle_arm",
        &s.problem().unwrap(),
        &s.initial_controls(),
        8,
    );
    let s = PendulumSwingUp::default();
    solves("pendulum", &s.problem().unwrap(), &s.initial_controls(), 40);
    for (n, m, horizon) in LQ_SIZES.into_iter().filter(|_| only.is_empty()) {
        let problem = lq_problem(n, m, horizon).unwrap();
        let u0 = vec![0.0; horizon * m];
        let mut st = IterationStages::new(&problem, &u0, Options::default()).unwrap();
        let mut best = f64::INFINITY;
        for _ in 0..200 {
            let t = Instant::now();
            st.linearize().unwrap();
            st.backward_pass().unwrap();
            st.line_search().unwrap();
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!("lq_iteration/n{n}_m{m}_N{horizon} {:.6e}", best);
    }
}
