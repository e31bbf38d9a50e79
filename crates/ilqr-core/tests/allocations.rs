#![allow(clippy::needless_range_loop)]
//! The iteration loop allocates nothing: a counting global allocator sees
//! the same count after every iteration from the second on, for each
//! method, with and without bounds, and with finite-difference derivatives;
//! and a solver's second solve allocates only the buffers of its result.

mod common;

use common::{Pendulum, Wobbly};
use ilqr_core::{
    Bounds, Euler, IterationRecord, Method, ObserverAction, Options, Problem, QuadraticCost, Rk4,
    SignalDependentNoise, Solver, WarmStart,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

/// Allocation counts seen by the observer after each iteration.
fn counts<D: ilqr_core::Dynamics, C: ilqr_core::Cost>(
    problem: &Problem<D, C>,
    method: Method,
) -> Vec<usize> {
    let options = Options {
        method,
        max_iter: 30,
        ..Options::default()
    };
    counts_with(problem, &options)
}

/// [`counts`] with given options.
fn counts_with<D: ilqr_core::Dynamics, C: ilqr_core::Cost>(
    problem: &Problem<D, C>,
    options: &Options,
) -> Vec<usize> {
    let mut solver = Solver::new(problem).unwrap();
    let mut seen = Vec::with_capacity(1000);
    let options = options.clone();
    solver
        .solve_with_observer(None, &options, &mut |_: &IterationRecord| {
            seen.push(allocations());
            ObserverAction::Continue
        })
        .unwrap();
    seen
}

#[test]
fn no_allocation_per_iteration_after_the_first() {
    let dt = 0.01;
    let pend_cost =
        QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt).unwrap();
    let pendulum = Problem::new(
        Euler::new(Pendulum, dt).unwrap(),
        pend_cost,
        vec![std::f64::consts::PI, 0.0],
        200,
    )
    .unwrap();
    let bounded = pendulum
        .clone()
        .with_bounds(Bounds::new(vec![-4.0], vec![4.0]).unwrap())
        .unwrap();
    let wob_cost =
        QuadraticCost::diagonal(&[0.1; 3], &[0.1, 0.1], &[1.0; 3], &[0.5, 0.0, 0.2], dt).unwrap();
    let wobbly = Problem::new(
        Rk4::new(Wobbly { exact: false }, dt).unwrap(),
        wob_cost,
        vec![0.1, 0.0, 0.0],
        50,
    )
    .unwrap()
    .with_bounds(Bounds::new(vec![-0.5, f64::NEG_INFINITY], vec![0.5, 1.0]).unwrap())
    .unwrap();
    for method in Method::ALL {
        for (name, seen) in [
            ("pendulum", counts(&pendulum, method)),
            ("bounded pendulum", counts(&bounded, method)),
            ("rk4 system, FD derivatives", counts(&wobbly, method)),
        ] {
            assert!(
                seen.len() >= 3,
                "{name} {method:?}: only {} iterations",
                seen.len()
            );
            assert!(
                seen[1..].iter().all(|&c| c == seen[1]),
                "{name} {method:?}: allocation counts {seen:?}"
            );
        }
    }
}

/// iLQG with noise (the problems above have none: it is ILQR there), its
/// linearised objective and its sampled one (whose draws are made once per
/// solve, before the first iteration), allocates nothing per iteration.
#[test]
fn noisy_ilqg_allocates_nothing_per_iteration() {
    let dt = 0.01;
    let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt).unwrap();
    let problem = Problem::new(
        Euler::new(Pendulum, dt).unwrap(),
        cost,
        vec![std::f64::consts::PI, 0.0],
        120,
    )
    .unwrap()
    .with_bounds(Bounds::new(vec![-5.0], vec![5.0]).unwrap())
    .unwrap()
    .with_noise(SignalDependentNoise::new(&[0.3], 2).unwrap())
    .unwrap();
    for noise_samples in [0, 20] {
        let options = Options {
            method: Method::Ilqg,
            max_iter: 30,
            noise_samples,
            ..Options::default()
        };
        let seen = counts_with(&problem, &options);
        assert!(seen.len() >= 3, "{noise_samples}: {seen:?}");
        assert!(
            seen[1..].windows(2).all(|w| w[0] == w[1]),
            "noise_samples {noise_samples}: allocation counts {seen:?}"
        );
    }
}

