//! The convergence suite (issue 27): how many iterations ILQR and DDP need
//! from starts off the paper's defaults — a re-solve from the optimum,
//! restarts near the muscle arm's optimum (scaled, or with seeded noise),
//! the 3-segment arm's hand reaches, and random smooth systems
//! `x[k+1] = A x + B tanh(C x + D u)`, some open-loop unstable — with the
//! paper's default starts as the reference. Default options (but
//! `max_iter` 3000) unless `--set name=value` changes one.
//!
//! `cargo run --release --example convergence [-- --set name=value ...] [--json]`
//!
//! `--json` prints one JSON object per solve instead, with its start and
//! what a peer needs to rebuild the case (`benches/peers/convergence.py`).
use biomech_models::reach::{ChainReach, Target};
use biomech_models::{load, Model, MuscleArmReach, PendulumSwingUp, TorqueArmReach};
use ilqr::bench_problems::{smooth_case, Rng};
use ilqr::core::{Cost, Dynamics, Method, Options, Problem, Solution, Solver};
use std::time::Instant;

/// Whether `--json` asked for one JSON object per solve (with its start
/// and what a peer needs to rebuild the case) instead of the table.
static JSON: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn numbers(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
    format!("[{}]", items.join(","))
}

/// One row: iterations, status, cost and time of one solve (`extra`: more
/// JSON fields for `--json`, e.g. `"hand":[…]`).
fn row<D: Dynamics, C: Cost>(
    case: &str,
    p: &Problem<D, C>,
    u0: &[f64],
    method: Method,
    opts: &Options,
    extra: &str,
) -> Solution {
    let opts = Options { method, ..*opts };
    let t = Instant::now();
    let sol = Solver::new(p)
        .expect("problem")
        .solve(Some(u0), &opts)
        .expect("solve");
    let ms = t.elapsed().as_secs_f64() * 1e3;
    if JSON.load(std::sync::atomic::Ordering::Relaxed) {
        println!(
            "{{\"case\":\"{case}\",\"method\":\"{method}\",\"iterations\":{},\"status\":\"{}\",\"cost\":{:e},\"initial_cost\":{:e},\"ms\":{ms},\"u0\":{},\"u\":{}{extra}}}",
            sol.iterations,
            sol.status.name(),
            sol.cost,
            sol.cost_history[0],
            numbers(u0),
            numbers(&sol.controls)
        );
    } else {
        println!(
            "| {case} | {method} | {} | {} | {:.10e} | {ms:.3} |",
            sol.iterations,
            sol.status.name(),
            sol.cost,
        );
    }
    sol
}

