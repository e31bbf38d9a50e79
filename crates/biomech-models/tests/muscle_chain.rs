//! Muscles as data on a planar chain: the paper's arm written as data is
//! the hand-written `MuscleArm` to 1e-12 (dynamics and Jacobians) at random
//! states and controls; random chains of 1–3 segments with random muscle
//! layouts, with the paper's or De Groote's curves, have exact Jacobians
//! (fourth-order finite differences); bad muscles are named.

mod common;

use biomech_models::chain::{ChainParams, Segment};
use biomech_models::muscle_chain::{Curves, MuscleChain, MuscleChainParams, MuscleSpec};
use biomech_models::{
    ArmParams, DeGrooteCurves, MomentArm, MuscleArm, MuscleParams, TensionParams,
};
use common::{check_jacobians, Rng};
use ilqr_core::ContinuousDynamics;

fn close(a: &[f64], b: &[f64], what: &str) {
    let scale = b.iter().fold(1.0f64, |s, v| s.max(v.abs()));
    let err = a
        .iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max);
    assert!(err <= 1e-12 * scale, "{what}: {err:e} (scale {scale})");
}

#[test]
fn the_papers_arm_as_data_is_the_hand_written_muscle_arm() {
    let (arm, muscles) = (ArmParams::default(), MuscleParams::default());
    let data = MuscleChain::new(MuscleChainParams::from_paper(&arm, &muscles)).unwrap();
    let paper = MuscleArm::new(arm, muscles).unwrap();
    assert_eq!((data.state_dim(), data.control_dim()), (10, 6));
    let mut rng = Rng(11);
    for _ in 0..300 {
        let mut x = [0.0; 10];
        x[0] = rng.uniform(-0.5, 2.5);
        x[1] = rng.uniform(0.0, 2.5);
        x[2] = rng.uniform(-3.0, 3.0);
        x[3] = rng.uniform(-3.0, 3.0);
        for a in x[4..].iter_mut() {
            *a = rng.uniform(0.0, 1.0);
        }
        let u: Vec<f64> = (0..6).map(|_| rng.uniform(0.0, 1.0)).collect();
        let (mut a, mut b) = ([0.0; 10], [0.0; 10]);
        data.derivative(&x, &u, &mut a).unwrap();
        paper.derivative(&x, &u, &mut b).unwrap();
        close(&a, &b, "f");
        let (mut fa, mut ua, mut fb, mut ub) =
            (vec![0.0; 100], vec![0.0; 60], vec![0.0; 100], vec![0.0; 60]);
        data.jacobians(&x, &u, &mut fa, &mut ua).unwrap();
        paper.jacobians(&x, &u, &mut fb, &mut ub).unwrap();
        close(&fa, &fb, "fx");
        close(&ua, &ub, "fu");
    }
    let l = data.lengths(&[0.7, 1.2]);
    close(&l, &paper.lengths([0.7, 1.2]), "lengths");
}

/// A random chain of k segments with `p` random muscles, each spanning one
/// or two (adjacent) joints with random moment arms.
fn random_model(rng: &mut Rng, k: usize, p: usize, curves: Curves) -> MuscleChain {
    let segments = (0..k)
        .map(|_| {
            let (mass, length) = (rng.uniform(0.5, 3.0), rng.uniform(0.15, 0.45));
            let com = rng.uniform(0.3, 0.6) * length;
            Segment {
                mass,
                length,
                com,
                inertia: mass * com * com + rng.uniform(0.005, 0.05),
            }
        })
        .collect();
    let mut viscosity = vec![0.0; k * k];
    for j in 0..k {
        viscosity[j * k + j] = 0.05;
    }
    let chain = ChainParams {
        segments,
        viscosity,
        joint_range: vec![(0.0, 2.5); k],
    };
    let muscles = (0..p)
        .map(|i| {
            let first = (rng.next_u64() % k as u64) as usize;
            let mut joints = vec![first];
            if first + 1 < k && rng.uniform(0.0, 1.0) < 0.4 {
                joints.push(first + 1);
            }
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            let moment_arms = joints
                .into_iter()
                .map(|j| {
                    let arm = MomentArm {
                        a: sign * rng.uniform(0.015, 0.04),
                        b: sign * rng.uniform(-0.01, 0.01),
                        c: rng.uniform(0.0, 2.0),
                    };
                    (j, arm)
                })
                .collect();
            let (short, long) = (rng.uniform(0.6, 0.8), rng.uniform(1.1, 1.25));
            let (length_at_min, length_at_max) = if sign > 0.0 {
                (long, short)
            } else {
                (short, long)
            };
            MuscleSpec {
                name: format!("m{i}"),
                moment_arms,
                max_force: rng.uniform(100.0, 800.0),
                length_at_min,
                length_at_max,
            }
        })
        .collect();
    MuscleChain::new(MuscleChainParams {
        chain,
        muscles,
        curves,
        t_act: 0.05,
        t_deact: 0.066,
    })
    .unwrap()
}

