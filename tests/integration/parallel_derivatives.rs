//! The linearisation's batch of Jacobians (`Dynamics::jacobians_along`):
//! `Parallel` gives bit-identical solves on 1 and 2 threads, the
//! discretizers' batch equals their knot-by-knot Jacobians, and the
//! evaluation counts stay per knot.

use biomech_models::problems::{MuscleArmReach, PendulumSwingUp};
use ilqr::bench_problems::parallel;
use ilqr::core::{
    solve, Dynamics, Integrator, ModelError, ModelResult, Options, Parallel, Solution,
};

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

fn assert_bit_identical(a: &Solution, b: &Solution) {
    assert_eq!(a.status, b.status);
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.cost.to_bits(), b.cost.to_bits());
    assert_eq!(a.states, b.states);
    assert_eq!(a.controls, b.controls);
    assert_eq!(a.gains, b.gains);
    assert_eq!(a.cost_history, b.cost_history);
    assert_eq!(a.evaluations, b.evaluations);
}

#[test]
fn parallel_muscle_arm_solves_are_bit_identical_to_sequential() {
    let reach = MuscleArmReach::default();
    let problem = reach.problem().unwrap();
    let u0 = reach.initial_controls();
    let opts = Options::default();
    let reference = solve(&problem, Some(&u0), &opts).unwrap();
    assert!(reference.status.is_converged());
    // min_knots 1 splits every batch, DEFAULT_MIN_KNOTS as a user gets it
    for min_knots in [1, 7, Parallel::<()>::DEFAULT_MIN_KNOTS] {
        let par = parallel(&problem, min_knots);
        for threads in [1, 2, 3] {
            let s = pool(threads)
                .install(|| solve(&par, Some(&u0), &opts))
                .unwrap();
            assert_bit_identical(&reference, &s);
        }
    }
}

#[test]
fn every_method_counts_jacobians_per_knot_through_the_batch() {
    // the pendulum, N = 200: a solve's Jacobian count is a multiple of N
    // plus the knot-by-knot calls of the ODE method
    let swing = PendulumSwingUp::default();
    let problem = swing.problem().unwrap();
    let opts = Options {
        max_iter: 5,
        ..Options::default()
    };
    let s = solve(&problem, None, &opts).unwrap();
    assert!(s.evaluations.jacobians > 0);
    assert_eq!(s.evaluations.jacobians % problem.horizon, 0);
    let par = pool(2).install(|| solve(&parallel(&problem, 1), None, &opts).unwrap());
    assert_bit_identical(&s, &par);
}

#[test]
fn the_discretizers_batch_equals_their_knot_by_knot_jacobians() {
    let reach = MuscleArmReach::default();
    let model = reach.model().unwrap();
    let (n, m, knots) = (10, 6, 13);
    let xs: Vec<f64> = (0..knots * n)
        .map(|i| reach.x0[i % n] + 0.01 * (i as f64).sin())
        .collect();
    let us: Vec<f64> = (0..knots * m)
        .map(|i| 0.3 + 0.2 * (i as f64).cos())
        .collect();
    for integrator in Integrator::ALL {
        let f = integrator.discretize(&model, 0.01, 2).unwrap();
        let (mut a, mut b) = (vec![0.0; knots * n * n], vec![0.0; knots * n * m]);
        f.jacobians_along(3, &xs, &us, &mut a, &mut b).unwrap();
        for k in 0..knots {
            let (mut ak, mut bk) = (vec![0.0; n * n], vec![0.0; n * m]);
            f.jacobians(
                &xs[k * n..(k + 1) * n],
                &us[k * m..(k + 1) * m],
                3 + k,
                &mut ak,
                &mut bk,
            )
            .unwrap();
            assert_eq!(ak, a[k * n * n..(k + 1) * n * n], "{integrator} A[{k}]");
            assert_eq!(bk, b[k * n * m..(k + 1) * n * m], "{integrator} B[{k}]");
        }
    }
}

/// x[k+1] = x[k] + u[k], whose Jacobians fail at the knots in `bad`,
/// naming the knot.
struct FailsAt {
    bad: &'static [usize],
}

impl Dynamics for FailsAt {
    fn state_dim(&self) -> usize {
        1
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn step(&self, x: &[f64], u: &[f64], _k: usize, next: &mut [f64]) -> ModelResult<()> {
        next[0] = x[0] + u[0];
        Ok(())
    }
    fn jacobians(
        &self,
        _x: &[f64],
        _u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        if self.bad.contains(&k) {
            return Err(ModelError::msg(format!("knot {k}")));
        }
        a[0] = 1.0;
        b[0] = k as f64;
        Ok(())
    }
}

#[test]
fn parallel_batches_report_the_lowest_failing_block_and_check_lengths() {
    let (xs, us) = (vec![0.0; 64], vec![0.0; 64]);
    let (mut a, mut b) = (vec![0.0; 64], vec![0.0; 64]);
    pool(2).install(|| {
        let ok = Parallel::new(FailsAt { bad: &[] }).with_min_knots(4);
        ok.jacobians_along(10, &xs, &us, &mut a, &mut b).unwrap();
        // knot indices continue across the blocks
        assert!(b.iter().enumerate().all(|(k, &v)| v == (10 + k) as f64));
        let bad = Parallel::new(FailsAt { bad: &[70, 12] }).with_min_knots(4);
        let e = bad
            .jacobians_along(10, &xs, &us, &mut a, &mut b)
            .unwrap_err();
        assert_eq!(e.to_string(), "knot 12");
        let e = bad
            .jacobians_along(0, &xs[..3], &us, &mut a, &mut b)
            .unwrap_err();
        assert!(e.to_string().contains("inconsistent lengths"), "{e}");
    });
    let e = FailsAt { bad: &[] }
        .jacobians_along(0, &xs, &us[..5], &mut a, &mut b)
        .unwrap_err();
    assert!(e.to_string().contains("inconsistent lengths"), "{e}");
}

#[test]
fn parallel_is_send_and_sync_when_its_dynamics_are() {
    fn check<T: Send + Sync>() {}
    check::<Parallel<ilqr::core::Discretized<biomech_models::MuscleArm>>>();
}
