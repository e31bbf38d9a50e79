//! How fast ILQR's defaults converge on the paper's problems, and that its
//! globalisation is scale-free: multiplying the cost by a constant changes
//! no iteration.

use biomech_models::problems::{MuscleArmReach, PendulumSwingUp, TorqueArmReach};
use ilqr::core::{
    solve, Cost, Dynamics, Hessians, ModelResult, Options, Problem, Solution, Status,
};

/// A cost multiplied by a constant.
struct Scaled<C> {
    inner: C,
    factor: f64,
}

impl<C: Cost> Cost for Scaled<C> {
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        Ok(self.factor * self.inner.running(x, u, k)?)
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        Ok(self.factor * self.inner.terminal(x)?)
    }
    fn running_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        let Hessians { xx, ux, uu } = hess;
        self.inner
            .running_derivatives(x, u, k, lx, lu, Hessians { xx, ux, uu })?;
        for v in lx.iter_mut().chain(lu.iter_mut()) {
            *v *= self.factor;
        }
        for v in xx.iter_mut().chain(ux.iter_mut()).chain(uu.iter_mut()) {
            *v *= self.factor;
        }
        Ok(())
    }
    fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
        self.inner.terminal_derivatives(x, vx, vxx)?;
        for v in vx.iter_mut().chain(vxx.iter_mut()) {
            *v *= self.factor;
        }
        Ok(())
    }
    fn terminal_gauss_newton_hessian(&self, x: &[f64], vxx: &mut [f64]) -> ModelResult<bool> {
        let has = self.inner.terminal_gauss_newton_hessian(x, vxx)?;
        for v in vxx.iter_mut() {
            *v *= self.factor;
        }
        Ok(has)
    }
    fn steps(&self) -> Option<usize> {
        self.inner.steps()
    }
}

/// `p` with its cost multiplied by `factor`.
fn scaled<D: Dynamics, C: Cost>(p: Problem<D, C>, factor: f64) -> Problem<D, Scaled<C>> {
    let bounds = p.bounds.clone();
    let cost = Scaled {
        inner: p.cost,
        factor,
    };
    let q = Problem::new(p.dynamics, cost, p.x0, p.horizon).expect("same problem");
    match bounds {
        Some(b) => q.with_bounds(b).expect("same bounds"),
        None => q,
    }
}

/// Runs the generic `check(name, &problem, &initial_controls)` on the
/// three paper problems from their default starts.
macro_rules! on_paper_problems {
    ($check:ident) => {
        let m = MuscleArmReach::default();
        $check("muscle arm", &m.problem().unwrap(), &m.initial_controls());
        let t = TorqueArmReach::default();
        $check("torque arm", &t.problem().unwrap(), &t.initial_controls());
        let s = PendulumSwingUp::default();
        $check("pendulum", &s.problem().unwrap(), &s.initial_controls());
    };
}

/// The first iteration whose cost is within `tol` (relative) of the final.
fn iterations_to(sol: &Solution, tol: f64) -> usize {
    sol.cost_history
        .iter()
        .position(|&c| c - sol.cost <= tol * sol.cost.abs())
        .expect("the final cost is in the history")
}

fn default_solve<D: Dynamics, C: Cost>(p: &Problem<D, C>, u0: &[f64]) -> Solution {
    let sol = solve(p, Some(u0), &Options::default()).expect("solve runs");
    assert!(sol.status.is_converged(), "{:?}", sol.status);
    sol
}

