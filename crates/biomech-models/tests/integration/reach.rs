//! Reaches with models from data: the paper's arm file with a joint-angle
//! target is the paper's muscle-arm reach (same iterations and cost as
//! `MuscleArmReach`), and without its muscles the torque-arm reach; the
//! hand-target cost has exact derivatives (against
//! central differences, Hessian included); the 3-segment arm brings its
//! hand to a point.

use crate::common;

use biomech_models::reach::{ChainReach, ReachCost, Target};
use biomech_models::{load, MuscleArmReach};
use common::Rng;
use ilqr_core::{solve, Cost, Options};

fn models_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models")
}

#[test]
fn the_paper_arm_file_with_an_angle_target_is_the_papers_reach() {
    let model = load(models_dir().join("paper_arm.json")).unwrap();
    let setup = ChainReach::new(model, vec![0.2, 0.5], Target::Angles(vec![1.0, 1.5]));
    let paper = MuscleArmReach::default();
    same_solve(
        (&setup.problem().unwrap(), &setup.initial_controls()),
        (&paper.problem().unwrap(), &paper.initial_controls()),
    );
}

/// Default-option solves of two problems from their starts: the same
/// iterations and status, the same cost to 1e-12.
fn same_solve<D1, C1, D2, C2>(
    (p, u): (&ilqr_core::Problem<D1, C1>, &[f64]),
    (q, v): (&ilqr_core::Problem<D2, C2>, &[f64]),
) where
    D1: ilqr_core::Dynamics,
    C1: Cost,
    D2: ilqr_core::Dynamics,
    C2: Cost,
{
    let a = solve(p, Some(u), &Options::default()).unwrap();
    let b = solve(q, Some(v), &Options::default()).unwrap();
    assert_eq!((a.iterations, a.status), (b.iterations, b.status));
    assert!(
        (a.cost - b.cost).abs() <= 1e-12 * b.cost,
        "{} vs {}",
        a.cost,
        b.cost
    );
}

/// The paper arm's skeleton without its muscles, torque-driven, with an
/// angle target is the paper's torque-arm reach.
#[test]
fn the_paper_arm_file_without_muscles_is_the_torque_arm_reach() {
    use biomech_models::{ModelFile, TorqueArmReach};
    let mut file = ModelFile::from_path(models_dir().join("paper_arm.json")).unwrap();
    file.muscles.clear();
    (file.specific_tension, file.curves, file.tension) = (None, None, None);
    (file.max_velocity, file.t_act, file.t_deact) = (None, None, None);
    let setup = ChainReach::new(
        file.build().unwrap(),
        vec![0.2, 0.5],
        Target::Angles(vec![1.0, 1.5]),
    );
    let torque = TorqueArmReach::default();
    same_solve(
        (&setup.problem().unwrap(), &setup.initial_controls()),
        (&torque.problem().unwrap(), &torque.initial_controls()),
    );
}

#[test]
fn the_hand_cost_has_exact_derivatives() {
    let mut rng = Rng(4);
    for file in ["elbow.json", "paper_arm.json", "three_segment_arm.json"] {
        let model = load(models_dir().join(file)).unwrap();
        let k = model.joints();
        let setup = ChainReach {
            terminal_velocity_weight: 0.3,
            ..ChainReach::new(model, vec![0.3; k], Target::Hand([0.1, 0.4]))
        };
        let problem = setup.problem().unwrap();
        let ReachCost::Hand(cost) = &problem.cost else {
            panic!("a hand cost")
        };
        let n = problem.state_dim();
        for _ in 0..10 {
            let x: Vec<f64> = (0..n).map(|_| rng.uniform(-1.5, 1.5)).collect();
            let (mut g, mut h) = (vec![0.0; n], vec![0.0; n * n]);
            cost.terminal_derivatives(&x, &mut g, &mut h).unwrap();
            let step = 1e-5;
            for i in 0..n {
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[i] += step;
                xm[i] -= step;
                let fd = (cost.terminal(&xp).unwrap() - cost.terminal(&xm).unwrap()) / (2.0 * step);
                assert!(
                    (fd - g[i]).abs() <= 1e-7 * (1.0 + g[i].abs()),
                    "{file} g[{i}]: {} vs {fd}",
                    g[i]
                );
                let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
                let mut scratch = vec![0.0; n * n];
                cost.terminal_derivatives(&xp, &mut gp, &mut scratch)
                    .unwrap();
                cost.terminal_derivatives(&xm, &mut gm, &mut scratch)
                    .unwrap();
                for j in 0..n {
                    let fd = (gp[j] - gm[j]) / (2.0 * step);
                    assert!(
                        (fd - h[j * n + i]).abs() <= 1e-6 * (1.0 + fd.abs()),
                        "{file} H[{j}, {i}]: {} vs {fd}",
                        h[j * n + i]
                    );
                }
            }
        }
    }
}

/// The segment lengths of a muscle-driven chain model, proximal first.
fn segment_lengths(model: &biomech_models::Model) -> Vec<f64> {
    let biomech_models::Model::Muscles(chain) = model else {
        panic!("muscle-driven")
    };
    chain
        .params()
        .chain
        .segments
        .iter()
        .map(|s| s.length)
        .collect()
}

