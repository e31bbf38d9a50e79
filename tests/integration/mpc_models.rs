//! Receding-horizon control on the paper's arms: without disturbance the
//! closed loop of a one-iteration, warm-started MPC is the open-loop
//! optimum, each warm re-solve from the optimum takes at most one
//! iteration, and after a mid-movement torque impulse re-planning does at
//! least as well as the fixed feedback law and better than the open loop,
//! within 1 % of re-solving to convergence at every step.

use biomech_models::problems::{MuscleArmReach, TorqueArmReach};
use ilqr::core::mpc::{Mpc, MpcOptions};
use ilqr::core::{
    simulate_policy, simulate_solution, solve, Cost, Dynamics, Options, Problem, Simulation,
    SimulationOptions, Solution,
};

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The MPC's closed loop on the plant `problem` itself (no noise, no
/// perturbation), stepped by hand: the states, the controls and each
/// step's iterations.
fn closed_loop<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    options: MpcOptions,
) -> (Vec<f64>, Vec<f64>, Vec<usize>) {
    let (n, m, big_n) = (problem.state_dim(), problem.control_dim(), problem.horizon);
    let mut mpc = Mpc::new(problem, options).unwrap();
    let mut xs = problem.x0.clone();
    let (mut us, mut iterations) = (Vec::new(), Vec::new());
    for t in 0..big_n {
        let x = xs[t * n..(t + 1) * n].to_vec();
        let u = mpc.step(&x, t).unwrap().to_vec();
        iterations.push(mpc.last_step().iterations);
        let mut next = vec![0.0; n];
        problem.dynamics.step(&x, &u, t, &mut next).unwrap();
        xs.extend_from_slice(&next);
        us.extend_from_slice(&u);
    }
    assert_eq!(us.len(), big_n * m);
    (xs, us, iterations)
}

fn check_reproduces_optimum<D: Dynamics, C: Cost>(
    name: &str,
    problem: &Problem<D, C>,
    u_init: Vec<f64>,
) {
    let optimum = solve(problem, Some(&u_init), &Options::default()).unwrap();
    assert!(
        optimum.status.is_converged(),
        "{name}: {:?}",
        optimum.status
    );
    for resolve_every in [1, 3] {
        let options = MpcOptions {
            initial_controls: Some(u_init.clone()),
            resolve_every,
            ..MpcOptions::default()
        };
        let (xs, us, iterations) = closed_loop(problem, options);
        let (dx, du) = (
            max_abs_diff(&xs, &optimum.states),
            max_abs_diff(&us, &optimum.controls),
        );
        println!(
            "{name}, re-solve every {resolve_every}: |x − x*| {dx:.1e}, |u − u*| {du:.1e}, \
             iterations per step after the first {:?}",
            &iterations[1..]
        );
        assert!(dx < 1e-6 && du < 1e-6, "{name}: {dx:e} {du:e}");
        assert!(
            iterations[1..].iter().all(|&i| i <= 1),
            "{name}: {iterations:?}"
        );
    }
}

#[test]
fn without_disturbance_mpc_reproduces_the_open_loop_optimum() {
    let torque = TorqueArmReach::default();
    check_reproduces_optimum(
        "torque arm",
        &torque.problem().unwrap(),
        torque.initial_controls(),
    );
    let muscle = MuscleArmReach::default();
    check_reproduces_optimum(
        "muscle arm",
        &muscle.problem().unwrap(),
        muscle.initial_controls(),
    );
}

/// A torque impulse at the elbow mid-movement: the elbow's velocity (state
/// 3) jumps by 1 rad/s after step 20. (One kick: the warm start from it is
/// the fixed law's closed loop, so a descent method can only improve on it.)
fn pulse(n: usize, horizon: usize) -> Vec<f64> {
    let mut d = vec![0.0; horizon * n];
    d[20 * n + 3] = 1.0;
    d
}

fn run<D: Dynamics + Sync, C: Cost + Sync>(
    problem: &Problem<D, C>,
    optimum: &Solution,
    u_init: &[f64],
) -> [Simulation; 4] {
    let options = SimulationOptions {
        trials: 1,
        perturbation: Some(pulse(problem.state_dim(), problem.horizon)),
        ..SimulationOptions::default()
    };
    let open = simulate_solution(
        problem,
        optimum,
        &SimulationOptions {
            open_loop: true,
            ..options.clone()
        },
    )
    .unwrap();
    let fixed = simulate_solution(problem, optimum, &options).unwrap();
    let mpc = |max_iter| {
        let mpc_options = MpcOptions {
            initial_controls: Some(u_init.to_vec()),
            solver: Options {
                max_iter,
                ..MpcOptions::default().solver
            },
            ..MpcOptions::default()
        };
        let mut mpc = Mpc::new(problem, mpc_options).unwrap();
        simulate_policy(problem, &mut mpc, &options).unwrap()
    };
    [open, fixed, mpc(1), mpc(200)]
}

fn check_pulse<D: Dynamics + Sync, C: Cost + Sync>(
    name: &str,
    problem: &Problem<D, C>,
    u_init: &[f64],
) {
    let optimum = solve(problem, Some(u_init), &Options::default()).unwrap();
    let [open, fixed, one, full] = run(problem, &optimum, u_init);
    let c = |s: &Simulation| s.costs[0];
    println!(
        "{name}, pulse: cost open loop {:.6e}, fixed gains {:.6e}, MPC 1 iteration {:.6e}, \
         MPC to convergence {:.6e} (unperturbed optimum {:.6e}); 1 iteration / converged − 1 \
         = {:.2e}",
        c(&open),
        c(&fixed),
        c(&one),
        c(&full),
        optimum.cost,
        c(&one) / c(&full) - 1.0
    );
    // (the fixed law need not beat the open loop: on the muscle arm the
    // kick drives its linear law into the bounds and it does worse)
    assert!(c(&full) <= c(&fixed) * (1.0 + 1e-9), "{name}");
    assert!(c(&one) < c(&open), "{name}");
    assert!(c(&one) <= 1.01 * c(&full), "{name}");
}

#[test]
fn after_a_torque_pulse_mpc_beats_the_fixed_feedback_law_and_matches_full_re_solves() {
    let torque = TorqueArmReach::default();
    check_pulse(
        "torque arm",
        &torque.problem().unwrap(),
        &torque.initial_controls(),
    );
    let muscle = MuscleArmReach::default();
    check_pulse(
        "muscle arm",
        &muscle.problem().unwrap(),
        &muscle.initial_controls(),
    );
}
