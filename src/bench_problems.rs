//! Problems shared by the benches and the peer comparison
//! (`benches/peers/`), defined once so that every solver solves the same one.

use crate::core::{Cost, Dynamics, Error, LinearDynamics, Parallel, Problem, QuadraticCost};

/// The LQ sizes (n, m, N) of the scaling bench and the peer comparison.
pub const LQ_SIZES: [(usize, usize, usize); 7] = [
    (2, 1, 100),
    (4, 2, 100),
    (10, 6, 50),
    (10, 6, 100),
    (10, 6, 500),
    (20, 10, 100),
    (50, 20, 100),
];

/// Seed of the first random start of the convergence benchmark
/// (`table1 --convergence`) and of the muscle-arm peer comparison
/// (`examples/muscle_convergence.rs`): start `i` uses `CONVERGENCE_SEED + i`.
///
/// ```
/// use ilqr::bench_problems::CONVERGENCE_SEED;
/// use ilqr::models::MuscleArmReach;
/// let u0 = MuscleArmReach::default().random_initial_controls(CONVERGENCE_SEED);
/// assert!(u0.iter().all(|u| (0.0..=1.0).contains(u)));
/// ```
pub const CONVERGENCE_SEED: u64 = 20_261_213;

/// Seeded, reproducible values in [-1, 1): SplitMix64 from `seed`, the top
/// 53 bits of each output `z` mapped to `2 z / 2⁵³ − 1`
/// ([`random_controls`](biomech_models::problems::random_controls)).
///
/// ```
/// let v = ilqr::bench_problems::values(1, 3);
/// assert!(v.iter().all(|x| (-1.0..1.0).contains(x)));
/// ```
pub fn values(seed: u64, len: usize) -> Vec<f64> {
    biomech_models::problems::random_controls(len, -1.0, 1.0, seed)
}

/// A stable random LQ problem of size (n, m, N), the one the benches and
/// the peer comparison solve: `A = I + 0.1/√n · V₁` (row-major), `B = 0.1 ·
/// V₂`, `x0 = V₃`, where `Vₛ` are [`values`]`(s, ·)`; `Q = I`, `R = 0.1 I`,
/// `Q_f = 10 I`, target 0, running cost weighted by dt = 0.01.
///
/// ```
/// let p = ilqr::bench_problems::lq_problem(4, 2, 100).unwrap();
/// assert_eq!((p.state_dim(), p.control_dim(), p.horizon), (4, 2, 100));
/// ```
pub fn lq_problem(
    n: usize,
    m: usize,
    horizon: usize,
) -> Result<Problem<LinearDynamics, QuadraticCost>, Error> {
    let mut a = values(1, n * n);
    for (i, v) in a.iter_mut().enumerate() {
        *v *= 0.1 / (n as f64).sqrt();
        if i % (n + 1) == 0 {
            *v += 1.0;
        }
    }
    let b = values(2, n * m).iter().map(|v| 0.1 * v).collect();
    let dynamics = LinearDynamics::new(a, b, n, m)?;
    let cost = QuadraticCost::diagonal(
        &vec![1.0; n],
        &vec![0.1; m],
        &vec![10.0; n],
        &vec![0.0; n],
        0.01,
    )?;
    Problem::new(dynamics, cost, values(3, n), horizon)
}

/// The same problem with its dynamics behind [`Parallel`] (blocks of at
/// least `min_knots` knots), borrowing the original's dynamics and cost: how
/// the rayon bench and tests compare parallel with sequential solves.
///
/// ```
/// let p = ilqr::bench_problems::lq_problem(4, 2, 100).unwrap();
/// let par = ilqr::bench_problems::parallel(&p, 10);
/// assert_eq!(par.dynamics.min_knots(), 10);
/// assert_eq!((par.horizon, &par.x0), (p.horizon, &p.x0));
/// ```
pub fn parallel<D: Dynamics + Sync, C: Cost>(
    p: &Problem<D, C>,
    min_knots: usize,
) -> Problem<Parallel<&D>, &C> {
    Problem {
        dynamics: Parallel::new(&p.dynamics).with_min_knots(min_knots),
        cost: &p.cost,
        x0: p.x0.clone(),
        horizon: p.horizon,
        bounds: p.bounds.clone(),
        noise: p.noise.clone(),
    }
}