/// Scaling the cost by about 1e-6 or 1e6 takes exactly the iterations,
/// steps and (relative) regularisation of the unscaled problem, on all three
/// paper problems. Fails if any tolerance or regularisation is absolute (μ
/// was, with `mu_min = 1e-6` against the muscle arm's `R·dt = 1e-6`). The
/// factors are powers of two (2^∓20 ≈ 1e∓6), so that scaling is exact in
/// floating point and nothing but an absolute threshold can change a
/// decision.
#[test]
fn globalisation_is_scale_free() {
    fn check<D: Dynamics + Clone, C: Cost + Clone>(name: &str, p: &Problem<D, C>, u0: &[f64]) {
        let opts = Options {
            // regularised from the start, so that μ's scale matters
            mu_init: 4.0,
            ..Options::default()
        };
        let reference = solve(p, Some(u0), &opts).expect("solve runs");
        assert!(reference.iterations > 3, "{name}");
        for factor in [2f64.powi(-20), 2f64.powi(20)] {
            let q = scaled(p.clone(), factor);
            let sol = solve(&q, Some(u0), &opts).expect("solve runs");
            for (a, b) in sol.trace.iter().zip(&reference.trace) {
                let at = format!("{name} × {factor}, iteration {}", a.iteration);
                assert_eq!(a.step, b.step, "{at}");
                assert_eq!(a.regularization, b.regularization, "{at}");
                assert_eq!(a.cost / factor, b.cost, "{at}");
                assert_eq!(a.gradient_norm / factor, b.gradient_norm, "{at}");
            }
            assert_eq!(sol.status, reference.status, "{name} × {factor}");
            assert_eq!(sol.iterations, reference.iterations, "{name} × {factor}");
            assert_eq!(sol.cost / factor, reference.cost, "{name} × {factor}");
        }
    }
    on_paper_problems!(check);
}

/// The second-order terms near a minimum make the last iterations
/// Newton-like: the pendulum reaches 1e-6 of its optimum in 7 iterations
/// (13 with Gauss–Newton throughout) and stops after 8 (22); the torque
/// arm after 6 (7).
#[test]
fn second_order_terms_shorten_the_tail() {
    let s = PendulumSwingUp::default();
    let p = s.problem().unwrap();
    let sol = default_solve(&p, &s.initial_controls());
    assert!(
        iterations_to(&sol, 1e-6) <= 7,
        "{}",
        iterations_to(&sol, 1e-6)
    );
    assert!(sol.iterations <= 8, "{}", sol.iterations);
    assert!(sol.evaluations.second_derivatives > 0);
    let gauss_newton = Options {
        second_order_below: 0.0,
        ..Options::default()
    };
    let gn = solve(&p, Some(&s.initial_controls()), &gauss_newton).unwrap();
    assert_eq!(gn.evaluations.second_derivatives, 0);
    assert!(gn.iterations > sol.iterations + 5);
    assert!((gn.cost - sol.cost).abs() <= 1e-9 * sol.cost);

    let t = TorqueArmReach::default();
    let sol = default_solve(&t.problem().unwrap(), &t.initial_controls());
    assert!(sol.iterations <= 6, "{}", sol.iterations);
}

/// The muscle arm from u = 0.1 with default options: within 1e-6 of the
/// final cost after at most 30 iterations (measured 28; 61 before issue 11,
/// 50 with the second-order terms alone; the target of 15 is not
/// met, see BENCHMARKS.md), converged, in the better minimum (at or below
/// 3.52e-6: measured 3.51891e-6, where the unregularised first step leads
/// to 3.58127e-6), in the bounds.
#[test]
fn muscle_arm_default_convergence() {
    let m = MuscleArmReach::default();
    let p = m.problem().unwrap();
    let sol = default_solve(&p, &m.initial_controls());
    assert!(
        iterations_to(&sol, 1e-6) <= 30,
        "{}",
        iterations_to(&sol, 1e-6)
    );
    assert_eq!(sol.status, Status::ConvergedGradient);
    assert!(sol.cost <= 3.52e-6, "{:e}", sol.cost);
    assert!(sol.controls.iter().all(|u| (0.0..=1.0).contains(u)));
    // the first step was rejected: its actual reduction (0.71) fell short
    // of 0.9 of the predicted one (1.02); the repeated one is regularised
    assert!(!sol.trace[0].accepted && sol.trace[1].regularization > 0.0);
    // without the first-step test the solve lands in the worse minimum
    let accept_any = Options {
        first_step_ratio: 0.0,
        ..Options::default()
    };
    let plain = solve(&p, Some(&m.initial_controls()), &accept_any).unwrap();
    assert!(
        plain.cost > 3.58e-6 && plain.trace[0].accepted,
        "{:e}",
        plain.cost
    );
}

