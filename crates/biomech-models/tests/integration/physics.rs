//! Physical sanity of the models.
use biomech_models::{
    ArmParams, BiomechError, Integrator, MuscleArm, MuscleParams, Pendulum, PendulumParams,
    TorqueArm,
};
use ilqr_core::Dynamics;

fn simulate_energy(friction: [f64; 4], dt: f64, steps: usize) -> Vec<f64> {
    let params = ArmParams {
        friction,
        ..ArmParams::default()
    };
    let arm = TorqueArm::new(params).unwrap();
    let f = Integrator::Rk4.discretize(arm, dt, 2).unwrap();
    let mut x = vec![0.3, 0.9, 2.0, -3.0];
    let mut next = vec![0.0; 4];
    let mut e = vec![params.kinetic_energy(&x).unwrap()];
    for k in 0..steps {
        f.step(&x, &[0.0, 0.0], k, &mut next).unwrap();
        std::mem::swap(&mut x, &mut next);
        e.push(params.kinetic_energy(&x).unwrap());
    }
    e
}

#[test]
fn frictionless_arm_conserves_kinetic_energy_under_rk4() {
    let e = simulate_energy([0.0; 4], 0.001, 1000);
    let e0 = e[0];
    let drift = e.iter().fold(0.0f64, |s, v| s.max((v - e0).abs())) / e0;
    assert!(drift < 1e-9, "relative energy drift {drift:e}");
    // also with the problems' dt = 0.01
    let e = simulate_energy([0.0; 4], 0.01, 100);
    let drift = e.iter().fold(0.0f64, |s, v| s.max((v - e[0]).abs())) / e[0];
    assert!(
        drift < 1e-6,
        "relative energy drift at dt = 0.01: {drift:e}"
    );
}

#[test]
fn friction_dissipates_energy() {
    let e = simulate_energy(ArmParams::default().friction, 0.001, 1000);
    for w in e.windows(2) {
        assert!(w[1] < w[0], "energy did not decrease: {} -> {}", w[0], w[1]);
    }
    assert!(e[1000] < 0.9 * e[0]);
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_over_the_joint_range() {
    let p = ArmParams::default();
    for i in 0..=200 {
        for j in 0..=20 {
            let th = [
                std::f64::consts::PI * j as f64 / 20.0,
                std::f64::consts::PI * i as f64 / 200.0,
            ];
            let m = p.mass_matrix(th);
            assert_eq!(m[1], m[2]);
            let det = m[0] * m[3] - m[1] * m[2];
            assert!(
                m[0] > 0.0 && det > 0.0,
                "M({th:?}) = {m:?} not positive definite"
            );
        }
    }
}

/// Eigenvalues of a real 2 × 2 matrix as (re, im) pairs.
fn eig2(a: [f64; 4]) -> [(f64, f64); 2] {
    let tr = a[0] + a[3];
    let det = a[0] * a[3] - a[1] * a[2];
    let disc = tr * tr / 4.0 - det;
    if disc >= 0.0 {
        let s = disc.sqrt();
        [(tr / 2.0 + s, 0.0), (tr / 2.0 - s, 0.0)]
    } else {
        let s = (-disc).sqrt();
        [(tr / 2.0, s), (tr / 2.0, -s)]
    }
}

#[test]
fn pendulum_hanging_is_stable_and_upright_unstable() {
    let p = Pendulum::new(PendulumParams::default()).unwrap();
    let hanging = eig2(p.linearization(std::f64::consts::PI));
    assert!(hanging.iter().all(|(re, _)| *re < 0.0), "{hanging:?}");
    assert!(hanging[0].1 != 0.0, "hanging equilibrium should oscillate");
    let upright = eig2(p.linearization(0.0));
    assert!(upright.iter().any(|(re, _)| *re > 0.0), "{upright:?}");
    assert!((upright[0].0 - (-0.005 + (0.005f64.powi(2) + 9.8).sqrt())).abs() < 1e-12);
    // and the Jacobian used by the solver agrees with the linearization
    let mut fx = [0.0; 4];
    let mut fu = [0.0; 2];
    ilqr_core::ContinuousDynamics::jacobians(&p, &[0.0, 0.0], &[0.0], &mut fx, &mut fu).unwrap();
    assert_eq!(fx, p.linearization(0.0));
}

#[test]
fn invalid_parameters_are_rejected() {
    assert!(Pendulum::new(PendulumParams {
        length: 0.0,
        ..Default::default()
    })
    .is_err());
    assert!(TorqueArm::new(ArmParams {
        inertia: [0.025, -1.0],
        ..Default::default()
    })
    .is_err());
    let bad = ArmParams {
        friction: [f64::NAN, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    assert!(TorqueArm::new(bad).is_err());
}

#[test]
fn an_inverted_joint_range_is_rejected_naming_joint_min() {
    for (joint_min, joint_max) in [([2.0, 2.0], [0.0, 0.0]), ([0.0, 1.0], [1.0, 1.0])] {
        let muscles = MuscleParams {
            joint_min,
            joint_max,
            ..Default::default()
        };
        match MuscleArm::new(ArmParams::default(), muscles) {
            Err(BiomechError::InvalidParameter { what, reason }) => {
                assert_eq!(what, "muscles.joint_min");
                assert!(reason.contains("joint_max"), "{reason}");
            }
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }
}

#[test]
fn a_non_negative_vmax_is_rejected_naming_vmax() {
    for vmax in [0.0, 1.0, f64::NAN] {
        let mut muscles = MuscleParams::default();
        muscles.tension.vmax = vmax;
        match MuscleArm::new(ArmParams::default(), muscles) {
            Err(BiomechError::InvalidParameter { what, reason }) => {
                assert_eq!(what, "tension.vmax");
                assert!(reason.contains("must be negative"), "{reason}");
            }
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }
}
