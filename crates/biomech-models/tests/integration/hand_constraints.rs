//! Constraints on the hand (`biomech_models::hand`): exact Jacobians against
//! central differences, named errors, and the augmented Lagrangian keeping
//! the arms' hands at a point, under a ceiling and around an obstacle to
//! 1e-8.

use std::sync::Arc;

use biomech_models::hand::{HandConstraint, HandRegion};
use biomech_models::{MuscleArmReach, TorqueArmReach};
use ilqr_core::constrained::{self, finite_differences, AlOptions, Constraint, Knots};
use ilqr_core::Options;

fn regions() -> Vec<HandRegion> {
    vec![
        HandRegion::At([0.1, 0.4]),
        HandRegion::HalfPlane {
            normal: [0.3, -2.0],
            offset: -0.2,
        },
        HandRegion::Outside {
            center: [0.2, 0.3],
            radius: 0.1,
        },
        HandRegion::Inside {
            center: [-0.1, 0.2],
            radius: 0.5,
        },
    ]
}

/// The hand of `lengths` at joint angles `theta`.
fn hand(lengths: &[f64], theta: &[f64]) -> [f64; 2] {
    let (mut phi, mut p) = (0.0, [0.0, 0.0]);
    for (l, t) in lengths.iter().zip(theta) {
        phi += t;
        p[0] += l * phi.cos();
        p[1] += l * phi.sin();
    }
    p
}

#[test]
fn the_jacobians_are_exact() {
    let mut rng = 7u64;
    let mut uniform = |lo: f64, hi: f64| {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((rng >> 11) as f64 / (1u64 << 53) as f64)
    };
    for lengths in [vec![0.33], vec![0.3, 0.33], vec![0.3, 0.27, 0.18]] {
        let k = lengths.len();
        let n = 2 * k + 3; // activations after θ, θ̇
        for region in regions() {
            let c = HandConstraint::new(lengths.clone(), region, Knots::Path, n).unwrap();
            for _ in 0..20 {
                let x: Vec<f64> = (0..n).map(|_| uniform(-2.0, 2.0)).collect();
                let u = [uniform(0.0, 1.0), uniform(0.0, 1.0)];
                let d = c.dim();
                let (mut cx, mut cu) = (vec![0.0; d * n], vec![0.0; d * 2]);
                let (mut fx, mut fu) = (vec![0.0; d * n], vec![0.0; d * 2]);
                c.jacobians(&x, &u, 0, &mut cx, &mut cu).unwrap();
                finite_differences(&c, &x, &u, 0, &mut fx, &mut fu).unwrap();
                for (a, b) in cx.iter().zip(&fx) {
                    assert!((a - b).abs() <= 1e-8, "{region:?} {a} {b}");
                }
                assert!(cu.iter().all(|v| *v == 0.0));
                // only the angles move the hand
                for row in 0..d {
                    assert!(cx[row * n + k..(row + 1) * n].iter().all(|v| *v == 0.0));
                }
            }
        }
    }
}

#[test]
fn bad_regions_and_chains_are_named_errors() {
    let err = |region, lengths: Vec<f64>, n| {
        HandConstraint::new(lengths, region, Knots::Terminal, n)
            .unwrap_err()
            .to_string()
    };
    let plane = |normal| HandRegion::HalfPlane {
        normal,
        offset: 0.0,
    };
    assert!(err(plane([0.0, 0.0]), vec![0.3], 2).starts_with("normal: must be non-zero"));
    assert!(err(plane([f64::NAN, 1.0]), vec![0.3], 2).starts_with("normal: must be finite"));
    let circle = |radius| HandRegion::Outside {
        center: [0.0, 0.0],
        radius,
    };
    assert!(err(circle(0.0), vec![0.3], 2).starts_with("radius"));
    assert!(err(HandRegion::At([f64::INFINITY, 0.0]), vec![0.3], 2).starts_with("target"));
    assert!(err(HandRegion::At([0.0, 0.0]), vec![0.3, 0.3], 3).starts_with("state_dim"));
    assert!(err(HandRegion::At([0.0, 0.0]), vec![0.3, -0.1], 4).starts_with("lengths"));
    // a state of the wrong length at evaluation
    let c = HandConstraint::new(vec![0.3], HandRegion::At([0.0, 0.0]), Knots::Terminal, 2).unwrap();
    assert!(c.value(&[0.0; 3], &[], 0, &mut [0.0; 2]).is_err());
}

