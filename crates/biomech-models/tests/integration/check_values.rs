//! The check values of docs/models.md (section 4, and k, l(θ*), F_V of section 3).
use biomech_models::{PendulumSwingUp, TorqueArmReach};

#[test]
fn pendulum_zero_control_rollout() {
    let s = PendulumSwingUp::default();
    let p = s.problem().unwrap();
    let r = p.rollout(&s.initial_controls()).unwrap();
    assert!((r.cost - 4.934802201).abs() < 1e-8, "{}", r.cost);
    let xn = &r.states[200 * 2..];
    assert!((xn[0] - std::f64::consts::PI).abs() < 1e-12 && xn[1].abs() < 1e-12);
}

#[test]
fn torque_arm_zero_control_rollout() {
    let s = TorqueArmReach::default();
    let r = s.problem().unwrap().rollout(&s.initial_controls()).unwrap();
    assert!((r.cost - 0.82).abs() < 1e-12, "{}", r.cost);
    assert_eq!(&r.states[50 * 4..], &[0.2, 0.5, 0.0, 0.0]);
}

#[test]
fn torque_arm_constant_torque_rollout() {
    let s = TorqueArmReach::default();
    let u = [1.0, -0.5].repeat(50);
    let r = s.problem().unwrap().rollout(&u).unwrap();
    assert!((r.cost - 10.66451962).abs() < 1e-6, "{}", r.cost);
    let expect = [2.136694, -2.976260, 7.063249, -6.416770];
    for (a, b) in r.states[50 * 4..].iter().zip(expect) {
        assert!((a - b).abs() < 1e-6, "{:?}", &r.states[200..]);
    }
}

use biomech_models::{ArmParams, MuscleArm, MuscleArmReach, MuscleParams, TensionParams};

#[test]
fn muscle_length_scales_and_lengths() {
    let arm = MuscleArm::new(ArmParams::default(), MuscleParams::default()).unwrap();
    let k = arm.length_scales();
    let expect_k = [-5.2063, -7.5389, -3.9381, -3.0315, -2.5228, -1.8264];
    for (a, b) in k.iter().zip(expect_k) {
        assert!((a - b).abs() < 1e-4, "k = {k:?}");
    }
    let l = arm.lengths([1.0, 1.5]);
    let expect_l = [0.874, 1.015, 1.058, 0.827, 0.921, 0.981];
    for (a, b) in l.iter().zip(expect_l) {
        assert!((a - b).abs() < 5e-4, "l = {l:?}");
    }
    // the operating ranges at the ends of the joint range
    let p = MuscleParams::default();
    let l0 = arm.lengths([0.0, 0.0]);
    let l1 = arm.lengths([std::f64::consts::PI; 2]);
    for i in 0..6 {
        assert!((l0[i] - p.length_at_min[i]).abs() < 1e-12);
        assert!((l1[i] - p.length_at_max[i]).abs() < 1e-12);
    }
}

#[test]
fn force_velocity_check_values() {
    let t = TensionParams::default();
    assert!(
        (t.fv(1.0, -1.0) - 0.514).abs() < 5e-4,
        "{}",
        t.fv(1.0, -1.0)
    );
    assert!((t.fv(1.0, 1.0) - 1.358).abs() < 5e-4, "{}", t.fv(1.0, 1.0));
    for l in [0.6, 0.8, 1.0, 1.25] {
        assert_eq!(t.fv(l, 0.0), 1.0);
        // continuous across v = 0
        assert!((t.fv(l, 1e-9) - 1.0).abs() < 1e-8);
        assert!((t.fv(l, -1e-9) - 1.0).abs() < 1e-8);
    }
}

#[test]
fn muscle_arm_constant_input_rollout() {
    let s = MuscleArmReach::default();
    let r = s.problem().unwrap().rollout(&s.initial_controls()).unwrap();
    assert!((r.cost - 1.023968282).abs() < 1e-6, "{}", r.cost);
    let xn = &r.states[50 * 10..];
    let expect = [0.589892, 0.128962, 1.373360, -0.749124];
    for (a, b) in xn[..4].iter().zip(expect) {
        assert!((a - b).abs() < 1e-6, "{xn:?}");
    }
    for a in &xn[4..] {
        assert!((a - 0.099978).abs() < 1e-6, "{xn:?}");
    }
}

#[test]
fn muscle_length_guard() {
    use biomech_models::BiomechError;
    let t = TensionParams::default();
    assert!(matches!(
        t.tension_derivatives(0.5, 0.0, 0.0),
        Err(BiomechError::NonPositiveLength { .. })
    ));
    assert!(matches!(
        t.tension_derivatives(0.5, 2.5, 0.0),
        Err(BiomechError::ExponentOutOfRange { .. })
    ));
    assert!(t.tension_derivatives(0.5, f64::NAN, 0.0).is_err());
    // through the dynamics: an elbow angle far outside the range stretches
    // the elbow flexors beyond l <= 0 or Nf <= 0
    let arm = MuscleArm::new(ArmParams::default(), MuscleParams::default()).unwrap();
    let mut x = [0.0; 10];
    x[1] = 40.0;
    let mut xd = [0.0; 10];
    let err = ilqr_core::ContinuousDynamics::derivative(&arm, &x, &[0.0; 6], &mut xd).unwrap_err();
    assert!(err.downcast::<BiomechError>().is_ok());
}
