//! Solve times of the musculoskeletal models from data (issue 16): the
//! paper's arm loaded from `models/paper_arm.json` (run by the hand-written
//! arm's kernel, and by the general code of `MuscleChain::general`) against
//! the hand-written `MuscleArm` on the same reach, one model evaluation and one Jacobian of
//! each, and the 3-segment arm of `models/three_segment_arm.json` reaching
//! (1, 1.5, 0.3) rad, and both chains reaching with their hand to where
//! those angles put it (default options but 2000 iterations, and the
//! musculoskeletal setting `mu_init = 1, first_step_ratio = 0`). Minimum
//! and median wall time over R repeats (at most 5 for the hand targets).
//!
//! `cargo run --release --example model_files [-- R]` (default R = 30)
use biomech_models::problems::MuscleArmReach;
use biomech_models::reach::{ChainReach, Target};
use biomech_models::{load, Model};
use ilqr::core::{
    Bounds, ContinuousDynamics, Cost, Dynamics, Euler, Options, Problem, QuadraticCost, Solver,
};
use std::time::Instant;

fn models_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
}

/// (min, median) seconds of `f` over `reps` runs.
fn times(reps: usize, mut f: impl FnMut()) -> (f64, f64) {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[0], t[reps / 2])
}

fn solve_times<D: Dynamics, C: Cost>(name: &str, p: &Problem<D, C>, u0: &[f64], reps: usize) {
    solve_times_with(name, p, u0, reps, &Options::default());
}

fn solve_times_with<D: Dynamics, C: Cost>(
    name: &str,
    p: &Problem<D, C>,
    u0: &[f64],
    reps: usize,
    options: &Options,
) {
    let mut solver = Solver::new(p).expect("valid problem");
    let sol = solver.solve(Some(u0), options).expect("solve");
    let (min, med) = times(reps, || {
        solver.solve(Some(u0), options).expect("solve");
    });
    println!(
        "| {name} | {} | {:?} | {:.6e} | {:.3} | {:.3} |",
        sol.iterations,
        sol.status,
        sol.cost,
        min * 1e3,
        med * 1e3
    );
}

fn eval_times<S: ContinuousDynamics>(name: &str, sys: &S, x: &[f64], u: &[f64], reps: usize) {
    let (n, m) = (sys.state_dim(), sys.control_dim());
    let (mut xd, mut fx, mut fu) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * m]);
    let batch = 1000;
    let (fmin, _) = times(reps, || {
        for _ in 0..batch {
            sys.derivative(std::hint::black_box(x), u, &mut xd)
                .expect("eval");
        }
    });
    let (jmin, _) = times(reps, || {
        for _ in 0..batch {
            sys.jacobians(std::hint::black_box(x), u, &mut fx, &mut fu)
                .expect("jacobians");
        }
    });
    println!(
        "| {name} | {:.3} | {:.3} |",
        fmin / batch as f64 * 1e9,
        jmin / batch as f64 * 1e9
    );
}

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(30);
    let setup = MuscleArmReach::default();
    let paper = setup.problem().expect("paper problem");
    let Model::Muscles(loaded) = load(models_dir().join("paper_arm.json")).expect("model file")
    else {
        panic!("the paper's arm is muscle-driven")
    };
    let from_file = Problem::new(
        Euler::new(*loaded.clone(), setup.dt).expect("dt"),
        paper.cost.clone(),
        paper.x0.clone(),
        paper.horizon,
    )
    .and_then(|p| p.with_bounds(paper.bounds.clone().expect("bounds")))
    .expect("problem");
    let u0 = setup.initial_controls();
    println!("| problem | iterations | status | cost | min ms | median ms |");
    println!("|---|---|---|---|---|---|");
    solve_times("muscle arm, hand-written `MuscleArm`", &paper, &u0, reps);
    solve_times("muscle arm, `models/paper_arm.json`", &from_file, &u0, reps);
    let general = biomech_models::muscle_chain::MuscleChain::general(loaded.params().clone())
        .expect("the same parameters");
    let by_general_code = Problem::new(
        Euler::new(general.clone(), setup.dt).expect("dt"),
        paper.cost.clone(),
        paper.x0.clone(),
        paper.horizon,
    )
    .and_then(|p| p.with_bounds(paper.bounds.clone().expect("bounds")))
    .expect("problem");
    solve_times(
        "muscle arm, `models/paper_arm.json`, `MuscleChain::general`",
        &by_general_code,
        &u0,
        reps,
    );

    let three = load(models_dir().join("three_segment_arm.json")).expect("model file");
    let (n, m, k) = (three.state_dim(), three.control_dim(), three.joints());
    let mut qf = vec![0.0; n];
    qf[..k].fill(1.0);
    let mut xt = vec![0.0; n];
    xt[..k].copy_from_slice(&[1.0, 1.5, 0.3]);
    let mut x0 = vec![0.0; n];
    x0[..k].copy_from_slice(&[0.2, 0.5, 0.0]);
    let cost =
        QuadraticCost::diagonal(&vec![0.0; n], &vec![1e-4; m], &qf, &xt, 0.01).expect("cost");
    let p3 = Problem::new(Euler::new(three, 0.01).expect("dt"), cost, x0, 50)
        .and_then(|p| p.with_bounds(Bounds::new(vec![0.0; m], vec![1.0; m])?))
        .expect("problem");
    solve_times(
        "3-segment arm (8 muscles), `models/three_segment_arm.json`",
        &p3,
        &vec![0.1; 50 * m],
        reps,
    );

    // hand targets: the hand where the angle targets put it
    let musculoskeletal = Options {
        max_iter: 2000,
        mu_init: 1.0,
        first_step_ratio: 0.0,
        ..Options::default()
    };
    let long = Options {
        max_iter: 2000,
        ..Options::default()
    };
    for (file, theta0, angles) in [
        ("paper_arm.json", vec![0.2, 0.5], vec![1.0, 1.5]),
        (
            "three_segment_arm.json",
            vec![0.2, 0.5, 0.0],
            vec![1.0, 1.5, 0.3],
        ),
    ] {
        let model = load(models_dir().join(file)).expect("model file");
        let hand = match &model {
            Model::Muscles(m) => {
                let points = m.params().chain.forward_kinematics(&angles);
                points[points.len() - 1]
            }
            Model::Torques(_) => unreachable!("muscle-driven files"),
        };
        let setup = ChainReach::new(model, theta0, Target::Hand(hand));
        let p = setup.problem().expect("problem");
        let u0 = setup.initial_controls();
        solve_times_with(
            &format!("`{file}`, hand target, max_iter 2000"),
            &p,
            &u0,
            reps.min(5),
            &long,
        );
        solve_times_with(
            &format!("`{file}`, hand target, `mu_init = 1, first_step_ratio = 0`"),
            &p,
            &u0,
            reps.min(5),
            &musculoskeletal,
        );
    }

    let mut x = [0.0; 10];
    x[..4].copy_from_slice(&[0.6, 1.0, 0.5, -0.3]);
    x[4..].copy_from_slice(&[0.2, 0.1, 0.3, 0.05, 0.1, 0.2]);
    let u = [0.4; 6];
    println!("\n| model | derivative ns | Jacobians ns |");
    println!("|---|---|---|");
    eval_times("`MuscleArm`", &setup.model().expect("model"), &x, &u, reps);
    eval_times("`MuscleChain` from the file", &*loaded, &x, &u, reps);
    eval_times("`MuscleChain::general` of the file", &general, &x, &u, reps);
}