/// The first-step test never ends a solve: where μ cannot grow (here
/// `mu_init = mu_min = mu_max`), the first step, whose actual reduction
/// falls short of 0.9 of the predicted one, is taken as the line search
/// found it (before the fix the solve stopped at once with `no_descent`
/// and returned the initial controls; a 3-segment hand reach did so with
/// default options, its μ driven to the maximum by an indefinite hand
/// Hessian).
#[test]
fn the_first_step_test_gives_way_at_the_largest_regularisation() {
    let m = MuscleArmReach::default();
    let p = m.problem().unwrap();
    let pinned = Options {
        mu_init: 1.0,
        mu_min: 1.0,
        mu_max: 1.0,
        ..Options::default()
    };
    let sol = solve(&p, Some(&m.initial_controls()), &pinned).unwrap();
    assert!(sol.trace[0].accepted, "{:?}", sol.trace[0]);
    assert!(sol.iterations > 1 && sol.status != Status::NoDescent);
    assert!(sol.cost < 0.5 * sol.cost_history[0], "{:e}", sol.cost);
}

/// Re-solving from the optimum (issue 27): on main the gradient tests,
/// relative to the start's own gradient (2.5e-15 on the muscle arm), could
/// not pass there, and the solve stepped once and said `stalled`. The
/// unregularised model's predicted reduction — its Newton decrement — is
/// negligible at an optimum: converged after 0 iterations, for ILQR and
/// DDP on all three paper problems, at the same cost and controls; a start
/// a little off the optimum is not stopped by it.
#[test]
fn a_solve_from_the_optimum_converges_at_once() {
    use ilqr::core::Method;
    fn check<D: Dynamics, C: Cost>(name: &str, p: &Problem<D, C>, u0: &[f64]) {
        for method in [Method::Ilqr, Method::Ddp] {
            let opts = Options {
                method,
                ..Options::default()
            };
            let first = solve(p, Some(u0), &opts).unwrap();
            assert!(first.status.is_converged(), "{name}, {method}");
            let again = solve(p, Some(&first.controls), &opts).unwrap();
            assert_eq!(again.status, Status::ConvergedCost, "{name}, {method}");
            assert!(
                again.iterations <= 1,
                "{name}, {method}: {}",
                again.iterations
            );
            assert_eq!(again.cost, first.cost, "{name}, {method}");
            // off the optimum by 1 %: the decrement is not negligible
            let off: Vec<f64> = first.controls.iter().map(|u| 0.99 * u).collect();
            let near = solve(p, Some(&off), &opts).unwrap();
            assert!(near.iterations > 1, "{name}, {method}: {}", near.iterations);
        }
    }
    on_paper_problems!(check);
}

/// A restart near the muscle arm's optimum (its controls × 1.001, clamped
/// into [0, 1]) converges in at most 30 iterations (issue 27's target;
/// measured 28) to that optimum, where Tassa's μ decrease alone
/// (`mu_ratio_decrease = 0`, the rule before issue 27) crawled for 279: μ
/// cycled between 0 and 16 while the Gauss–Newton model overpredicted.
#[test]
fn a_restart_near_the_muscle_arms_optimum_converges_quickly() {
    let m = MuscleArmReach::default();
    let p = m.problem().unwrap();
    let best = default_solve(&p, &m.initial_controls());
    let near: Vec<f64> = best
        .controls
        .iter()
        .map(|u| (1.001 * u).clamp(0.0, 1.0))
        .collect();
    let sol = default_solve(&p, &near);
    assert!(sol.iterations <= 30, "{}", sol.iterations);
    assert!(
        (sol.cost - best.cost).abs() <= 1e-9 * best.cost,
        "{:e}",
        sol.cost
    );
    let tassa = Options {
        mu_ratio_decrease: 0.0,
        max_iter: 1000,
        ..Options::default()
    };
    let old = solve(&p, Some(&near), &tassa).unwrap();
    assert!(old.iterations > 100, "{}", old.iterations);
}