/// The buffers of a [`ilqr_core::Solution`]: states, controls, gains,
/// feedforward, cost history, deterministic cost history and trace.
const RESULT_BUFFERS: usize = 7;

#[test]
fn a_second_solve_allocates_only_its_result() {
    let dt = 0.01;
    let cost =
        QuadraticCost::diagonal(&[0.1; 3], &[0.1, 0.1], &[1.0; 3], &[0.5, 0.0, 0.2], dt).unwrap();
    let problem = Problem::new(
        Rk4::new(Wobbly { exact: false }, dt).unwrap(),
        cost,
        vec![0.1, 0.0, 0.0],
        40,
    )
    .unwrap()
    .with_bounds(Bounds::new(vec![-0.5, f64::NEG_INFINITY], vec![0.5, 1.0]).unwrap())
    .unwrap();
    let mut solver = Solver::new(&problem).unwrap();
    for method in Method::ALL {
        let options = Options {
            method,
            max_iter: 20,
            ..Options::default()
        };
        let first = solver.solve(None, &options).unwrap();
        let before = allocations();
        let again = solver.solve(None, &options).unwrap();
        let used = allocations() - before;
        assert_eq!(used, RESULT_BUFFERS, "{method}: {used} allocations");
        assert_eq!(again.controls, first.controls, "{method}");
        // a warm start from the solution, keeping gains and μ, too
        let warm = WarmStart {
            gains: true,
            regularization: true,
        };
        let before = allocations();
        solver
            .solve_from(&first.states, &first.controls, warm, &options)
            .unwrap();
        let used = allocations() - before;
        assert_eq!(used, RESULT_BUFFERS, "{method} warm: {used} allocations");
    }
}

/// `x' = A x + B u + 0.05 sin(x)` with `n = 40` states and `m = 16`
/// controls: large enough that the backward pass hands its products and its
/// Cholesky solves to faer's blocked kernels, nonlinear enough that ILQR
/// iterates.
struct WideSine {
    a: Vec<f64>,
    b: Vec<f64>,
}

impl WideSine {
    const N: usize = 40;
    const M: usize = 16;
    fn new() -> Self {
        let (n, m) = (Self::N, Self::M);
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            a[i * n + i] = 0.98;
            a[i * n + (i + 1) % n] = 0.05;
        }
        let b = (0..n * m)
            .map(|k| 0.1 * (((k * 7919) % 23) as f64 / 11.0 - 1.0))
            .collect();
        Self { a, b }
    }
}

impl ilqr_core::Dynamics for WideSine {
    fn state_dim(&self) -> usize {
        Self::N
    }
    fn control_dim(&self) -> usize {
        Self::M
    }
    fn step(
        &self,
        x: &[f64],
        u: &[f64],
        _k: usize,
        next: &mut [f64],
    ) -> ilqr_core::ModelResult<()> {
        let (n, m) = (Self::N, Self::M);
        for i in 0..n {
            let ax: f64 = (0..n).map(|j| self.a[i * n + j] * x[j]).sum();
            let bu: f64 = (0..m).map(|j| self.b[i * m + j] * u[j]).sum();
            next[i] = ax + bu + 0.05 * x[i].sin();
        }
        Ok(())
    }
}

