#![allow(clippy::needless_range_loop)]
//! Every bad input returns its typed error, user errors pass through
//! unchanged, and non-finite rollouts end with a status, never a panic.

use crate::common;

use common::Pendulum;
use ilqr_core::{
    solve, Bounds, ContinuousDynamics, Error, Euler, LinearDynamics, ModelError, ModelResult,
    Options, Problem, QuadraticCost, Rk4, SemiImplicitEuler, Status,
};

fn pendulum_cost() -> QuadraticCost {
    QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], 0.01).unwrap()
}

fn pendulum() -> Problem<Euler<Pendulum>, QuadraticCost> {
    Problem::new(
        Euler::new(Pendulum, 0.01).unwrap(),
        pendulum_cost(),
        vec![3.0, 0.0],
        100,
    )
    .unwrap()
}

#[test]
fn problem_inputs_are_checked() {
    let euler = || Euler::new(Pendulum, 0.01).unwrap();
    let e = Problem::new(euler(), pendulum_cost(), vec![0.0; 3], 10).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Dimension {
                what: "x0",
                expected: 2,
                got: 3
            }
        ),
        "{e}"
    );
    let e = Problem::new(euler(), pendulum_cost(), vec![f64::NAN, 0.0], 10).unwrap_err();
    assert!(
        matches!(
            e,
            Error::NonFinite {
                what: "x0",
                index: 0,
                ..
            }
        ),
        "{e}"
    );
    let e = Problem::new(euler(), pendulum_cost(), vec![f64::INFINITY, 0.0], 10).unwrap_err();
    assert!(matches!(e, Error::NonFinite { what: "x0", .. }));
    let e = Problem::new(euler(), pendulum_cost(), vec![0.0; 2], 0).unwrap_err();
    assert!(matches!(e, Error::ZeroHorizon));
    assert!(e.to_string().contains("horizon"));
    let e = Bounds::new(vec![0.0, 2.0], vec![1.0, 1.0]).unwrap_err();
    assert!(matches!(e, Error::BoundsInverted { index: 1, .. }), "{e}");
    assert!(e.to_string().contains("lower[1] = 2"));
    let e = Bounds::new(vec![f64::NAN], vec![1.0]).unwrap_err();
    assert!(matches!(
        e,
        Error::NonFinite {
            what: "bounds.lower",
            ..
        }
    ));
    let e = Bounds::new(vec![0.0], vec![1.0, 2.0]).unwrap_err();
    assert!(matches!(
        e,
        Error::Dimension {
            what: "bounds.upper",
            ..
        }
    ));
    let e = pendulum()
        .with_bounds(Bounds::new(vec![0.0; 2], vec![1.0; 2]).unwrap())
        .unwrap_err();
    assert!(matches!(
        e,
        Error::Dimension {
            what: "bounds.lower",
            expected: 1,
            got: 2
        }
    ));
    for dt in [0.0, -0.1, f64::NAN] {
        assert!(matches!(
            Euler::new(Pendulum, dt),
            Err(Error::Invalid { what: "dt", .. })
        ));
        assert!(matches!(
            Rk4::new(Pendulum, dt),
            Err(Error::Invalid { what: "dt", .. })
        ));
    }
    assert!(matches!(
        SemiImplicitEuler::new(Pendulum, 0.01, 2),
        Err(Error::Invalid { what: "nq", .. })
    ));
    assert!(matches!(
        LinearDynamics::new(vec![1.0; 3], vec![1.0], 2, 1),
        Err(Error::Invalid { what: "A", .. })
    ));
    assert!(matches!(
        LinearDynamics::new(vec![1.0; 4], vec![1.0], 2, 1),
        Err(Error::Dimension { what: "B", .. })
    ));
}

#[test]
fn cost_weights_are_checked() {
    let t = vec![0.0; 2];
    let eye = |d: f64| vec![d, 0.0, 0.0, d];
    // R must be positive definite
    for r in [vec![0.0], vec![-1.0]] {
        let e = QuadraticCost::new(eye(0.0), r, eye(1.0), t.clone(), 0.01).unwrap_err();
        assert!(matches!(e, Error::Definiteness { what: "R", .. }), "{e}");
    }
    // Q and Q_f positive semi-definite (zero is fine)
    assert!(QuadraticCost::new(eye(0.0), vec![1.0], eye(0.0), t.clone(), 0.01).is_ok());
    let indefinite = vec![1.0, 2.0, 2.0, 1.0];
    let e =
        QuadraticCost::new(indefinite.clone(), vec![1.0], eye(1.0), t.clone(), 0.01).unwrap_err();
    assert!(matches!(e, Error::Definiteness { what: "Q", .. }), "{e}");
    let e = QuadraticCost::new(eye(1.0), vec![1.0], indefinite, t.clone(), 0.01).unwrap_err();
    assert!(matches!(e, Error::Definiteness { what: "Q_f", .. }), "{e}");
    let asym = vec![1.0, 0.5, 0.0, 1.0];
    let e = QuadraticCost::new(asym, vec![1.0], eye(1.0), t.clone(), 0.01).unwrap_err();
    assert!(e.to_string().contains("symmetric"), "{e}");
    let e = QuadraticCost::new(vec![1.0; 3], vec![1.0], eye(1.0), t.clone(), 0.01).unwrap_err();
    assert!(matches!(
        e,
        Error::Dimension {
            what: "Q",
            expected: 4,
            got: 3
        }
    ));
    let e = QuadraticCost::new(eye(1.0), vec![1.0; 3], eye(1.0), t.clone(), 0.01).unwrap_err();
    assert!(matches!(e, Error::Invalid { what: "R", .. }));
    let e =
        QuadraticCost::new(eye(1.0), vec![1.0], eye(1.0), vec![f64::NAN, 0.0], 0.01).unwrap_err();
    assert!(matches!(
        e,
        Error::NonFinite {
            what: "x_target",
            ..
        }
    ));
    let e = QuadraticCost::new(eye(f64::NAN), vec![1.0], eye(1.0), t, 0.01).unwrap_err();
    assert!(matches!(e, Error::NonFinite { what: "Q", .. }));
}