#[test]
fn the_muscle_arm_ends_with_its_hand_exactly_on_a_point() {
    // the paper's reach, its hand held to the hand of θ = (0.8, 1.7) at the end
    let setup = MuscleArmReach::default();
    let problem = setup.problem().unwrap();
    let lengths = setup.arm.length.to_vec();
    let goal = hand(&lengths, &[0.8, 1.7]);
    let at: Arc<dyn Constraint> = Arc::new(
        HandConstraint::new(lengths.clone(), HandRegion::At(goal), Knots::Terminal, 10).unwrap(),
    );
    let sol = constrained::solve(
        &problem,
        &[at],
        Some(&setup.initial_controls()),
        &Options::default(),
        &AlOptions::default(),
    )
    .unwrap();
    assert!(
        sol.solution.status.is_converged(),
        "{:?}",
        sol.solution.status
    );
    assert!(sol.violation <= 1e-8, "violation {:e}", sol.violation);
    let p = hand(&lengths, &sol.solution.final_state()[..2]);
    assert!(
        (p[0] - goal[0]).abs() <= 1e-8 && (p[1] - goal[1]).abs() <= 1e-8,
        "{p:?}"
    );
}

#[test]
fn the_torque_arms_hand_stays_under_a_ceiling_and_outside_an_obstacle() {
    let setup = TorqueArmReach::default();
    let problem = setup.problem().unwrap();
    let lengths = setup.arm.length.to_vec();
    let (options, al) = (Options::default(), AlOptions::default());
    let free = ilqr_core::solve(&problem, Some(&setup.initial_controls()), &options).unwrap();
    let path: Vec<[f64; 2]> = (0..=setup.horizon)
        .map(|k| hand(&lengths, &free.x(k)[..2]))
        .collect();
    let top = path.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
    // y <= top - 0.02 on the path: the free movement breaks it
    let ceiling = top - 0.02;
    let under: Arc<dyn Constraint> = Arc::new(
        HandConstraint::new(
            lengths.clone(),
            HandRegion::HalfPlane {
                normal: [0.0, 2.0],
                offset: 2.0 * ceiling,
            },
            Knots::Path,
            4,
        )
        .unwrap(),
    );
    // an obstacle of radius 2 cm on the free path's midpoint
    let center = path[setup.horizon / 2];
    let around: Arc<dyn Constraint> = Arc::new(
        HandConstraint::new(
            lengths.clone(),
            HandRegion::Outside {
                center,
                radius: 0.02,
            },
            Knots::Path,
            4,
        )
        .unwrap(),
    );
    for constraint in [under, around] {
        let sol = constrained::solve(
            &problem,
            std::slice::from_ref(&constraint),
            Some(&setup.initial_controls()),
            &options,
            &al,
        )
        .unwrap();
        let name = constraint.name();
        assert!(
            sol.solution.status.is_converged(),
            "{name}: {:?}",
            sol.solution.status
        );
        assert!(
            sol.violation <= 1e-8,
            "{name}: violation {:e}",
            sol.violation
        );
        let mut g = [0.0];
        for k in 0..setup.horizon {
            constraint
                .value(sol.solution.x(k), sol.solution.u(k), k, &mut g)
                .unwrap();
            assert!(g[0] <= 1e-8, "{name} at knot {k}: {}", g[0]);
        }
        assert!(
            sol.solution.cost > free.cost,
            "{name}: the constraint was active"
        );
    }
}
