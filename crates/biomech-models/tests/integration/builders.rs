//! Problem builders: settings, integrators, error paths and user outputs.
use biomech_models::{
    ArmParams, BiomechError, Integrator, MuscleArmReach, PendulumSwingUp, TorqueArmReach,
};
use ilqr_core::{solve, Method, Options};

#[test]
fn invalid_settings_are_typed_errors() {
    let bad = [
        PendulumSwingUp {
            dt: 0.0,
            ..Default::default()
        }
        .problem()
        .err(),
        PendulumSwingUp {
            horizon: 0,
            ..Default::default()
        }
        .problem()
        .err(),
        PendulumSwingUp {
            r: -1.0,
            ..Default::default()
        }
        .problem()
        .err(),
        PendulumSwingUp {
            x0: [f64::NAN, 0.0],
            ..Default::default()
        }
        .problem()
        .err(),
    ];
    for e in bad {
        assert!(
            matches!(e, Some(BiomechError::InvalidParameter { .. })),
            "{e:?}"
        );
    }
    let e = MuscleArmReach {
        u_min: 1.0,
        u_max: 0.0,
        ..Default::default()
    }
    .problem()
    .err();
    assert!(matches!(e, Some(BiomechError::Core(_))), "{e:?}");
    let mut s = MuscleArmReach::default();
    s.muscles.t_act = 0.0;
    assert!(s.problem().is_err());
    let mut s = MuscleArmReach::default();
    s.muscles.moment_arms[0] = [biomech_models::MomentArm::constant(0.0); 2];
    assert!(
        s.problem().is_err(),
        "a muscle without moment arms has no length mapping"
    );
    let e = TorqueArmReach {
        terminal_velocity_weight: -1.0,
        ..Default::default()
    }
    .problem()
    .err();
    assert!(e.is_some());
}

#[test]
fn every_integrator_builds_and_they_agree_to_first_order() {
    let mut finals = Vec::new();
    for integrator in [
        Integrator::Euler,
        Integrator::Rk4,
        Integrator::SemiImplicitEuler,
    ] {
        let s = MuscleArmReach {
            integrator,
            ..Default::default()
        };
        let p = s.problem().unwrap();
        assert_eq!((p.state_dim(), p.control_dim(), p.horizon), (10, 6, 50));
        assert!((p.dynamics.dt() - 0.01).abs() < 1e-15);
        let r = p.rollout(&s.initial_controls()).unwrap();
        finals.push(r.states[500..502].to_vec());
    }
    // the same motion, up to O(dt) differences
    for f in &finals[1..] {
        assert!((f[0] - finals[0][0]).abs() < 0.05 && (f[1] - finals[0][1]).abs() < 0.05);
        assert!(f != &finals[0]);
    }
}

#[test]
fn overridden_settings_take_effect() {
    let s = TorqueArmReach {
        target: [0.5, 0.5],
        horizon: 30,
        terminal_velocity_weight: 1.0,
        arm: ArmParams {
            friction: [0.0; 4],
            ..Default::default()
        },
        ..Default::default()
    };
    let p = s.problem().unwrap();
    assert_eq!(p.horizon, 30);
    let r = p.rollout(&s.initial_controls()).unwrap();
    // at rest at (0.2, 0.5): 0.5 * 0.3²
    assert!((r.cost - 0.045).abs() < 1e-12);
    let sol = solve(&p, None, &Options::default()).unwrap();
    assert!(sol.status.is_converged());
    let x = sol.final_state();
    assert!((x[0] - 0.5).abs() < 1e-2 && (x[1] - 0.5).abs() < 1e-2 && x[2].abs() < 1e-1);
}

#[test]
fn muscle_outputs_along_the_optimal_trajectory() {
    let s = MuscleArmReach::default();
    let p = s.problem().unwrap();
    let sol = solve(&p, Some(&s.initial_controls()), &Options::default()).unwrap();
    let model = s.model().unwrap();
    let traj = model.muscle_trajectory(&sol.states).unwrap();
    assert_eq!(traj.len(), 51);
    for (k, m) in traj.iter().enumerate() {
        let x = sol.x(k);
        // torque = M(θ) F
        for j in 0..2 {
            let tau: f64 = (0..6).map(|i| m.moment_arm[i][j] * m.force[i]).sum();
            assert!((tau - m.torque[j]).abs() < 1e-9 * tau.abs().max(1.0));
        }
        assert_eq!(&m.activation[..], &x[4..]);
        assert!(
            m.length.iter().all(|l| (0.5..1.3).contains(l)),
            "{:?}",
            m.length
        );
    }
    let hand = s.arm.trajectory_kinematics(&sol.states, 10).unwrap();
    let goal = s.arm.forward_kinematics(s.target);
    let last = hand[50].hand;
    assert!(((last[0] - goal.hand[0]).powi(2) + (last[1] - goal.hand[1]).powi(2)).sqrt() < 1e-2);
    assert!(s.arm.trajectory_kinematics(&sol.states, 3).is_err());
    assert!(model.muscle_trajectory(&sol.states[..15]).is_err());
}

#[test]
fn ddp_solves_the_arm_problems() {
    let opts = Options {
        method: Method::Ddp,
        ..Options::default()
    };
    let s = TorqueArmReach::default();
    let sol = solve(&s.problem().unwrap(), None, &opts).unwrap();
    println!(
        "torque arm DDP: {:?} in {} iterations, cost {:e}",
        sol.status, sol.iterations, sol.cost
    );
    assert!(sol.status.is_converged());
    let s = MuscleArmReach::default();
    let sol = solve(&s.problem().unwrap(), Some(&s.initial_controls()), &opts).unwrap();
    println!(
        "muscle arm DDP: {:?} in {} iterations, cost {:e}",
        sol.status, sol.iterations, sol.cost
    );
    assert!(sol.status.is_converged());
    let x = sol.final_state();
    assert!((x[0] - 1.0).abs() < 1e-2 && (x[1] - 1.5).abs() < 1e-2);
}