#[test]
fn solve_inputs_are_checked() {
    let p = pendulum();
    let e = solve(&p, Some(&[0.0; 99]), &Options::default()).unwrap_err();
    assert!(matches!(
        e,
        Error::Dimension {
            what: "u_init",
            expected: 100,
            got: 99
        }
    ));
    let mut u = vec![0.0; 100];
    u[7] = f64::NAN;
    let e = solve(&p, Some(&u), &Options::default()).unwrap_err();
    assert!(matches!(
        e,
        Error::NonFinite {
            what: "u_init",
            index: 7,
            ..
        }
    ));
    let bad = Options {
        mu_factor: 1.0,
        ..Options::default()
    };
    assert!(matches!(
        solve(&p, None, &bad),
        Err(Error::Invalid {
            what: "mu_factor",
            ..
        })
    ));
    let bad = Options {
        cost_tol: -1.0,
        ..Options::default()
    };
    assert!(matches!(
        solve(&p, None, &bad),
        Err(Error::Invalid {
            what: "cost_tol",
            ..
        })
    ));
    assert!(matches!(
        "newton".parse::<ilqr_core::Method>(),
        Err(Error::Invalid { what: "method", .. })
    ));
    // initial controls outside the bounds are clamped, not rejected
    let bp = pendulum()
        .with_bounds(Bounds::new(vec![-1.0], vec![1.0]).unwrap())
        .unwrap();
    let sol = solve(&bp, Some(&[5.0; 100]), &Options::default()).unwrap();
    assert!(sol.controls.iter().all(|u| u.abs() <= 1.0));
}

#[derive(Debug)]
struct Custom(u32);
impl std::fmt::Display for Custom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "custom failure {}", self.0)
    }
}
impl std::error::Error for Custom {}

/// Fails (with a user error) once the angle leaves [-5, 5], or returns NaN
/// beyond |u| > 50, depending on the mode.
struct Fragile {
    nan_on_large_u: bool,
}
impl ContinuousDynamics for Fragile {
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
        if self.nan_on_large_u {
            if u[0].abs() > 50.0 {
                xd.fill(f64::NAN);
                return Ok(());
            }
        } else if x[0].abs() > 5.0 {
            return Err(ModelError::new(Custom(42)));
        }
        Pendulum.derivative(x, u, xd)
    }
}

#[test]
fn user_errors_pass_through_unchanged() {
    let p = Problem::new(
        Euler::new(
            Fragile {
                nan_on_large_u: false,
            },
            0.01,
        )
        .unwrap(),
        pendulum_cost(),
        vec![3.0, 0.0],
        100,
    )
    .unwrap();
    // large constant torque drives θ past 5 during the initial rollout
    let e = solve(&p, Some(&[200.0; 100]), &Options::default()).unwrap_err();
    let Error::Model(inner) = e else {
        panic!("expected a model error, got {e:?}")
    };
    let custom = inner.downcast::<Custom>().unwrap();
    assert_eq!(custom.0, 42);
}

#[test]
fn non_finite_rollouts_end_with_a_status_or_are_recovered() {
    let make = || {
        Problem::new(
            Euler::new(
                Fragile {
                    nan_on_large_u: true,
                },
                0.01,
            )
            .unwrap(),
            pendulum_cost(),
            vec![3.0, 0.0],
            100,
        )
        .unwrap()
    };
    let p = make();
    // non-finite from the start: status, no panic, the iterate is returned
    let sol = solve(&p, Some(&[100.0; 100]), &Options::default()).unwrap();
    assert_eq!(sol.status, Status::NonFinite);
    assert_eq!(sol.iterations, 0);
    assert_eq!(sol.controls, vec![100.0; 100]);
    // NaN met during the line search: smaller steps recover, cost decreases
    let sol = solve(&p, None, &Options::default()).unwrap();
    assert_ne!(sol.status, Status::NonFinite);
    assert!(sol.cost.is_finite() && sol.cost < sol.cost_history[0]);
    assert!(sol.controls.iter().all(|u| u.abs() <= 50.0));
    // the paper's variant, which cannot backtrack, says so
    let sol = solve(
        &p,
        None,
        &Options {
            method: ilqr_core::Method::IlqrPaper,
            ..Options::default()
        },
    )
    .unwrap();
    assert!(sol.cost.is_finite());
    let _ = sol.status.message();
    // rollout of a diverging sequence reports a non-finite cost, no panic
    assert!(!make().rollout(&[100.0; 100]).unwrap().cost.is_finite());
    assert_eq!(make().state_dim(), 2);
}

#[test]
fn empty_state_or_control_is_rejected() {
    #[derive(Debug)]
    struct Empty(usize, usize);
    impl ilqr_core::Dynamics for Empty {
        fn state_dim(&self) -> usize {
            self.0
        }
        fn control_dim(&self) -> usize {
            self.1
        }
        fn step(&self, _: &[f64], _: &[f64], _: usize, _: &mut [f64]) -> ModelResult<()> {
            Ok(())
        }
    }
    let cost = QuadraticCost::diagonal(&[1.0], &[], &[1.0], &[0.0], 0.1).unwrap();
    let e = Problem::new(Empty(1, 0), cost, vec![0.0], 5).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Invalid {
                what: "dynamics",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("m = 0"));
}
