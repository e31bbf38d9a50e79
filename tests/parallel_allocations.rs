//! `Parallel` keeps the iteration loop free of heap allocation: a global
//! allocator counting on every thread (rayon's workers too) sees the same
//! count after every iteration from the second on, once each worker has
//! made its per-thread scratch.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use biomech_models::problems::MuscleArmReach;
use ilqr::core::{
    Dynamics, IterationRecord, ObserverAction, Options, Parallel, Problem, QuadraticCost, Solver,
};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The allocations made during each iteration of a muscle-arm solve.
fn per_iteration<D: Dynamics>(problem: &Problem<D, &QuadraticCost>, u0: &[f64]) -> Vec<usize> {
    let mut solver = Solver::new(problem).unwrap();
    let mut seen = Vec::with_capacity(1000);
    let options = Options {
        max_iter: 30,
        ..Options::default()
    };
    solver
        .solve_with_observer(Some(u0), &options, &mut |_: &IterationRecord| {
            seen.push(ALLOCS.load(Ordering::SeqCst));
            ObserverAction::Continue
        })
        .unwrap();
    seen.windows(2).map(|w| w[1] - w[0]).collect()
}

#[test]
fn parallel_linearisation_allocates_nothing_per_iteration() {
    let reach = MuscleArmReach::default();
    let problem = reach.problem().unwrap();
    let u0 = reach.initial_controls();
    let (n, m) = (problem.state_dim(), problem.control_dim());
    let sequential = Problem {
        dynamics: &problem.dynamics,
        cost: &problem.cost,
        x0: problem.x0.clone(),
        horizon: problem.horizon,
        bounds: problem.bounds.clone(),
        noise: None,
    };
    let parallel = Problem {
        dynamics: Parallel::new(&problem.dynamics).with_min_knots(1),
        cost: &problem.cost,
        x0: problem.x0.clone(),
        horizon: problem.horizon,
        bounds: problem.bounds.clone(),
        noise: None,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    // each worker's per-thread scratch (of the discretizer and the model)
    // is made on its first Jacobian: make it on every thread up front
    pool.broadcast(|_| {
        let (mut a, mut b) = (vec![0.0; n * n], vec![0.0; n * m]);
        problem
            .dynamics
            .jacobians(&problem.x0, &u0[..m], 0, &mut a, &mut b)
            .unwrap();
    });
    let seq = per_iteration(&sequential, &u0);
    let par = pool.install(|| per_iteration(&parallel, &u0));
    assert!(par.len() > 3, "{par:?}");
    // the same allocations as the sequential path in every iteration (a
    // few, once, where ILQR first turns second-order: that path's scratch)
    assert_eq!(par, seq);
    assert!(par.iter().filter(|&&k| k > 0).count() <= 1, "{par:?}");
}
