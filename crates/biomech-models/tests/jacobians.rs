//! Exact Jacobians against fourth-order central finite differences.
mod common;

use biomech_models::{ArmParams, Pendulum, PendulumParams, TorqueArm};
use common::{check_jacobians, Rng};
use ilqr_core::{ContinuousDynamics, Hessians};

#[test]
fn pendulum_jacobians_match_finite_differences() {
    let p = Pendulum::new(PendulumParams::default()).unwrap();
    let mut rng = Rng(1);
    for _ in 0..50 {
        let x = [rng.uniform(-4.0, 4.0), rng.uniform(-5.0, 5.0)];
        let u = [rng.uniform(-10.0, 10.0)];
        check_jacobians(&p, &x, &u, 1e-3, 1e-6);
    }
}

#[test]
fn pendulum_second_derivatives_match_finite_differences() {
    let p = Pendulum::new(PendulumParams::default()).unwrap();
    let x = [0.7, -1.3];
    let u = [0.4];
    let w = [0.3, -2.0];
    let (mut xx, mut ux, mut uu) = ([0.0; 4], [0.0; 2], [0.0; 1]);
    p.second_derivatives(
        &x,
        &u,
        &w,
        Hessians {
            xx: &mut xx,
            ux: &mut ux,
            uu: &mut uu,
        },
    )
    .unwrap();
    // ∂²(w·F)/∂x1² = -w2 g/l sin x1, all others zero
    let h = 1e-4;
    let f = |t: f64| {
        let mut out = [0.0; 2];
        p.derivative(&[x[0] + t, x[1]], &u, &mut out).unwrap();
        w[0] * out[0] + w[1] * out[1]
    };
    let fd = (f(h) - 2.0 * f(0.0) + f(-h)) / (h * h);
    assert!((xx[0] - fd).abs() < 1e-5 * fd.abs(), "{} vs {fd}", xx[0]);
    assert_eq!(&xx[1..], &[0.0; 3]);
    assert_eq!((ux, uu), ([0.0; 2], [0.0]));
}

#[test]
fn torque_arm_jacobians_match_finite_differences() {
    let mut rng = Rng(2);
    for friction in [ArmParams::default().friction, [0.0; 4]] {
        let arm = TorqueArm::new(ArmParams {
            friction,
            ..ArmParams::default()
        })
        .unwrap();
        for _ in 0..50 {
            let x = [
                rng.uniform(-1.0, 4.0),
                rng.uniform(-1.0, 4.0),
                rng.uniform(-8.0, 8.0),
                rng.uniform(-8.0, 8.0),
            ];
            let u = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
            check_jacobians(&arm, &x, &u, 1e-3, 1e-6);
        }
    }
}

#[test]
fn the_check_detects_a_wrong_jacobian() {
    // The checker itself must be able to fail: a model whose Jacobian has
    // a 1e-5 relative error.
    struct Wrong(TorqueArm);
    impl ContinuousDynamics for Wrong {
        fn state_dim(&self) -> usize {
            4
        }
        fn control_dim(&self) -> usize {
            2
        }
        fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ilqr_core::ModelResult<()> {
            self.0.derivative(x, u, xd)
        }
        fn jacobians(
            &self,
            x: &[f64],
            u: &[f64],
            fx: &mut [f64],
            fu: &mut [f64],
        ) -> ilqr_core::ModelResult<()> {
            self.0.jacobians(x, u, fx, fu)?;
            fx[2 * 4 + 1] *= 1.0 + 1e-5;
            Ok(())
        }
    }
    let w = Wrong(TorqueArm::new(ArmParams::default()).unwrap());
    let r = std::panic::catch_unwind(|| {
        check_jacobians(&w, &[0.3, 0.8, 1.0, -2.0], &[0.5, 0.1], 1e-3, 1e-6)
    });
    assert!(r.is_err());
}
