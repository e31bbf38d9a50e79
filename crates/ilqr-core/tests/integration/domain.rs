//! Functions with a domain (issue 30, item 3): a value that is NaN, +∞ or
//! a domain error at a trial point is a rejected step, finite differences
//! at a point near the domain's edge stay inside it, and a solve that
//! still ends `non_finite` says which function at which knot.

use ilqr_core::{
    Cost, Dynamics, Hessians, LinearDynamics, Method, ModelError, ModelResult, NonFiniteAt,
    NonFiniteSource, Options, Problem, Solver, Status,
};

/// A double integrator (dt = 0.05) whose control must stay in (−1, 1) and
/// velocity below 0.5, as log barriers (NaN outside: `ln` of a negative
/// number), driven to rest at position 1.2.
struct Barrier;

const DT: f64 = 0.05;

impl Cost for Barrier {
    fn running(&self, x: &[f64], u: &[f64], _k: usize) -> ModelResult<f64> {
        Ok(1e-3 * (u[0] * u[0] - (1.0 - u[0] * u[0]).ln() - (0.5 - x[1]).ln()))
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        Ok(100.0 * ((x[0] - 1.2).powi(2) + x[1] * x[1]))
    }
}

fn barrier_problem() -> Problem<LinearDynamics, Barrier> {
    let sys = LinearDynamics::new(vec![1.0, DT, 0.0, 1.0], vec![0.0, DT], 2, 1).unwrap();
    Problem::new(sys, Barrier, vec![0.0, 0.0], 60).unwrap()
}

fn options(method: Method) -> Options {
    Options {
        method,
        max_iter: 1000,
        ..Options::default()
    }
}

/// The barrier problem from a feasible start: the descent methods converge,
/// to one optimum strictly inside the domain; the trials their line
/// searches rejected went outside it (NaN), which on main ended them
/// `non_finite`.
#[test]
fn a_log_barrier_converges_from_a_feasible_start() {
    let mut best = f64::INFINITY;
    let mut costs = Vec::new();
    for method in [Method::Ilqr, Method::Ddp, Method::Ilqg, Method::Cgd] {
        let mut solver = Solver::new(barrier_problem()).unwrap();
        let sol = solver.solve(None, &options(method)).unwrap();
        assert!(sol.status.is_converged(), "{method}: {}", sol.message());
        assert!(sol.controls.iter().all(|u| u.abs() < 1.0), "{method}");
        assert!((0..=60).all(|k| sol.x(k)[1] < 0.5), "{method}");
        best = best.min(sol.cost);
        costs.push((method, sol.cost));
    }
    for (method, cost) in costs {
        assert!(
            (cost - best).abs() <= 1e-6 * best,
            "{method}: {cost} vs {best}"
        );
    }
}

/// The paper's ILQR takes the full step of eq. (19) without a line search:
/// when that step leaves the domain it stops, returning the start, and says
/// where.
#[test]
fn the_papers_full_step_outside_the_domain_says_where() {
    let mut solver = Solver::new(barrier_problem()).unwrap();
    let sol = solver.solve(None, &options(Method::IlqrPaper)).unwrap();
    assert_eq!(sol.status, Status::NonFinite);
    let at = sol.non_finite.expect("a location");
    assert_eq!(at.source, NonFiniteSource::RunningCost);
    assert!(at.knot < 60);
    assert!(
        sol.message().contains("the running cost at knot"),
        "{}",
        sol.message()
    );
    assert!(sol.cost.is_finite());
}

/// A start outside the domain ends at once, naming the first knot whose
/// running cost is not finite; a NaN of the dynamics or the terminal cost
/// is named too.
#[test]
fn a_start_outside_the_domain_names_the_function_and_the_knot() {
    let mut u = vec![0.5; 60];
    u[7] = 1.5;
    u[9] = 2.0;
    let mut solver = Solver::new(barrier_problem()).unwrap();
    let sol = solver.solve(Some(&u), &Options::default()).unwrap();
    assert_eq!(sol.status, Status::NonFinite);
    assert_eq!(sol.iterations, 0);
    let at = NonFiniteAt {
        source: NonFiniteSource::RunningCost,
        knot: 7,
    };
    assert_eq!(sol.non_finite, Some(at));
    assert_eq!(
        sol.message(),
        format!(
            "{}: the running cost at knot 7",
            Status::NonFinite.message()
        )
    );

    struct Blows;
    impl Dynamics for Blows {
        fn state_dim(&self) -> usize {
            1
        }
        fn control_dim(&self) -> usize {
            1
        }
        fn step(&self, x: &[f64], u: &[f64], k: usize, out: &mut [f64]) -> ModelResult<()> {
            if k == 4 && u[0] > 1.0 {
                return Err(ModelError::domain("u > 1 at knot 4"));
            }
            out[0] = x[0] + 0.1 * u[0];
            Ok(())
        }
    }
    struct Terminal;
    impl Cost for Terminal {
        fn running(&self, _x: &[f64], u: &[f64], _k: usize) -> ModelResult<f64> {
            Ok(u[0] * u[0])
        }
        fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
            Ok(if x[0] > 10.0 { f64::NAN } else { x[0] * x[0] })
        }
    }
    let mut solver = Solver::new(Problem::new(Blows, Terminal, vec![0.0], 6).unwrap()).unwrap();
    let sol = solver.solve(Some(&[0.0, 0.0, 0.0, 0.0, 2.0, 0.0]), &Options::default());
    let at = sol.unwrap().non_finite.unwrap();
    assert_eq!((at.source, at.knot), (NonFiniteSource::Dynamics, 4));
    let sol = solver
        .solve(
            Some(&[30.0, 30.0, 30.0, 30.0, 0.0, 30.0]),
            &Options::default(),
        )
        .unwrap();
    assert_eq!(sol.status, Status::NonFinite);
    let at = sol.non_finite.unwrap();
    assert_eq!((at.source, at.knot), (NonFiniteSource::TerminalCost, 6));
    assert!(sol.message().ends_with("the terminal cost (knot 6)"));
    // a solve that ends otherwise has no location
    let sol = solver.solve(None, &Options::default()).unwrap();
    assert!(sol.status.is_converged());
    assert_eq!(sol.non_finite, None);
}