/// The hand position of a chain of `lengths` at joint angles `theta`.
fn hand_at(lengths: &[f64], theta: &[f64]) -> [f64; 2] {
    let (mut phi, mut p) = (0.0f64, [0.0f64; 2]);
    for (l, a) in lengths.iter().zip(theta) {
        phi += a;
        p[0] += l * phi.cos();
        p[1] += l * phi.sin();
    }
    p
}

/// The hand cost's Gauss–Newton terminal Hessian is `w_h JᵀJ` in the
/// angles (J the hand position's Jacobian, here by central differences of
/// the forward kinematics written out) and `w_v` on the velocities; it
/// equals the exact Hessian where the hand is on its target.
#[test]
fn the_hand_cost_gauss_newton_hessian_is_jtj() {
    let mut rng = Rng(7);
    let model = load(models_dir().join("three_segment_arm.json")).unwrap();
    let lengths = segment_lengths(&model);
    let hand = |theta: &[f64]| hand_at(&lengths, theta);
    let (w, wv) = (100.0, 0.3);
    let on_target = hand(&[0.4, 0.9, -0.2]);
    for target in [[0.1, 0.4], on_target] {
        let setup = ChainReach {
            terminal_velocity_weight: wv,
            ..ChainReach::new(model.clone(), vec![0.3; 3], Target::Hand(target))
        };
        let problem = setup.problem().unwrap();
        let n = problem.state_dim();
        for trial in 0..10 {
            let mut x: Vec<f64> = (0..n).map(|_| rng.uniform(-1.5, 1.5)).collect();
            if target == on_target {
                x[..3].copy_from_slice(&[0.4, 0.9, -0.2]);
            }
            let mut gn = vec![f64::NAN; n * n];
            assert!(problem
                .cost
                .terminal_gauss_newton_hessian(&x, &mut gn)
                .unwrap());
            let step = 1e-6;
            let jac: Vec<[f64; 2]> = (0..3)
                .map(|j| {
                    let (mut tp, mut tm) = (x[..3].to_vec(), x[..3].to_vec());
                    tp[j] += step;
                    tm[j] -= step;
                    let (a, b) = (hand(&tp), hand(&tm));
                    [(a[0] - b[0]) / (2.0 * step), (a[1] - b[1]) / (2.0 * step)]
                })
                .collect();
            for i in 0..n {
                for j in 0..n {
                    let want = if i < 3 && j < 3 {
                        w * (jac[i][0] * jac[j][0] + jac[i][1] * jac[j][1])
                    } else if i == j && (3..6).contains(&i) {
                        wv
                    } else {
                        0.0
                    };
                    assert!(
                        (gn[i * n + j] - want).abs() <= 1e-6 * (1.0 + want.abs()),
                        "trial {trial} H[{i}, {j}]: {} vs {want}",
                        gn[i * n + j]
                    );
                }
            }
            if target == on_target {
                let (mut g, mut h) = (vec![0.0; n], vec![0.0; n * n]);
                problem
                    .cost
                    .terminal_derivatives(&x, &mut g, &mut h)
                    .unwrap();
                for (a, b) in gn.iter().zip(&h) {
                    assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{a} vs {b}");
                }
            }
        }
    }
}

/// A hand target far from the start: the hand Hessian is indefinite there
/// and drives μ to its maximum in the first iteration, where the first-step
/// test once ended the solve with `no_descent` at the initial controls
/// (cost 37.6). Default options now take the step and go on.
#[test]
fn a_far_hand_target_is_not_a_dead_end() {
    let model = load(models_dir().join("three_segment_arm.json")).unwrap();
    let lengths = segment_lengths(&model);
    let p = hand_at(&lengths, &[1.0, 1.5, 0.3]);
    let setup = ChainReach::new(model, vec![0.2, 0.5, 0.0], Target::Hand(p));
    let problem = setup.problem().unwrap();
    let sol = solve(
        &problem,
        Some(&setup.initial_controls()),
        &Options::default(),
    )
    .unwrap();
    assert!(sol.cost_history[0] > 30.0, "{:e}", sol.cost_history[0]);
    assert!(
        sol.iterations > 100,
        "{:?} at {}",
        sol.status,
        sol.iterations
    );
    assert!(sol.cost < 1e-4, "{:?}: {:e}", sol.status, sol.cost);
}

