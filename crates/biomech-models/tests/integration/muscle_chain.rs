//! Muscles as data on a planar chain: the paper's arm written as data is
//! the hand-written `MuscleArm` to 1e-12 (dynamics and Jacobians) at random
//! states and controls; random chains of 1–3 segments with random muscle
//! layouts, with the paper's or De Groote's curves, have exact Jacobians
//! (fourth-order finite differences), with cosine and polynomial moment
//! arms; bad muscles are named.

use crate::common;

use biomech_models::muscle_chain::{
    Arm, Curves, MuscleChain, MuscleChainParams, TendonGeometry, MAX_POLYNOMIAL,
};
use biomech_models::{
    ArmParams, DeGrooteCurves, MomentArm, MuscleArm, MuscleParams, TensionParams,
};
use common::{check_jacobians, random_chain_point, random_muscle_chain, Rng};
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

/// The paper's arm as data, by the general code and by `MuscleChain::new`
/// (which runs the hand-written kernel for this layout), and a variant of
/// its numbers (other forces, moment arms, segments and time constants,
/// some arms constant) by both: the hand-written arm of the same numbers.
#[test]
fn the_papers_arm_as_data_is_the_hand_written_muscle_arm() {
    let (arm, muscles) = (ArmParams::default(), MuscleParams::default());
    let mut other = (arm, muscles);
    other.0.mass[1] *= 1.3;
    other.0.length[0] = 0.27;
    other.0.friction[1] = 0.01;
    other.1.pcsa[2] *= 0.6;
    other.1.moment_arms[4][1].b *= 1.5;
    other.1.moment_arms[0][1] = biomech_models::MomentArm::constant(0.03);
    other.1.t_deact = 0.08;
    for (arm, muscles) in [(arm, muscles), other] {
        let params = MuscleChainParams::from_paper(&arm, &muscles);
        let paper = MuscleArm::new(arm, muscles).unwrap();
        for data in [
            MuscleChain::new(params.clone()).unwrap(),
            MuscleChain::general(params).unwrap(),
        ] {
            same_as_the_hand_written_arm(&data, &paper);
        }
    }
}

fn same_as_the_hand_written_arm(data: &MuscleChain, paper: &MuscleArm) {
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

/// A point with every activation at least 0.05 and each control still off
/// the activation switch: the paper's `A(a)` has a kink at `a = 0` (it is 0
/// below), which central differences straddle.
fn away_from_zero_activation(
    (mut x, mut u): (Vec<f64>, Vec<f64>),
    k: usize,
) -> (Vec<f64>, Vec<f64>) {
    for (i, ui) in u.iter_mut().enumerate() {
        let a = &mut x[2 * k + i];
        if *a < 0.05 {
            *a = 0.05;
            if (*ui - *a).abs() < 1e-3 {
                *ui = 0.5;
            }
        }
    }
    (x, u)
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
            let model = random_muscle_chain(&mut rng, k, p, curves);
            let (x, u) = away_from_zero_activation(random_chain_point(&mut rng, &model, false), k);
            check_jacobians(&model, &x, &u, 1e-5, 1e-5);
        }
    }
    // more distinct moment-arm waves (joint, c) than the shared table holds
    let model = random_muscle_chain(&mut rng, 3, 30, Curves::Paper(TensionParams::default()));
    let (x, u) = away_from_zero_activation(random_chain_point(&mut rng, &model, false), 3);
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

/// `(xx, ux, uu)` of `w · F` at `(x, u)`.
fn second(sys: &dyn ContinuousDynamics, x: &[f64], u: &[f64], w: &[f64]) -> [Vec<f64>; 3] {
    let (n, m) = (x.len(), u.len());
    let (mut xx, mut ux, mut uu) = (vec![0.0; n * n], vec![0.0; m * n], vec![0.0; m * m]);
    let out = ilqr_core::Hessians {
        xx: &mut xx,
        ux: &mut ux,
        uu: &mut uu,
    };
    sys.second_derivatives(x, u, w, out).unwrap();
    [xx, ux, uu]
}

/// The muscle chains' second derivatives (the skeleton's by differences
/// along the states, the activations' exact: the hand-written arm's scheme,
/// whose exactness `tests/integration/dual_numbers.rs` checks against dual numbers)
/// agree with the core's default differences along every direction, for
/// random chains (the state block to rounding, the control blocks to the
/// default's truncation error); the paper's arm as data gives the
/// hand-written arm's; a loaded `Model` forwards them.
#[test]
fn second_derivatives_agree_with_the_default_differences() {
    let mut rng = Rng(21);
    for k in 1..=3 {
        for case in 0..6 {
            let curves = if case % 2 == 0 {
                Curves::Paper(TensionParams::default())
            } else {
                Curves::DeGroote {
                    curves: DeGrooteCurves::default(),
                    max_velocity: 10.0,
                }
            };
            let model = random_muscle_chain(&mut rng, k, 1 + case, curves);
            let (x, u) = away_from_zero_activation(random_chain_point(&mut rng, &model, false), k);
            let w: Vec<f64> = (0..x.len()).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let ours = second(&model, &x, &u, &w);
            let default = second(&common::DefaultSecond(&model), &x, &u, &w);
            let scale = ours[0]
                .iter()
                .chain(&default[1])
                .chain(&default[2])
                .fold(1.0f64, |s, v| s.max(v.abs()));
            for (block, tol) in [(0, 1e-9), (1, 1e-6), (2, 1e-6)] {
                for (a, b) in ours[block].iter().zip(&default[block]) {
                    assert!(
                        (a - b).abs() <= tol * scale,
                        "k {k} case {case} block {block}: {a} vs {b} (scale {scale})"
                    );
                }
            }
        }
    }
    let (arm, muscles) = (ArmParams::default(), MuscleParams::default());
    let data = MuscleChain::new(MuscleChainParams::from_paper(&arm, &muscles)).unwrap();
    let paper = MuscleArm::new(arm, muscles).unwrap();
    let loaded = biomech_models::Model::Muscles(Box::new(data.clone()));
    let x = [0.4, 1.1, 0.3, -0.2, 0.1, 0.2, 0.3, 0.1, 0.05, 0.2];
    let u = [0.5, 0.1, 0.6, 0.05, 0.3, 0.1];
    let w: Vec<f64> = (0..10).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let (a, b, c) = (
        second(&data, &x, &u, &w),
        second(&paper, &x, &u, &w),
        second(&loaded, &x, &u, &w),
    );
    for block in 0..3 {
        let scale = b[block].iter().fold(1.0f64, |s, v| s.max(v.abs()));
        for (p, q) in a[block].iter().zip(&b[block]) {
            assert!((p - q).abs() <= 1e-9 * scale, "block {block}: {p} vs {q}");
        }
        assert_eq!(a[block], c[block]);
    }
}
