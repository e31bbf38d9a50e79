//! Re-runs Table 1 of Li & Todorov (2004): every method (ODE, CGD, DDP,
//! ILQR, and the paper's literal ILQR) on the three problems of docs/models.md,
//! from their default starts, with one stopping rule for all. Prints the
//! median solve time over repeated solves, iterations, final cost and
//! terminal error beside the paper's Matlab figures.
//!
//! `cargo run --release --bin table1 [-- --repeats R] [--set name=value …]`
//!
//! `--set` changes a numeric option of every solve (names as in
//! `Options::names`), e.g. `--set mu_init=1`.
//!
//! With `--convergence [R]` it prints instead how many iterations each
//! method needs to get within 1e-2 … 1e-9 of the best known cost, from the
//! default start and `R` (default 20) seeded random starts
//! ([`convergence`]).

mod convergence;

use biomech_models::problems::{MuscleArmReach, PendulumSwingUp, TorqueArmReach};
use ilqr::core::{Cost, Dynamics, Method, Options, Problem, Solver, Status};
use std::time::Instant;

/// One cell of the paper's Table 1: time in s, iterations (none for ODE).
type PaperCell = (f64, Option<u32>);

/// The paper's Table 1, per problem, in the order ODE, CGD, DDP, ILQR.
const PAPER: [(&str, [PaperCell; 4]); 3] = [
    (
        "torque arm",
        [
            (11.20, None),
            (8.86, Some(17)),
            (2.65, Some(15)),
            (0.41, Some(6)),
        ],
    ),
    (
        "muscle arm",
        [
            (400.0, None),
            (91.14, Some(14)),
            (181.39, Some(15)),
            (8.31, Some(8)),
        ],
    ),
    (
        "pendulum",
        [
            (6.33, None),
            (4.95, Some(9)),
            (1.61, Some(20)),
            (0.26, Some(5)),
        ],
    ),
];

struct Row {
    method: Method,
    times: Vec<f64>,
    iterations: usize,
    cost: f64,
    error: f64,
    status: Status,
}

impl Row {
    fn median(&self) -> f64 {
        let mut t = self.times.clone();
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    }
}

/// Solves `problem` `repeats` times with `method` from `u0`; `error` maps the
/// final state to the terminal error reported.
fn run<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    u0: &[f64],
    method: Method,
    repeats: usize,
    base: &Options,
    error: impl Fn(&[f64]) -> f64,
) -> Result<Row, ilqr::core::Error> {
    let options = Options {
        method,
        ..base.clone()
    };
    let mut solver = Solver::new(problem)?;
    let mut times = Vec::with_capacity(repeats);
    let mut last = None;
    for _ in 0..repeats {
        let t = Instant::now();
        let sol = solver.solve(Some(u0), &options)?;
        times.push(t.elapsed().as_secs_f64());
        last = Some(sol);
    }
    let sol = last.ok_or_else(|| ilqr::core::Error::Invalid {
        what: "repeats",
        reason: "must be at least 1".into(),
    })?;
    Ok(Row {
        method,
        times,
        iterations: sol.iterations,
        cost: sol.cost,
        error: error(sol.final_state()),
        status: sol.status,
    })
}

