//! `table1 --convergence`: how fast each method gets close to its optimum.
//!
//! For every paper problem and method, from the default start and from
//! `R` seeded random initial control sequences: the iterations (and the
//! solve time, from the per-iteration stage timers) until the cost is within
//! 1e-2, 1e-4, 1e-6 and 1e-9 (relative) of the best cost known for that
//! start — the lowest final cost any method reached from it. Over the random
//! starts: the median and the worst case, and the fraction of all starts
//! whose final cost is within 1e-3 of the best cost found for the problem by
//! any method from any start.

use biomech_models::problems::{random_controls, MuscleArmReach, PendulumSwingUp, TorqueArmReach};
use ilqr::core::{Cost, Dynamics, Method, Options, Problem, Solver};

/// The relative distances to the best known cost that the table reports.
const TOLERANCES: [f64; 4] = [1e-2, 1e-4, 1e-6, 1e-9];
/// Relative distance to the best cost of the problem that counts as
/// reaching the best minimum.
const BEST_BASIN: f64 = 1e-3;
// Seed of the first random start (start `i` uses `SEED + i`).
use ilqr::bench_problems::CONVERGENCE_SEED as SEED;

/// One solve: the cost after each iteration and the time spent until then.
struct Run {
    /// `cost[i]`: the cost after iteration `i` (`cost[0]` the initial one).
    cost: Vec<f64>,
    /// `time[i]`: seconds of the stage timers up to iteration `i`.
    time: Vec<f64>,
}

impl Run {
    fn last(&self) -> f64 {
        self.cost.last().copied().unwrap_or(f64::NAN)
    }

    /// The first iteration whose cost is within `tol` (relative) of `best`.
    fn reaches(&self, best: f64, tol: f64) -> Option<usize> {
        self.cost.iter().position(|&c| c - best <= tol * best.abs())
    }
}

fn solve_runs<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    starts: &[Vec<f64>],
    base: &Options,
) -> Result<Vec<Vec<Run>>, ilqr::core::Error> {
    let mut solver = Solver::new(problem)?;
    let mut runs = Vec::new();
    for method in Method::DETERMINISTIC {
        let opts = Options {
            method,
            ..base.clone()
        };
        let mut per_start = Vec::new();
        for u0 in starts {
            let sol = solver.solve(Some(u0), &opts)?;
            let mut time = vec![0.0];
            let mut t = 0.0;
            for r in &sol.trace {
                t += r.time_derivatives + r.time_backward + r.time_forward;
                time.push(t);
            }
            per_start.push(Run {
                cost: sol.cost_history,
                time,
            });
        }
        runs.push(per_start);
    }
    Ok(runs)
}

/// Iterations as text: a number, or "–" if never reached.
fn its(i: Option<usize>) -> String {
    i.map_or("–".into(), |i| i.to_string())
}

/// Median and worst of the iterations over starts, where not reaching
/// counts as worse than any number.
fn median_worst(v: &mut [Option<usize>]) -> String {
    v.sort_by_key(|i| i.unwrap_or(usize::MAX));
    let never = v.iter().filter(|i| i.is_none()).count();
    let worst = if never > 0 {
        format!("– ({never} never)")
    } else {
        its(v[v.len() - 1])
    };
    format!("{} / {}", its(v[v.len() / 2]), worst)
}

fn report(name: &str, runs: &[Vec<Run>]) {
    let starts = runs[0].len();
    // best cost known per start, and for the problem
    let best_per_start: Vec<f64> = (0..starts)
        .map(|s| {
            runs.iter()
                .map(|r| r[s].last())
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let best = best_per_start.iter().copied().fold(f64::INFINITY, f64::min);
    println!("{name}: best cost {best:.8e}; {} random starts", starts - 1);
    println!(
        "{:<10} {:>22} {:>10} {:>5} {:>14} | {:>18} {:>18} {:>10}",
        "method",
        "default: its to 1e-2/-4/-6/-9",
        "to 1e-6",
        "own",
        "final cost",
        "random: to 1e-6",
        "own 1e-6",
        "best basin"
    );
    for (method, per_start) in Method::DETERMINISTIC.iter().zip(runs) {
        let default = &per_start[0];
        let reach: Vec<String> = TOLERANCES
            .iter()
            .map(|&tol| its(default.reaches(best_per_start[0], tol)))
            .collect();
        let time = default
            .reaches(best_per_start[0], 1e-6)
            .map_or("–".into(), |i| format!("{:.2} ms", default.time[i] * 1e3));
        let mut random: Vec<Option<usize>> = (1..starts)
            .map(|s| per_start[s].reaches(best_per_start[s], 1e-6))
            .collect();
        let mut own: Vec<Option<usize>> = (1..starts)
            .map(|s| per_start[s].reaches(per_start[s].last(), 1e-6))
            .collect();
        let basin = per_start
            .iter()
            .filter(|r| r.last() - best <= BEST_BASIN * best.abs())
            .count();
        let summary = |v: &mut [Option<usize>]| {
            if v.is_empty() {
                "–".into()
            } else {
                median_worst(v)
            }
        };
        println!(
            "{:<10} {:>22} {:>10} {:>5} {:>14.8e} | {:>18} {:>18} {:>10}",
            method.name(),
            reach.join(" / "),
            time,
            its(default.reaches(default.last(), 1e-6)),
            default.last(),
            summary(&mut random),
            summary(&mut own),
            format!("{basin}/{starts}")
        );
    }
    println!();
}

/// Runs the convergence table with `random` random starts per problem,
/// every method with the options `base`.
pub fn run(random: usize, base: &Options) -> Result<(), Box<dyn std::error::Error>> {
    let changed: Vec<String> = Options::names()
        .filter(|n| base.get(n) != Options::default().get(n))
        .map(|n| format!("{n} = {}", base.get(n).unwrap_or(f64::NAN)))
        .collect();
    println!(
        "Convergence from the default start and {random} seeded random starts (seed {SEED} + i), \
         every method with default options except {}.",
        changed.join(", ")
    );
    println!(
        "its to 1e-k: iterations until the cost is within 1e-k (relative) of the best final cost \
         any method reached from that start; to 1e-6: the solve's time until then; own: iterations \
         until within 1e-6 of the run's own final cost. Random starts: median / worst."
    );
    println!(
        "best basin: starts (default included) whose final cost is within {BEST_BASIN:e} of the \
         problem's best cost.\n"
    );
    let muscle = MuscleArmReach::default();
    let mut starts = vec![muscle.initial_controls()];
    starts.extend((0..random as u64).map(|i| muscle.random_initial_controls(SEED + i)));
    report(
        "muscle arm (random u uniform in the bounds [0, 1])",
        &solve_runs(&muscle.problem()?, &starts, base)?,
    );
    let torque = TorqueArmReach::default();
    let mut starts = vec![torque.initial_controls()];
    let len = 2 * torque.horizon;
    starts.extend((0..random as u64).map(|i| random_controls(len, -1.0, 1.0, SEED + i)));
    report(
        "torque arm (random u uniform in [-1, 1] N m)",
        &solve_runs(&torque.problem()?, &starts, base)?,
    );
    let pendulum = PendulumSwingUp::default();
    let mut starts = vec![pendulum.initial_controls()];
    let len = pendulum.horizon;
    starts.extend((0..random as u64).map(|i| random_controls(len, -1.0, 1.0, SEED + i)));
    report(
        "pendulum (random u uniform in [-1, 1] N m)",
        &solve_runs(&pendulum.problem()?, &starts, base)?,
    );
    Ok(())
}
