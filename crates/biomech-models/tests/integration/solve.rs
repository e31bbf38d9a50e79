//! The solver solves each problem from its default start.
use biomech_models::{PendulumSwingUp, TorqueArmReach};
use ilqr_core::{solve, Cost, Dynamics, Options, Problem, Solution};

/// Infinity norm of the projected gradient of the total cost with respect
/// to the controls, by central differences of `problem.rollout`.
fn fd_projected_gradient<D: Dynamics, C: Cost>(p: &Problem<D, C>, u: &[f64]) -> f64 {
    let h = 1e-6;
    let mut worst = 0.0f64;
    let m = p.control_dim();
    for i in 0..u.len() {
        let mut up = u.to_vec();
        up[i] += h;
        let mut um = u.to_vec();
        um[i] -= h;
        let g = (p.rollout(&up).unwrap().cost - p.rollout(&um).unwrap().cost) / (2.0 * h);
        let g = match &p.bounds {
            Some(b) if u[i] <= b.lower()[i % m] && g > 0.0 => 0.0,
            Some(b) if u[i] >= b.upper()[i % m] && g < 0.0 => 0.0,
            _ => g,
        };
        worst = worst.max(g.abs());
    }
    worst
}

fn check_solution<D: Dynamics, C: Cost>(
    name: &str,
    p: &Problem<D, C>,
    u0: &[f64],
    sol: &Solution,
    target: &[f64],
) {
    println!(
        "{name}: status {:?}, iterations {}, cost {:.10}, |g| {:e} (initial {:e}), time {:.4} s",
        sol.status,
        sol.iterations,
        sol.cost,
        sol.gradient_norm,
        sol.trace[0].gradient_norm,
        sol.time
    );
    assert!(sol.status.is_converged(), "{name}: {:?}", sol.status);
    for (x, t) in sol.final_state().iter().zip(target) {
        assert!(
            (x - t).abs() < 1e-2,
            "{name}: final state {:?}",
            sol.final_state()
        );
    }
    assert!(
        sol.gradient_norm <= 1e-6 * sol.trace[0].gradient_norm,
        "{name}: gradient {:e} vs initial {:e}",
        sol.gradient_norm,
        sol.trace[0].gradient_norm
    );
    // independently, by finite differences of the rollout cost
    let g0 = fd_projected_gradient(p, u0);
    let g1 = fd_projected_gradient(p, &sol.controls);
    println!("{name}: finite-difference projected gradient {g1:e} (initial {g0:e})");
    assert!(
        g1 <= 1e-6 * g0,
        "{name}: FD gradient {g1:e} vs initial {g0:e}"
    );
}

#[test]
fn pendulum_swing_up_is_solved() {
    let s = PendulumSwingUp::default();
    let p = s.problem().unwrap();
    let u0 = s.initial_controls();
    let sol = solve(&p, Some(&u0), &Options::default()).unwrap();
    check_solution("pendulum", &p, &u0, &sol, &[0.0, 0.0]);
}

#[test]
fn torque_arm_reach_is_solved() {
    let s = TorqueArmReach::default();
    let p = s.problem().unwrap();
    let u0 = s.initial_controls();
    let sol = solve(&p, Some(&u0), &Options::default()).unwrap();
    check_solution("torque arm", &p, &u0, &sol, &[1.0, 1.5]);
}

#[test]
fn muscle_arm_reach_is_solved() {
    use biomech_models::MuscleArmReach;
    let s = MuscleArmReach::default();
    let p = s.problem().unwrap();
    let u0 = s.initial_controls();
    let sol = solve(&p, Some(&u0), &Options::default()).unwrap();
    for (i, r) in sol.trace.iter().enumerate() {
        println!(
            "  it {i}: cost {:.10} |g| {:e} mu {:e} step {}",
            r.cost, r.gradient_norm, r.regularization, r.step
        );
    }
    assert!(sol.controls.iter().all(|u| (0.0..=1.0).contains(u)));
    check_solution("muscle arm", &p, &u0, &sol, &[1.0, 1.5]);
}
