//! Muscles as data on a planar chain: the paper's arm written as data is
//! the hand-written `MuscleArm` to 1e-12 (dynamics and Jacobians) at random
//! states and controls; random chains of 1–3 segments with random muscle
//! layouts, with the paper's or De Groote's curves, have exact Jacobians
//! (fourth-order finite differences), with cosine and polynomial moment
//! arms; bad muscles are named.

mod common;

use biomech_models::chain::{ChainParams, Segment};
use biomech_models::muscle_chain::{
    Arm, Curves, MuscleChain, MuscleChainParams, MuscleSpec, TendonGeometry, MAX_POLYNOMIAL,
};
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
                    let a = sign * rng.uniform(0.015, 0.04);
                    let arm = if rng.uniform(0.0, 1.0) < 0.3 {
                        // a polynomial of degree 1–5 whose terms past the
                        // constant stay below 4 mm each over [0, 2.5] rad
                        let degree = 1 + (rng.next_u64() % 5) as usize;
                        let mut p = vec![a];
                        for q in 1..=degree {
                            p.push(rng.uniform(-1.0, 1.0) * 0.004 / 2.5f64.powi(q as i32));
                        }
                        Arm::Polynomial(p)
                    } else {
                        Arm::Cosine(MomentArm {
                            a,
                            b: sign * rng.uniform(-0.01, 0.01),
                            c: rng.uniform(0.0, 2.0),
                        })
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
            edit(&|p| p.muscles[5].moment_arms[0].1 = Arm::Polynomial(vec![0.01, f64::NAN])),
            "not finite",
        ),
        (edit(&|p| p.t_deact = 0.0), "t_deact"),
        (
            edit(&|p| p.muscles[2].moment_arms[0].1 = Arm::Polynomial(vec![])),
            "muscle 2 (\"SF\"): the moment arm at joint 0 a polynomial needs 1 to 6",
        ),
        (
            edit(&|p| p.muscles[2].moment_arms[0].1 = Arm::Polynomial(vec![0.01; 7])),
            "got 7",
        ),
        (
            edit(&|p| p.muscles[0].moment_arms = vec![(1, MomentArm::constant(0.0).into())]),
            "cannot be mapped",
        ),
    ];
    for (params, what) in cases {
        let e = MuscleChain::new(params).unwrap_err();
        assert!(e.to_string().contains(what), "{what}: {e}");
    }
}

/// The same reach (Table 1's muscle-arm row: every method, default options)
/// solved with the arm as data and with the hand-written arm: the same
/// iterations, status and cost for each.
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
    // Table 1's row: every method of the comparison, default options
    for method in ilqr_core::Method::DETERMINISTIC {
        let options = Options {
            method,
            ..Options::default()
        };
        let (a, b) = (
            solve(&problem, Some(&u0), &options).unwrap(),
            solve(&paper, Some(&u0), &options).unwrap(),
        );
        let name = method.name();
        assert_eq!((a.iterations, a.status), (b.iterations, b.status), "{name}");
        assert!(
            (a.cost - b.cost).abs() <= 1e-9 * b.cost,
            "{name}: {} vs {}",
            a.cost,
            b.cost
        );
        if method == ilqr_core::Method::Ilqr {
            close(&a.controls, &b.controls, "controls");
        }
    }
}

