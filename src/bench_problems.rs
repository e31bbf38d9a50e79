//! Problems shared by the benches and the peer comparison
//! (`benches/peers/`), defined once so that every solver solves the same one.

use crate::core::{
    Cost, Dynamics, Error, LinearDynamics, ModelResult, Parallel, Problem, QuadraticCost,
};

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

/// A seeded generator (SplitMix64) of the convergence suite's random cases.
///
/// ```
/// let mut rng = ilqr::bench_problems::Rng(1);
/// assert!((0.0..1.0).contains(&rng.next()));
/// ```
pub struct Rng(pub u64);
impl Rng {
    /// Uniform in [0, 1).
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.next().max(1e-300), self.next());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
    /// `len` values uniform in [lo, hi).
    pub fn vec(&mut self, len: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..len).map(|_| self.uniform(lo, hi)).collect()
    }
}

/// `x[k+1] = A x + B tanh(C x + D u)`: the convergence suite's random smooth
/// systems ([`smooth_case`]).
pub struct Smooth {
    n: usize,
    m: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
}

impl Smooth {
    /// `A` (n × n), `B` (n × m), `C` (m × n) and `D` (m × m), row-major:
    /// for a peer to build the same system (`benches/peers/convergence.py`).
    pub fn matrices(&self) -> [&[f64]; 4] {
        [&self.a, &self.b, &self.c, &self.d]
    }
}

impl Dynamics for Smooth {
    fn state_dim(&self) -> usize {
        self.n
    }
    fn control_dim(&self) -> usize {
        self.m
    }
    fn step(&self, x: &[f64], u: &[f64], _k: usize, out: &mut [f64]) -> ModelResult<()> {
        let (n, m) = (self.n, self.m);
        let dot = |row: &[f64], v: &[f64]| row.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
        for (o, a) in out.iter_mut().zip(self.a.chunks_exact(n)) {
            *o = dot(a, x);
        }
        for r in 0..m {
            let s = dot(&self.c[r * n..(r + 1) * n], x) + dot(&self.d[r * m..(r + 1) * m], u);
            let t = s.tanh();
            for (o, b) in out.iter_mut().zip(self.b.chunks_exact(m)) {
                *o += b[r] * t;
            }
        }
        Ok(())
    }
}

/// Random smooth system `seed` of the convergence suite
/// (`examples/convergence.rs`) and its test: n = 2–4, m = 1–2, N = 10–40,
/// `A` a random orthogonal matrix times a radius in 0.8–1.25 (some
/// open-loop unstable), a diagonal quadratic cost to a random target, zero
/// initial controls.
///
/// ```
/// let (p, u0) = ilqr::bench_problems::smooth_case(0);
/// assert_eq!(u0.len(), p.horizon * p.control_dim());
/// ```
pub fn smooth_case(seed: u64) -> (Problem<Smooth, QuadraticCost>, Vec<f64>) {
    let mut rng = Rng(seed);
    let n = 2 + (rng.next() * 3.0) as usize;
    let m = 1 + (rng.next() * 2.0) as usize;
    let horizon = 10 + (rng.next() * 31.0) as usize;
    let radius = rng.uniform(0.8, 1.25);
    // A: a scaled random orthogonal-ish matrix (rotation by Gram-Schmidt)
    let mut a = vec![0.0; n * n];
    for v in a.iter_mut() {
        *v = rng.normal();
    }
    for i in 0..n {
        for j in 0..i {
            let dot: f64 = (0..n).map(|k| a[i * n + k] * a[j * n + k]).sum();
            for k in 0..n {
                a[i * n + k] -= dot * a[j * n + k];
            }
        }
        let norm: f64 = (0..n).map(|k| a[i * n + k].powi(2)).sum::<f64>().sqrt();
        for k in 0..n {
            a[i * n + k] *= radius / norm;
        }
    }
    let sys = Smooth {
        n,
        m,
        a,
        b: rng.vec(n * m, -1.0, 1.0),
        c: rng.vec(m * n, -1.0, 1.0),
        d: rng.vec(m * m, 0.5, 1.5),
    };
    let cost = QuadraticCost::diagonal(
        &rng.vec(n, 0.0, 1.0),
        &rng.vec(m, 0.01, 0.1),
        &rng.vec(n, 1.0, 10.0),
        &rng.vec(n, -1.0, 1.0),
        1.0,
    )
    .expect("cost");
    let x0 = rng.vec(n, -1.0, 1.0);
    (
        Problem::new(sys, cost, x0, horizon).expect("problem"),
        vec![0.0; horizon * m],
    )
}
