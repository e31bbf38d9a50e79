//! Every method on the paper's three problems (docs/models.md) from their default
//! starts: the same optimum (or a documented, asserted different local
//! minimum), bounds holding exactly, statuses that say what happened.

use biomech_models::problems::{MuscleArmReach, PendulumSwingUp, TorqueArmReach};
use ilqr::core::{solve, Cost, Dynamics, Method, Options, Problem, Solution, Status};

fn run<D: Dynamics, C: Cost>(p: &Problem<D, C>, u0: &[f64], method: Method) -> Solution {
    let options = Options {
        method,
        max_iter: 3000,
        ..Options::default()
    };
    solve(p, Some(u0), &options).expect("solve runs")
}

fn assert_same_optimum<D: Dynamics, C: Cost>(name: &str, p: &Problem<D, C>, u0: &[f64]) {
    let ilqr = run(p, u0, Method::Ilqr);
    assert!(ilqr.status.is_converged(), "{name}: {:?}", ilqr.status);
    for method in Method::ALL {
        let sol = run(p, u0, method);
        let rel = (sol.cost - ilqr.cost).abs() / ilqr.cost;
        assert!(
            sol.status.is_converged() && rel < 1e-6,
            "{name}, {method:?}: cost {:e} vs ILQR {:e} ({:?} after {} iterations)",
            sol.cost,
            ilqr.cost,
            sol.status,
            sol.iterations
        );
    }
}

#[test]
fn pendulum_all_methods_agree() {
    let s = PendulumSwingUp::default();
    assert_same_optimum("pendulum", &s.problem().unwrap(), &s.initial_controls());
}

#[test]
fn torque_arm_all_methods_agree() {
    let s = TorqueArmReach::default();
    assert_same_optimum("torque arm", &s.problem().unwrap(), &s.initial_controls());
}

#[test]
fn muscle_arm_methods_reach_local_optima_within_bounds() {
    let s = MuscleArmReach::default();
    let p = s.problem().unwrap();
    let u0 = s.initial_controls();
    let ilqr = run(&p, &u0, Method::Ilqr);
    assert!(ilqr.status.is_converged(), "{:?}", ilqr.status);
    for method in Method::ALL {
        let sol = run(&p, &u0, method);
        // bounds hold exactly for every method, converged or not
        assert!(
            sol.controls.iter().all(|u| (0.0..=1.0).contains(u)),
            "{method:?} left [0, 1]"
        );
        if method == Method::Ode && !sol.status.is_converged() {
            // as in the paper, the boundary-value method does not converge
            // on the muscle arm; it must say so and stop within its limits
            assert!(matches!(
                sol.status,
                Status::NoDescent | Status::MaxIterations | Status::Diverged | Status::NonFinite
            ));
            continue;
        }
        assert!(sol.status.is_converged(), "{method:?}: {:?}", sol.status);
        // a true local optimum: projected gradient below 1e-6 of its start
        let g0 = sol
            .trace
            .first()
            .map(|r| r.gradient_norm)
            .unwrap_or(f64::NAN);
        assert!(
            sol.gradient_norm <= 1e-6 * g0,
            "{method:?}: {} vs {g0}",
            sol.gradient_norm
        );
        // Either ILQR's optimum, or the local minimum DDP, CGD and the
        // paper's variant settle in from u = 0.1 (measured 3.58285e-6
        // against ILQR's 3.51891e-6): within 2%, and never below ILQR's.
        let rel = (sol.cost - ilqr.cost) / ilqr.cost;
        assert!(
            rel.abs() < 1e-6 || (rel > 0.0 && rel < 2e-2),
            "{method:?}: cost {:e} vs ILQR {:e}",
            sol.cost,
            ilqr.cost
        );
        let t = sol.final_state();
        assert!(
            (t[0] - 1.0).abs() < 1e-2 && (t[1] - 1.5).abs() < 1e-2,
            "{method:?}: {t:?}"
        );
    }
}