#[test]
fn no_allocation_per_iteration_at_sizes_that_use_faers_blocked_kernels() {
    let (n, m) = (WideSine::N, WideSine::M);
    let cost = QuadraticCost::diagonal(
        &vec![1.0; n],
        &vec![0.01; m],
        &vec![10.0; n],
        &vec![0.0; n],
        0.01,
    )
    .unwrap();
    let x0 = (0..n).map(|i| 2.0 * (i as f64 / n as f64) - 1.0).collect();
    let problem = Problem::new(WideSine::new(), cost, x0, 20).unwrap();
    for method in [Method::Ilqr, Method::IlqrPaper] {
        let seen = counts(&problem, method);
        assert!(
            seen.len() >= 3,
            "{method:?}: only {} iterations",
            seen.len()
        );
        assert!(
            seen[1..].iter().all(|&c| c == seen[1]),
            "{method:?}: allocation counts {seen:?}"
        );
    }
}

/// A receding-horizon controller allocates nothing per step after the
/// first: not in the shift, the window change (shrinking), the re-solve,
/// the feedback law between re-solves, nor the returned control — also
/// with finite-difference derivatives, whose scratch buffers the first
/// step sizes (else the switch to second-order terms would grow them).
#[test]
fn mpc_steps_after_the_first_allocate_nothing() {
    for exact in [true, false] {
        mpc_allocations(exact);
    }
}

fn mpc_allocations(exact: bool) {
    use ilqr_core::mpc::{Fill, Horizon, Mpc, MpcOptions};
    use ilqr_core::Dynamics;
    let dt = 0.01;
    let cost =
        QuadraticCost::diagonal(&[0.1; 3], &[0.1, 0.1], &[1.0; 3], &[0.5, 0.0, 0.2], dt).unwrap();
    let problem = Problem::new(
        Rk4::new(Wobbly { exact }, dt).unwrap(),
        cost,
        vec![0.1, 0.0, 0.0],
        40,
    )
    .unwrap()
    .with_bounds(Bounds::new(vec![-0.5, f64::NEG_INFINITY], vec![0.5, 1.0]).unwrap())
    .unwrap();
    let fill = Fill::Policy(std::sync::Arc::new(
        |x: &[f64], _t: usize, u: &mut [f64]| {
            u[0] = -x[0];
            u[1] = 0.0;
            Ok(())
        },
    ));
    for method in [Method::Ilqr, Method::Ddp] {
        for horizon in [Horizon::Shrinking, Horizon::Receding] {
            for (resolve_every, max_iter, fill) in [
                (1, 1, Fill::RepeatLast),
                (3, 3, Fill::Zero),
                (1, 2, fill.clone()),
            ] {
                let options = MpcOptions {
                    solver: Options {
                        method,
                        max_iter,
                        ..Options::default()
                    },
                    initial: Options {
                        method,
                        ..Options::default()
                    },
                    horizon,
                    resolve_every,
                    fill,
                    ..MpcOptions::default()
                };
                let mut mpc = Mpc::new(&problem, options).unwrap();
                let mut x = problem.x0.clone();
                let mut next = vec![0.0; 3];
                let mut u = [0.0; 2];
                let mut counts = Vec::with_capacity(64);
                for t in 0..40 {
                    u.copy_from_slice(mpc.step(&x, t).unwrap());
                    counts.push(allocations());
                    problem.dynamics.step(&x, &u, t, &mut next).unwrap();
                    next[1] += if t % 10 == 5 { 0.2 } else { 0.0 };
                    x.copy_from_slice(&next);
                }
                let name = format!(
                    "{method} {horizon:?} every {resolve_every} max_iter {max_iter} exact {exact}"
                );
                assert!(
                    counts.iter().all(|&c| c == counts[0]),
                    "{name}: allocation counts {counts:?}"
                );
                assert!(mpc.last_step().resolved || resolve_every > 1, "{name}");
            }
        }
    }
}