/// An arm's slope is the derivative of its value and its value the
/// derivative of its excursion (central differences), excursion(0) = 0,
/// for both forms; a polynomial's value is the sum of its terms.
#[test]
fn moment_arm_forms_are_consistent() {
    let arms = [
        Arm::Cosine(MomentArm {
            a: 0.03,
            b: -0.011,
            c: 1.9,
        }),
        Arm::Cosine(MomentArm::constant(-0.02)),
        Arm::Polynomial(vec![0.02]),
        Arm::Polynomial(vec![0.02, 0.01, -0.004, 0.0007, 0.0002, -0.00003]),
    ];
    assert_eq!(MAX_POLYNOMIAL, 6);
    let h = 1e-5;
    for arm in &arms {
        assert_eq!(arm.excursion(0.0), 0.0);
        for theta in [-0.7, 0.0, 0.4, 1.3, 2.4] {
            let slope = (arm.value(theta + h) - arm.value(theta - h)) / (2.0 * h);
            let value = (arm.excursion(theta + h) - arm.excursion(theta - h)) / (2.0 * h);
            assert!((slope - arm.slope(theta)).abs() < 1e-9, "{arm:?} {theta}");
            assert!((value - arm.value(theta)).abs() < 1e-9, "{arm:?} {theta}");
        }
    }
    let p = [0.02, 0.01, -0.004, 0.0007, 0.0002, -0.00003];
    let direct: f64 = p
        .iter()
        .enumerate()
        .map(|(q, c)| c * 1.3f64.powi(q as i32))
        .sum();
    assert!((Arm::Polynomial(p.to_vec()).value(1.3) - direct).abs() < 1e-15);
}

/// A muscle whose arms are polynomials equal to a cosine arm's constant and
/// linear parts is the model with those arms (the polynomial path and the
/// cosine path agree); and the tendon geometry maps onto the same lengths
/// as the range it gives.
#[test]
fn polynomial_arms_and_tendon_geometry_are_the_same_model() {
    let mut cosine = MuscleChainParams::from_paper(&ArmParams::default(), &MuscleParams::default());
    // constant arms in both forms
    for m in cosine.muscles.iter_mut() {
        for (_, arm) in m.moment_arms.iter_mut() {
            let a = arm.value(0.8);
            *arm = MomentArm::constant(a).into();
        }
    }
    let mut poly = cosine.clone();
    for m in poly.muscles.iter_mut() {
        for (_, arm) in m.moment_arms.iter_mut() {
            *arm = Arm::Polynomial(vec![arm.value(0.0), 0.0, 0.0]);
        }
    }
    let (a, b) = (
        MuscleChain::new(cosine).unwrap(),
        MuscleChain::new(poly).unwrap(),
    );
    let mut x = [0.0; 10];
    x[..4].copy_from_slice(&[0.4, 1.1, 0.3, -0.2]);
    x[4..].copy_from_slice(&[0.1, 0.2, 0.3, 0.1, 0.05, 0.2]);
    let u = [0.6; 6];
    let (mut fa, mut fb) = ([0.0; 10], [0.0; 10]);
    a.derivative(&x, &u, &mut fa).unwrap();
    b.derivative(&x, &u, &mut fb).unwrap();
    close(&fa, &fb, "derivative");
    let (mut ja, mut jb, mut ua, mut ub) = ([0.0; 100], [0.0; 100], [0.0; 60], [0.0; 60]);
    a.jacobians(&x, &u, &mut ja, &mut ua).unwrap();
    b.jacobians(&x, &u, &mut jb, &mut ub).unwrap();
    close(&ja, &jb, "fx");
    close(&ua, &ub, "fu");

    // a 2 cm flexor over [0, 2.5] rad: L_MT from 0.31 m to 0.26 m
    let g = TendonGeometry {
        optimal_fiber_length: 0.1,
        tendon_slack_length: 0.2,
        length_at_zero: 0.31,
    };
    let arms = [(0, Arm::Polynomial(vec![0.015, 0.004]))];
    let (lo, hi) = g.range(&arms, &[(0.0, 2.5)]);
    let exc = 0.015 * 2.5 + 0.002 * 2.5 * 2.5;
    assert!((lo - 1.1).abs() < 1e-12);
    assert!((hi - (0.31 - exc - 0.2) / 0.1).abs() < 1e-12);
    assert!(g.validate().is_ok());
    let bad = TendonGeometry {
        optimal_fiber_length: 0.0,
        ..g
    };
    assert!(bad
        .validate()
        .unwrap_err()
        .to_string()
        .contains("optimal_fiber_length"));
}