/// The random smooth systems of the convergence suite
/// (`ilqr::bench_problems::smooth_case`, seeds 0–59; some open-loop
/// unstable): ILQR with default options converges on all but at most one
/// (issue 27's target; measured 59 of 60, seed 44 `stalled`; 56 before the
/// issue), each converged one at a cost no DDP solve from its result
/// improves by more than 1e-6 of it (the gradient test, relative to a
/// start's gradient that an unstable system makes huge — 2.7e9 on seed 55
/// — stops within that of a minimum: 9e-7 there).
#[test]
fn random_smooth_systems_converge() {
    use ilqr::bench_problems::smooth_case;
    use ilqr::core::{Method, Solver};
    let opts = Options {
        max_iter: 3000,
        ..Options::default()
    };
    let mut failures = Vec::new();
    for seed in 0..60 {
        let (p, u0) = smooth_case(seed);
        let sol = Solver::new(&p).unwrap().solve(Some(&u0), &opts).unwrap();
        if !sol.status.is_converged() {
            failures.push((seed, sol.status));
            continue;
        }
        let ddp = Options {
            method: Method::Ddp,
            ..opts.clone()
        };
        let polish = Solver::new(&p)
            .unwrap()
            .solve(Some(&sol.controls), &ddp)
            .unwrap();
        assert!(
            polish.cost >= sol.cost - 1e-6 * sol.cost.abs(),
            "seed {seed}: {} then DDP {}",
            sol.cost,
            polish.cost
        );
    }
    assert!(failures.len() <= 1, "{failures:?}");
}

/// The 3-segment arm's hand reaches (`models/three_segment_arm.json`, from
/// θ = (0.2, 0.5, 0)) with `gauss_newton_cost = 1` (the hand cost's
/// Gauss–Newton terminal Hessian in ILQR's Gauss–Newton pass) converge in at
/// most 100 iterations (issue 27's target; measured 44, 40 and 33 for these
/// three targets) at local minima that DDP, started from them, cannot
/// improve by more than 1e-9 of their cost; with the exact Hessian (the
/// default) the same solves take more than 100 (measured 154, 209, 142).
#[test]
fn a_three_segment_hand_reach_converges_within_100_iterations() {
    use biomech_models::reach::{ChainReach, Target};
    let file =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/three_segment_arm.json");
    let gauss_newton = Options {
        gauss_newton_cost: 1.0,
        ..Options::default()
    };
    for hand in [[0.1, 0.5], [0.3, 0.4], [0.0, 0.6]] {
        let model = biomech_models::load(&file).expect("model file");
        let setup = ChainReach::new(model, vec![0.2, 0.5, 0.0], Target::Hand(hand));
        let p = setup.problem().expect("problem");
        let u0 = setup.initial_controls();
        let sol = solve(&p, Some(&u0), &gauss_newton).expect("solve runs");
        assert!(sol.status.is_converged(), "{hand:?}: {:?}", sol.status);
        assert!(sol.iterations <= 100, "{hand:?}: {}", sol.iterations);
        let ddp = Options {
            method: ilqr::core::Method::Ddp,
            ..Options::default()
        };
        let polished = solve(&p, Some(&sol.controls), &ddp).expect("solve runs");
        assert!(
            polished.cost >= sol.cost * (1.0 - 1e-9),
            "{hand:?}: {:e} after {:e}",
            polished.cost,
            sol.cost
        );
        let exact = solve(&p, Some(&u0), &Options::default()).expect("solve runs");
        assert!(exact.iterations > 100, "{hand:?}: {}", exact.iterations);
    }
}

/// The paper arm's hand reach to (−0.2, 0.3) (the README's example):
/// with `gauss_newton_cost = 1` ILQR is drawn to a stationary point at
/// about 3.66e-5 that is no minimum (DDP cannot leave it either) and says
/// so (`no_descent`, never a converged status); with the exact Hessian
/// (the default) it converges to the minimum near 4.25e-6.
#[test]
fn gauss_newton_on_a_far_reach_ends_at_a_saddle_and_says_so() {
    use biomech_models::reach::{ChainReach, Target};
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/paper_arm.json");
    let model = biomech_models::load(&file).expect("model file");
    let setup = ChainReach::new(model, vec![0.2, 0.5], Target::Hand([-0.2, 0.3]));
    let p = setup.problem().expect("problem");
    let u0 = setup.initial_controls();
    let exact = default_solve(&p, &u0);
    assert!(exact.cost < 5e-6, "{:e}", exact.cost);
    let opts = Options {
        gauss_newton_cost: 1.0,
        max_iter: 1000,
        ..Options::default()
    };
    let gn = solve(&p, Some(&u0), &opts).expect("solve runs");
    assert!(!gn.status.is_converged(), "{:?}", gn.status);
    assert!(gn.cost > 3e-5, "{:e}", gn.cost);
}