/// The default finite differences of a cost at a point closer to its
/// domain's edge than their step: `−ln(1 − u)` at `1 − u = 1e-7` (the
/// steps are 6e-6 for the gradient, 1.2e-4 for the Hessian) and a terminal
/// `−ln(x)` at `x = 1e-7`, against the exact derivatives.
#[test]
fn finite_differences_near_the_domains_edge_stay_inside_it() {
    struct Edge;
    impl Cost for Edge {
        fn running(&self, x: &[f64], u: &[f64], _k: usize) -> ModelResult<f64> {
            Ok(x[0] * x[0] - (1.0 - u[0]).ln())
        }
        fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
            if x[0] <= 0.0 {
                return Err(ModelError::domain("x <= 0"));
            }
            Ok(-x[0].ln())
        }
    }
    let d = 1e-7;
    let (x, u) = ([0.3], [1.0 - d]);
    let (mut lx, mut lu) = ([0.0], [0.0]);
    let (mut xx, mut ux, mut uu) = ([0.0], [0.0], [0.0]);
    let hess = Hessians {
        xx: &mut xx,
        ux: &mut ux,
        uu: &mut uu,
    };
    Edge.running_derivatives(&x, &u, 0, &mut lx, &mut lu, hess)
        .unwrap();
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    let gap = 1.0 - u[0]; // d, as rounded
    assert!(rel(lu[0], 1.0 / gap) < 1e-2, "{} vs {}", lu[0], 1.0 / gap);
    assert!(
        rel(uu[0], 1.0 / (gap * gap)) < 1e-2,
        "{} vs {}",
        uu[0],
        1.0 / (gap * gap)
    );
    assert!(rel(lx[0], 0.6) < 1e-8 && rel(xx[0], 2.0) < 1e-5);
    assert!(ux[0].abs() < 1e-3);
    let (mut vx, mut vxx) = ([0.0], [0.0]);
    Edge.terminal_derivatives(&[d], &mut vx, &mut vxx).unwrap();
    assert!(rel(vx[0], -1.0 / d) < 1e-2, "{}", vx[0]);
    assert!(rel(vxx[0], 1.0 / (d * d)) < 1e-2, "{}", vxx[0]);
}

/// The default Jacobians of dynamics with a domain (`√x`, a domain error
/// below 0) at a point nearer the edge than their step.
#[test]
fn finite_difference_jacobians_near_the_domains_edge_stay_inside_it() {
    struct Root;
    impl Dynamics for Root {
        fn state_dim(&self) -> usize {
            1
        }
        fn control_dim(&self) -> usize {
            1
        }
        fn step(&self, x: &[f64], u: &[f64], _k: usize, out: &mut [f64]) -> ModelResult<()> {
            if x[0] < 0.0 {
                return Err(ModelError::domain("x < 0"));
            }
            out[0] = x[0].sqrt() + u[0];
            Ok(())
        }
    }
    let x = 1e-8;
    let (mut a, mut b) = ([0.0], [0.0]);
    Root.jacobians(&[x], &[0.0], 0, &mut a, &mut b).unwrap();
    let exact = 0.5 / x.sqrt();
    assert!((a[0] - exact).abs() < 1e-2 * exact, "{} vs {exact}", a[0]);
    assert!((b[0] - 1.0).abs() < 1e-8);
    // at a point away from the edge, the central difference of before
    Root.jacobians(&[0.25], &[0.0], 0, &mut a, &mut b).unwrap();
    assert!((a[0] - 1.0).abs() < 1e-9);
}