/// A tracking cost's values, derivatives and in-place shift allocate
/// nothing.
#[test]
fn a_tracking_cost_evaluates_and_shifts_without_allocating() {
    use ilqr_core::{Cost, Hessians};
    let q = vec![2.0, 0.5, 0.5, 1.0];
    let mut cost = QuadraticCost::new(q.clone(), vec![0.3], q, vec![0.0; 2], 0.01)
        .unwrap()
        .with_reference((0..22).map(f64::from).collect(), vec![0.5; 10])
        .unwrap();
    let (x, u) = ([0.3, -0.7], [0.2]);
    let (mut lx, mut lu) = ([0.0; 2], [0.0; 1]);
    let (mut xx, mut ux, mut uu) = ([0.0; 4], [0.0; 2], [0.0; 1]);
    let (mut vx, mut vxx) = ([0.0; 2], [0.0; 4]);
    let before = allocations();
    let mut total = 0.0;
    for k in 0..15 {
        total += cost.running(&x, &u, k).unwrap();
        let hess = Hessians {
            xx: &mut xx,
            ux: &mut ux,
            uu: &mut uu,
        };
        cost.running_derivatives(&x, &u, k, &mut lx, &mut lu, hess)
            .unwrap();
    }
    total += cost.terminal(&x).unwrap();
    cost.terminal_derivatives(&x, &mut vx, &mut vxx).unwrap();
    cost.shift_reference(3);
    if let Some((x_ref, _)) = cost.reference_mut() {
        x_ref[21] = 1.0;
    }
    assert_eq!(allocations(), before);
    assert!(total > 0.0);
}

#[test]
fn lq_solves_into_sized_buffers_allocate_nothing() {
    use ilqr_core::lq::{self, ControlBox, Lq, Policy, ValueFunction, Workspace};
    // a double integrator with every term, bounded, at the dynamic and the
    // fixed-size sizes
    for (n, m) in [(2, 1), (3, 2)] {
        let big_n = 20;
        let mut a = vec![0.0; big_n * n * n];
        for k in 0..big_n {
            for i in 0..n {
                a[k * n * n + i * n + i] = 1.0;
                if i + 1 < n {
                    a[k * n * n + i * n + i + 1] = 0.1;
                }
            }
        }
        let b = vec![0.1; big_n * n * m];
        let c = vec![0.01; big_n * n];
        let mut lxx = vec![0.0; (big_n + 1) * n * n];
        let mut luu = vec![0.0; big_n * m * m];
        for k in 0..=big_n {
            for i in 0..n {
                lxx[k * n * n + i * n + i] = 1.0;
            }
        }
        for k in 0..big_n {
            for i in 0..m {
                luu[k * m * m + i * m + i] = 0.1;
            }
        }
        let lux = vec![0.0; big_n * m * n];
        let lx = vec![0.5; (big_n + 1) * n];
        let lu = vec![0.1; big_n * m];
        let offset = vec![0.0; big_n * m];
        let (lo, hi) = (vec![-0.2; m], vec![0.2; m]);
        let bx = ControlBox {
            lower: &lo,
            upper: &hi,
            offset: Some(&offset),
        };
        let plain = Lq::new(n, m, big_n, &a, &b, &lxx, &luu)
            .with_cross(&lux)
            .with_linear(Some(&lx), Some(&lu));
        let full = plain.with_affine(&c).with_bounds(bx);
        let mut ws = Workspace::new(n, m);
        let mut policy = Policy::new(n, m, big_n);
        let mut value = ValueFunction::new(n, big_n);
        let (mut dx, mut du) = (vec![0.0; (big_n + 1) * n], vec![0.0; big_n * m]);
        let dx0 = vec![1.0; n];
        for problem in [plain, full] {
            let before = allocations();
            lq::backward_pass(&problem, 0.0, &mut ws, &mut policy, &mut value).unwrap();
            lq::rollout(&problem, &policy, 1.0, &dx0, &mut dx, &mut du).unwrap();
            assert_eq!(allocations(), before, "(n, m) = ({n}, {m})");
        }
    }
}
