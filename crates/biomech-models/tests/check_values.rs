//! The whole-rollout check values of MODELS.md.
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