#[test]
fn the_three_segment_arm_brings_its_hand_to_a_point() {
    let model = load(models_dir().join("three_segment_arm.json")).unwrap();
    // the hand at θ = (1.0, 1.2, 0.3): l1 e(1.0) + l2 e(2.2) + l3 e(2.5)
    let (l1, l2, l3) = (0.30, 0.27, 0.18);
    let e = |a: f64| [a.cos(), a.sin()];
    let target = [
        l1 * e(1.0)[0] + l2 * e(2.2)[0] + l3 * e(2.5)[0],
        l1 * e(1.0)[1] + l2 * e(2.2)[1] + l3 * e(2.5)[1],
    ];
    let setup = ChainReach::new(model, vec![0.2, 0.5, 0.0], Target::Hand(target));
    let problem = setup.problem().unwrap();
    // redundant: 3 joints for a point in the plane, the posture's null space
    // fixed only by the control cost — many slow iterations
    let options = Options {
        max_iter: 2000,
        ..Options::default()
    };
    let sol = solve(&problem, Some(&setup.initial_controls()), &options).unwrap();
    let x = sol.final_state();
    let (p1, p2) = (x[0], x[0] + x[1]);
    let p3 = p2 + x[2];
    let hand = [
        l1 * p1.cos() + l2 * p2.cos() + l3 * p3.cos(),
        l1 * p1.sin() + l2 * p2.sin() + l3 * p3.sin(),
    ];
    let miss = ((hand[0] - target[0]).powi(2) + (hand[1] - target[1]).powi(2)).sqrt();
    println!(
        "3-segment hand reach: {:?} in {} iterations, miss {:.2} mm",
        sol.status,
        sol.iterations,
        miss * 1e3
    );
    assert!(sol.status.is_converged(), "{:?}", sol.status);
    assert!(miss < 5e-3, "misses by {miss} m");
}

#[test]
fn bad_reaches_are_named() {
    let model = load(models_dir().join("elbow.json")).unwrap();
    for (setup, what) in [
        (
            ChainReach::new(model.clone(), vec![0.1, 0.2], Target::Angles(vec![1.0])),
            "theta0",
        ),
        (
            ChainReach::new(model.clone(), vec![0.1], Target::Angles(vec![1.0, 2.0])),
            "target",
        ),
        (
            ChainReach::new(model.clone(), vec![0.1], Target::Hand([f64::NAN, 0.0])),
            "target",
        ),
        (
            ChainReach {
                horizon: 0,
                ..ChainReach::new(model.clone(), vec![0.1], Target::Angles(vec![1.0]))
            },
            "horizon",
        ),
        (
            ChainReach {
                dt: 0.0,
                ..ChainReach::new(model, vec![0.1], Target::Angles(vec![1.0]))
            },
            "dt",
        ),
    ] {
        let e = setup.problem().unwrap_err();
        assert!(e.to_string().contains(what), "{what}: {e}");
    }
}

#[test]
fn hand_costs_are_validated_and_built_as_the_reach_builds_them() {
    use biomech_models::reach::HandCost;
    let ok = |lengths: Vec<f64>, n| HandCost::new(lengths, [0.1, 0.4], 100.0, 0.3, 1e-4, 0.01, n);
    assert!(ok(vec![0.3], 2).is_ok());
    assert!(ok(vec![0.3, 0.33, 0.18], 14).is_ok());
    for (cost, what) in [
        (ok(vec![], 4), "lengths"),
        (ok(vec![0.1; 4], 8), "lengths"),
        (ok(vec![0.3, -0.33], 4), "lengths"),
        (ok(vec![0.3, f64::NAN], 4), "lengths"),
        (ok(vec![0.3, 0.33], 3), "state_dim"),
        (
            HandCost::new(vec![0.3], [f64::INFINITY, 0.0], 100.0, 0.0, 1e-4, 0.01, 2),
            "target",
        ),
        (
            HandCost::new(vec![0.3], [0.0, 0.0], 0.0, 0.0, 1e-4, 0.01, 2),
            "hand_weight",
        ),
        (
            HandCost::new(vec![0.3], [0.0, 0.0], 1.0, -1.0, 1e-4, 0.01, 2),
            "terminal_velocity_weight",
        ),
        (
            HandCost::new(vec![0.3], [0.0, 0.0], 1.0, 0.0, f64::NAN, 0.01, 2),
            "r",
        ),
        (
            HandCost::new(vec![0.3], [0.0, 0.0], 1.0, 0.0, 1e-4, 0.0, 2),
            "dt",
        ),
    ] {
        let e = cost.unwrap_err().to_string();
        assert!(e.starts_with(what), "{what}: {e}");
    }
    // the reach's cost is the one HandCost::new gives, with the same values
    let model = load(models_dir().join("paper_arm.json")).unwrap();
    let setup = ChainReach {
        terminal_velocity_weight: 0.3,
        ..ChainReach::new(model, vec![0.2, 0.5], Target::Hand([0.1, 0.4]))
    };
    let problem = setup.problem().unwrap();
    let ReachCost::Hand(cost) = &problem.cost else {
        panic!("a hand cost")
    };
    assert_eq!(cost.lengths(), &[0.30, 0.33]);
    assert_eq!(cost.target(), [0.1, 0.4]);
    assert_eq!(
        (
            cost.hand_weight(),
            cost.terminal_velocity_weight(),
            cost.r(),
            cost.dt()
        ),
        (100.0, 0.3, 1e-4, 0.01)
    );
    assert_eq!(cost.state_dim(), 10);
    let rebuilt = ok(vec![0.30, 0.33], 10).unwrap();
    let x: Vec<f64> = (0..10).map(|i| 0.1 * i as f64).collect();
    assert_eq!(cost.terminal(&x).unwrap(), rebuilt.terminal(&x).unwrap());
}