fn main() {
    let mut opts = Options {
        max_iter: 3000,
        ..Options::default()
    };
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--json" {
            JSON.store(true, std::sync::atomic::Ordering::Relaxed);
        } else if a == "--set" {
            let kv = it.next().expect("--set name=value");
            let (k, v) = kv.split_once('=').expect("name=value");
            opts.set(k, v.parse().expect("a number")).expect("option");
        }
    }
    if let Ok(seed) = std::env::var("CONVERGENCE_TRACE") {
        // the iteration log of one random system (ILQR), for diagnosis
        let (p, u0) = smooth_case(seed.parse().expect("a seed"));
        let mut print = ilqr::core::PrintObserver;
        let sol = Solver::new(&p)
            .unwrap()
            .solve_with_observer(Some(&u0), &opts, &mut print)
            .unwrap();
        println!(
            "n = {}, m = {}, N = {}: {}",
            p.state_dim(),
            p.control_dim(),
            p.horizon,
            sol.message()
        );
        return;
    }
    let methods = [Method::Ilqr, Method::Ddp];
    let json = JSON.load(std::sync::atomic::Ordering::Relaxed);
    if !json {
        println!("| case | method | iterations | status | cost | ms |");
        println!("|---|---|---|---|---|---|");
    }

    // the paper's problems from their defaults, and re-solved from the optimum
    let pend = PendulumSwingUp::default();
    let torque = TorqueArmReach::default();
    let muscle = MuscleArmReach::default();
    let (pp, tp, mp) = (
        pend.problem().unwrap(),
        torque.problem().unwrap(),
        muscle.problem().unwrap(),
    );
    for method in methods {
        let s = row(
            "pendulum, default start",
            &pp,
            &pend.initial_controls(),
            method,
            &opts,
            "",
        );
        row(
            "pendulum, from its optimum",
            &pp,
            &s.controls,
            method,
            &opts,
            "",
        );
        let s = row(
            "torque arm, default start",
            &tp,
            &torque.initial_controls(),
            method,
            &opts,
            "",
        );
        row(
            "torque arm, from its optimum",
            &tp,
            &s.controls,
            method,
            &opts,
            "",
        );
        let s = row(
            "muscle arm, default start",
            &mp,
            &muscle.initial_controls(),
            method,
            &opts,
            "",
        );
        row(
            "muscle arm, from its optimum",
            &mp,
            &s.controls,
            method,
            &opts,
            "",
        );
    }

    // restarts near the muscle arm's optimum: ILQR's from the default
    // start with default options, the better of its two minima (3.51891e-6)
    let best = Solver::new(&mp)
        .unwrap()
        .solve(Some(&muscle.initial_controls()), &Options::default())
        .unwrap();
    let clamp = |v: f64| v.clamp(0.0, 1.0);
    for method in methods {
        for scale in [0.97, 0.99, 0.999, 1.001, 1.01, 1.03] {
            let u: Vec<f64> = best.controls.iter().map(|&v| clamp(v * scale)).collect();
            row(
                &format!("muscle arm, optimum × {scale}"),
                &mp,
                &u,
                method,
                &opts,
                "",
            );
        }
        for (seed, sigma) in [(1, 0.003), (2, 0.01), (3, 0.03)] {
            let mut rng = Rng(seed);
            let u: Vec<f64> = best
                .controls
                .iter()
                .map(|&v| clamp(v + sigma * rng.normal()))
                .collect();
            row(
                &format!("muscle arm, optimum + N(0, {sigma}²)"),
                &mp,
                &u,
                method,
                &opts,
                "",
            );
        }
    }

    // hand reaches: the 3-segment arm's from (0.2, 0.5, 0), the paper
    // arm's far one (the README's example) from (0.2, 0.5)
    let reaches: [(&str, &str, &[f64], [f64; 2]); 5] = [
        (
            "3-segment arm",
            "models/three_segment_arm.json",
            &[0.2, 0.5, 0.0],
            [-0.2, 0.4],
        ),
        (
            "3-segment arm",
            "models/three_segment_arm.json",
            &[0.2, 0.5, 0.0],
            [0.1, 0.5],
        ),
        (
            "3-segment arm",
            "models/three_segment_arm.json",
            &[0.2, 0.5, 0.0],
            [0.3, 0.4],
        ),
        (
            "3-segment arm",
            "models/three_segment_arm.json",
            &[0.2, 0.5, 0.0],
            [0.0, 0.6],
        ),
        (
            "paper arm",
            "models/paper_arm.json",
            &[0.2, 0.5],
            [-0.2, 0.3],
        ),
    ];
    for (name, path, theta0, hand) in reaches {
        let model =
            load(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path)).expect("model file");
        assert!(matches!(model, Model::Muscles(_)));
        let setup = ChainReach::new(model, theta0.to_vec(), Target::Hand(hand));
        let p = setup.problem().expect("problem");
        for method in methods {
            row(
                &format!("{name}, hand to {hand:?}"),
                &p,
                &setup.initial_controls(),
                method,
                &opts,
                &format!(
                    ",\"hand\":{},\"model\":\"{path}\",\"theta0\":{}",
                    numbers(&hand),
                    numbers(theta0)
                ),
            );
        }
    }

    // random smooth systems
    for method in methods {
        let (mut converged, mut iterations, mut worst, mut failures) = (0, 0, 0, Vec::new());
        let t = Instant::now();
        for seed in 0..60u64 {
            let (p, u0) = smooth_case(seed);
            let sol = if json {
                let [a, b, c, d] = p.dynamics.matrices();
                let cost = &p.cost;
                let extra = format!(
                    ",\"seed\":{seed},\"n\":{},\"m\":{},\"horizon\":{},\"x0\":{},\"a\":{},\"b\":{},\"c\":{},\"d\":{},\"q\":{},\"r\":{},\"qf\":{},\"target\":{},\"dt\":{:e}",
                    p.state_dim(),
                    p.control_dim(),
                    p.horizon,
                    numbers(&p.x0),
                    numbers(a),
                    numbers(b),
                    numbers(c),
                    numbers(d),
                    numbers(cost.q()),
                    numbers(cost.r()),
                    numbers(cost.qf()),
                    numbers(cost.x_target()),
                    cost.dt()
                );
                row(
                    &format!("random smooth system {seed}"),
                    &p,
                    &u0,
                    method,
                    &opts,
                    &extra,
                )
            } else {
                let o = Options { method, ..opts };
                Solver::new(&p).unwrap().solve(Some(&u0), &o).unwrap()
            };
            if sol.status.is_converged() {
                converged += 1;
                iterations += sol.iterations;
                worst = worst.max(sol.iterations);
            } else {
                failures.push(format!("{seed}: {}", sol.status.name()));
            }
        }
        if json {
            continue;
        }
        println!(
            "| 60 random smooth systems | {method} | mean {:.1}, max {worst} | {converged} of 60 converged | {} | {:.1} |",
            iterations as f64 / converged.max(1) as f64,
            failures.join(", "),
            t.elapsed().as_secs_f64() * 1e3
        );
    }
}