#[test]
fn random_models_have_exact_jacobians() {
    let mut rng = Rng(5);
    for k in 1..=3 {
        for case in 0..15 {
            let p = 1 + (case % 5);
            let curves = if case % 3 == 0 {
                Curves::DeGroote {
                    curves: DeGrooteCurves::default(),
                    max_velocity: 10.0,
                }
            } else {
                Curves::Paper(TensionParams::default())
            };
            let model = random_model(&mut rng, k, p, curves);
            let n = 2 * k + p;
            let mut x = vec![0.0; n];
            for j in 0..k {
                x[j] = rng.uniform(0.3, 2.2);
                x[k + j] = rng.uniform(-2.0, 2.0);
            }
            for i in 0..p {
                x[2 * k + i] = rng.uniform(0.05, 0.9);
            }
            // controls away from the activation switch u = a
            let u: Vec<f64> = (0..p)
                .map(|i| {
                    let a = x[2 * k + i];
                    if case % 2 == 0 {
                        (a + 0.3).min(1.0)
                    } else {
                        a * 0.5
                    }
                })
                .collect();
            check_jacobians(&model, &x, &u, 1e-5, 1e-5);
        }
    }
    // more distinct moment-arm waves (joint, c) than the shared table holds
    let model = random_model(&mut rng, 3, 30, Curves::Paper(TensionParams::default()));
    let n = 6 + 30;
    let mut x = vec![0.0; n];
    for j in 0..3 {
        x[j] = rng.uniform(0.3, 2.2);
        x[3 + j] = rng.uniform(-2.0, 2.0);
    }
    for i in 0..30 {
        x[6 + i] = rng.uniform(0.05, 0.9);
    }
    let u: Vec<f64> = (0..30).map(|i| (x[6 + i] + 0.3).min(1.0)).collect();
    check_jacobians(&model, &x, &u, 1e-5, 1e-5);
}

#[test]
fn bad_muscles_are_named() {
    let base = MuscleChainParams::from_paper(&ArmParams::default(), &MuscleParams::default());
    let edit = |f: &dyn Fn(&mut MuscleChainParams)| {
        let mut p = base.clone();
        f(&mut p);
        p
    };
    let cases: Vec<(MuscleChainParams, &str)> = vec![
        (edit(&|p| p.muscles.clear()), "at least one muscle"),
        (
            edit(&|p| p.muscles[2].moment_arms[0].0 = 5),
            "muscle 2 (\"SF\"): joint 5 does not exist",
        ),
        (
            edit(&|p| p.muscles[4].moment_arms[1].0 = 0),
            "joint 0 is listed twice",
        ),
        (
            edit(&|p| p.muscles[1].moment_arms.clear()),
            "muscle 1 (\"EE\"): spans no joint",
        ),
        (edit(&|p| p.muscles[0].max_force = -1.0), "muscle 0"),
        (
            edit(&|p| p.muscles[3].length_at_min = 0.0),
            "muscle.length_at_min",
        ),
        (
            edit(&|p| p.muscles[5].moment_arms[0].1.a = f64::NAN),
            "not finite",
        ),
        (edit(&|p| p.t_deact = 0.0), "t_deact"),
        (
            edit(&|p| p.muscles[0].moment_arms = vec![(1, MomentArm::constant(0.0))]),
            "cannot be mapped",
        ),
    ];
    for (params, what) in cases {
        let e = MuscleChain::new(params).unwrap_err();
        assert!(e.to_string().contains(what), "{what}: {e}");
    }
}

/// The same reach (Table 1's muscle-arm row with default options) solved
/// with the arm as data and with the hand-written arm: the same iterations,
/// status and cost.
#[test]
fn the_papers_reach_solves_the_same_with_the_arm_as_data() {
    use biomech_models::MuscleArmReach;
    use ilqr_core::{solve, Euler, Options, Problem};
    let setup = MuscleArmReach::default();
    let paper = setup.problem().unwrap();
    let data = MuscleChain::new(MuscleChainParams::from_paper(&setup.arm, &setup.muscles)).unwrap();
    let problem = Problem::new(
        Euler::new(data, setup.dt).unwrap(),
        paper.cost.clone(),
        paper.x0.clone(),
        paper.horizon,
    )
    .unwrap()
    .with_bounds(paper.bounds.clone().unwrap())
    .unwrap();
    let u0 = setup.initial_controls();
    let (a, b) = (
        solve(&problem, Some(&u0), &Options::default()).unwrap(),
        solve(&paper, Some(&u0), &Options::default()).unwrap(),
    );
    assert_eq!((a.iterations, a.status), (b.iterations, b.status));
    assert!(
        (a.cost - b.cost).abs() <= 1e-9 * b.cost,
        "{} vs {}",
        a.cost,
        b.cost
    );
    close(&a.controls, &b.controls, "controls");
}
