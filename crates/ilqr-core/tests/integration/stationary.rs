//! A zero gradient is not a minimum (issue 30, item 8): at a start where
//! the projected gradient vanishes exactly (by symmetry), every method
//! used to report convergence after 0 iterations; a converged status there
//! now needs the second-order condition, else it is `stationary_point`.

use ilqr_core::{
    Bounds, ContinuousDynamics, Cost, Euler, LinearDynamics, Method, ModelResult, Options, Problem,
    Solver, Status,
};

/// `x' = x + u` with running cost `a u² + u⁴` and no terminal cost: at
/// `u = 0` the gradient is exactly 0; for `a < 0` the minimum is at
/// `u = ±√(−a / 2)`, cost `−a² / 4` per step.
struct Quartic(f64);

impl Cost for Quartic {
    fn running(&self, _x: &[f64], u: &[f64], _k: usize) -> ModelResult<f64> {
        Ok(self.0 * u[0] * u[0] + u[0].powi(4))
    }
    fn terminal(&self, _x: &[f64]) -> ModelResult<f64> {
        Ok(0.0)
    }
}

fn quartic(a: f64) -> Problem<LinearDynamics, Quartic> {
    let sys = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1).unwrap();
    Problem::new(sys, Quartic(a), vec![0.0], 3).unwrap()
}

fn solve<D, C>(problem: Problem<D, C>, u: Option<&[f64]>, method: Method) -> ilqr_core::Solution
where
    D: ilqr_core::Dynamics,
    C: Cost,
{
    let opts = Options {
        method,
        max_iter: 500,
        ..Options::default()
    };
    Solver::new(problem).unwrap().solve(u, &opts).unwrap()
}

/// `−u² + u⁴` from `u = 0`: a maximum along every control. On main every
/// method said `converged_gradient` at cost 0 (the minimum is −0.75).
#[test]
fn a_maximum_with_zero_gradient_is_a_stationary_point_not_a_minimum() {
    for method in Method::ALL {
        let sol = solve(quartic(-1.0), None, method);
        assert_eq!(
            sol.status,
            Status::StationaryPoint,
            "{method}: {}",
            sol.message()
        );
        assert!(!sol.status.is_converged());
        assert_eq!((sol.iterations, sol.cost), (0, 0.0), "{method}");
        assert!(sol.message().contains("not a minimum"));
    }
    // from elsewhere the descent methods find the minimum
    for method in [Method::Ilqr, Method::Ddp, Method::Ode] {
        let sol = solve(quartic(-1.0), Some(&[0.3, -0.2, 0.1]), method);
        assert!(sol.status.is_converged(), "{method}: {}", sol.message());
        assert!((sol.cost + 0.75).abs() < 1e-8, "{method}: {}", sol.cost);
    }
}

/// A bound at the stationary point does not hide it: at `u = 0` on the
/// lower bound of `[0, 2]`, with zero gradient, the control is free to rise
/// and the cost falls.
#[test]
fn a_stationary_point_on_a_bound_is_found_too() {
    let problem = quartic(-1.0)
        .with_bounds(Bounds::new(vec![0.0], vec![2.0]).unwrap())
        .unwrap();
    let sol = solve(problem, None, Method::Ilqr);
    assert_eq!(sol.status, Status::StationaryPoint, "{}", sol.message());
}

/// Zero-gradient minima still converge: `u² + u⁴` (positive definite) and
/// `u⁴` (positive semi-definite: the Hessian is 0 there).
#[test]
fn a_minimum_with_zero_gradient_still_converges() {
    for a in [1.0, 0.0] {
        for method in Method::ALL {
            let sol = solve(quartic(a), None, method);
            assert!(
                sol.status.is_converged(),
                "a = {a}, {method}: {}",
                sol.message()
            );
            assert_eq!(sol.iterations, 0);
        }
    }
}

/// A pendulum at rest hanging down, to be swung up (cost `1 + cos θ` at the
/// end, θ from hanging), with zero controls: the gradient is exactly zero
/// by symmetry, and the end cost is at its maximum.
#[test]
fn a_pendulum_hanging_at_rest_is_a_stationary_point() {
    struct Hanging;
    impl ContinuousDynamics for Hanging {
        fn state_dim(&self) -> usize {
            2
        }
        fn control_dim(&self) -> usize {
            1
        }
        fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
            xd[0] = x[1];
            xd[1] = -9.8 * x[0].sin() - 0.01 * x[1] + u[0];
            Ok(())
        }
    }
    struct SwingUp;
    impl Cost for SwingUp {
        fn running(&self, _x: &[f64], u: &[f64], _k: usize) -> ModelResult<f64> {
            Ok(1e-3 * u[0] * u[0])
        }
        fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
            Ok(10.0 * (1.0 + x[0].cos()) + x[1] * x[1])
        }
    }
    for method in Method::ALL {
        let problem = Problem::new(
            Euler::new(Hanging, 0.02).unwrap(),
            SwingUp,
            vec![0.0, 0.0],
            100,
        )
        .unwrap();
        let sol = solve(problem, None, method);
        assert_eq!(
            sol.status,
            Status::StationaryPoint,
            "{method}: {}",
            sol.message()
        );
    }
}