/// A time in a fixed width (value in 6 characters, unit in 2), so that
/// the columns stay aligned whatever the unit.
fn fmt_time(t: f64) -> String {
    let (value, unit) = if t < 1e-3 {
        (format!("{:.1}", t * 1e6), "µs")
    } else if t < 1.0 {
        (format!("{:.2}", t * 1e3), "ms")
    } else {
        (format!("{t:.2}"), "s")
    };
    format!("{value:>6} {unit:<2}")
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let mut base = Options {
        max_iter: 3000,
        ..Options::default()
    };
    for (i, a) in args.iter().enumerate() {
        if a == "--set" {
            let (name, value) = args
                .get(i + 1)
                .and_then(|kv| kv.split_once('='))
                .ok_or("--set takes name=value")?;
            let value: f64 = value
                .parse()
                .map_err(|_| format!("--set {name}: {value:?} is not a number"))?;
            base.set(name, value)?;
        }
    }
    base.validate()?;
    if let Some(i) = args.iter().position(|a| a == "--convergence") {
        let random = match args.get(i + 1) {
            Some(v) if !v.starts_with("--") => v
                .parse::<usize>()
                .map_err(|_| "--convergence takes a whole number of random starts")?,
            _ => 20,
        };
        return convergence::run(random, &base);
    }
    let repeats = match args.iter().position(|a| a == "--repeats") {
        Some(i) => args
            .get(i + 1)
            .and_then(|v| v.parse::<usize>().ok())
            .filter(|&r| r >= 1)
            .ok_or("--repeats takes a whole number ≥ 1")?,
        None => 5,
    };

    let torque = TorqueArmReach::default();
    let muscle = MuscleArmReach::default();
    let pendulum = PendulumSwingUp::default();
    let posture =
        |target: [f64; 2]| move |x: &[f64]| (x[0] - target[0]).abs().max((x[1] - target[1]).abs());
    let mut tables = Vec::new();
    for (name, _) in PAPER {
        let mut rows = Vec::new();
        for method in Method::DETERMINISTIC {
            let row = match name {
                "torque arm" => run(
                    &torque.problem()?,
                    &torque.initial_controls(),
                    method,
                    repeats,
                    &base,
                    posture([torque.target[0], torque.target[1]]),
                )?,
                "muscle arm" => run(
                    &muscle.problem()?,
                    &muscle.initial_controls(),
                    method,
                    repeats,
                    &base,
                    posture([muscle.target[0], muscle.target[1]]),
                )?,
                _ => run(
                    &pendulum.problem()?,
                    &pendulum.initial_controls(),
                    method,
                    repeats,
                    &base,
                    |x: &[f64]| x[0].abs().max(x[1].abs()),
                )?,
            };
            rows.push(row);
        }
        tables.push((name, rows));
    }

    println!(
        "Table 1 of Li & Todorov (2004), re-run: median of {repeats} solves per row, one stopping rule for all"
    );
    println!("(converged: projected gradient < 1e-9 of its initial value, or relative cost change < 1e-12 with the gradient < 1e-6 of it; ≤ 3000 iterations)\n");
    println!(
        "{:<11} {:<10} {:>9} {:>23} {:>6} {:>14} {:>9}  {:<18} {:>13} {:>9} {:>10}",
        "problem",
        "method",
        "time",
        "(min – max)",
        "iters",
        "final cost",
        "error",
        "status",
        "paper time/it",
        "ILQR ×",
        "vs paper ×"
    );
    for (name, rows) in &tables {
        let paper = PAPER.iter().find(|(n, _)| n == name).map(|(_, p)| p);
        let ilqr_time = rows
            .iter()
            .find(|r| r.method == Method::Ilqr)
            .map(Row::median)
            .unwrap_or(f64::NAN);
        for row in rows {
            let idx = match row.method {
                Method::Ode => Some(0),
                Method::Cgd => Some(1),
                Method::Ddp => Some(2),
                Method::Ilqr => Some(3),
                _ => None,
            };
            let paper_entry = idx.and_then(|i| paper.map(|p| p[i]));
            let paper_txt = match paper_entry {
                Some((t, Some(it))) => format!("{t:.2} s / {it}"),
                Some((t, None)) if *name == "muscle arm" => format!(">{t:.0} s / –"),
                Some((t, None)) => format!("{t:.2} s / –"),
                None => "–".into(),
            };
            let med = row.median();
            let (lo, hi) = row
                .times
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
            let speedup = if row.method == Method::Ilqr {
                "–".to_string()
            } else {
                format!("{:.1}", med / ilqr_time)
            };
            let vs_paper = match paper_entry {
                Some((t, _)) => format!("{:.0}", t / med),
                None => "–".into(),
            };
            println!(
                "{:<11} {:<10} {:>9} {:>23} {:>6} {:>14.8e} {:>9.1e}  {:<18} {:>13} {:>9} {:>10}",
                name,
                row.method.name(),
                fmt_time(med),
                format!("({} – {})", fmt_time(lo), fmt_time(hi)),
                row.iterations,
                row.cost,
                row.error,
                row.status.name(),
                paper_txt,
                speedup,
                vs_paper
            );
        }
        println!();
    }
    println!("ILQR × : this method's median time over ILQR's (how many times faster ILQR is).");
    println!("vs paper × : the paper's Matlab time over ours for the same method.");
    println!("error: terminal posture error |θ(T) − θ*|∞ (arms), |x(T)|∞ (pendulum).");
    Ok(())
}
