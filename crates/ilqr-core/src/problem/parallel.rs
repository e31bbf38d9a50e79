//! Linearisation on several threads: [`Parallel`] splits the knots of
//! [`Dynamics::jacobians_along`] over the threads of the current rayon pool.

use crate::error::ModelResult;
use crate::problem::dynamics::{check_along, Dynamics, Hessians};

/// Dynamics whose Jacobians along the trajectory
/// ([`Dynamics::jacobians_along`]) are computed on several threads, the
/// knots split into contiguous blocks of at least
/// [`min_knots`](Parallel::min_knots) each; everything else is the inner
/// dynamics' own.
///
/// The knots are independent, so the result is bit-identical to the
/// sequential one, and an error is the one of the lowest failing block.
/// The work runs on the current rayon thread pool: the global one (as many
/// threads as cores, or `RAYON_NUM_THREADS`), or the pool of an enclosing
/// `rayon::ThreadPool::install`.
///
/// Whether it pays depends on the cost of one knot's Jacobians and on
/// free cores: splitting costs microseconds per linearisation, so it is
/// off unless asked for, and fewer than `2 · min_knots` knots stay on the
/// calling thread. The default
/// [`DEFAULT_MIN_KNOTS`](Parallel::DEFAULT_MIN_KNOTS) was measured on a
/// 2-core machine (the `parallel_derivatives` bench), where it did not pay
/// for whole solves; see its doc for the numbers.
///
/// ```
/// use ilqr_core::{ContinuousDynamics, Dynamics, Euler, ModelResult, Parallel};
/// struct Decay;
/// impl ContinuousDynamics for Decay {
///     fn state_dim(&self) -> usize { 1 }
///     fn control_dim(&self) -> usize { 1 }
///     fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
///         xd[0] = -x[0] * x[0] + u[0];
///         Ok(())
///     }
/// }
/// let seq = Euler::new(Decay, 0.1)?;
/// let par = Parallel::new(Euler::new(Decay, 0.1)?).with_min_knots(2);
/// let xs: Vec<f64> = (0..100).map(|k| k as f64 / 10.0).collect();
/// let us = vec![0.5; 100];
/// let (mut a1, mut b1) = (vec![0.0; 100], vec![0.0; 100]);
/// let (mut a2, mut b2) = (vec![0.0; 100], vec![0.0; 100]);
/// seq.jacobians_along(0, &xs, &us, &mut a1, &mut b1).unwrap();
/// par.jacobians_along(0, &xs, &us, &mut a2, &mut b2).unwrap();
/// assert_eq!((a1, b1), (a2, b2));
/// # Ok::<(), ilqr_core::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Parallel<D> {
    inner: D,
    min_knots: usize,
}

impl<D> Parallel<D> {
    /// The default smallest block of knots a thread gets: problems of
    /// fewer than twice as many knots are linearised on one thread.
    ///
    /// Measured with `benches/parallel_derivatives.rs` on a 2-core machine
    /// shared with other jobs (load 3–4, so never two free cores), two runs:
    /// the muscle arm's linearisation (n = 10, m = 6, about 1.8 µs a knot)
    /// on 2 threads took 72 and 88 µs against 91 and 93 µs sequential at
    /// N = 50 (blocks of 25), and was no faster at N = 32 (52 and 59 against
    /// 49 and 51 µs) or below. So a block should hold some 40 µs of work;
    /// for cheaper knots raise it. The LQ problems (Jacobians that are
    /// copies) gained nothing at (10, 6, 500) in the second run and lost at
    /// (50, 20, 100). Whole muscle-arm solves were not faster on 2 threads
    /// (29 and 31 against 23 and 30 ms): the linearisation is a small part
    /// of an iteration, and an idle rayon worker spinning for work competes
    /// with the rest of the iteration on a busy machine.
    pub const DEFAULT_MIN_KNOTS: usize = 25;

    /// `inner` with its Jacobians split over threads, blocks of at least
    /// [`DEFAULT_MIN_KNOTS`](Parallel::DEFAULT_MIN_KNOTS) knots.
    pub fn new(inner: D) -> Self {
        Self {
            inner,
            min_knots: Self::DEFAULT_MIN_KNOTS,
        }
    }

    /// The same with blocks of at least `min_knots` knots (0 counts as 1):
    /// larger for cheap models, smaller for expensive ones.
    ///
    /// ```
    /// use ilqr_core::{LinearDynamics, Parallel};
    /// let sys = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1).unwrap();
    /// assert_eq!(Parallel::new(sys).with_min_knots(0).min_knots(), 1);
    /// ```
    pub fn with_min_knots(mut self, min_knots: usize) -> Self {
        self.min_knots = min_knots.max(1);
        self
    }

    /// The smallest block of knots a thread gets.
    pub fn min_knots(&self) -> usize {
        self.min_knots
    }

    /// The inner dynamics.
    pub fn inner(&self) -> &D {
        &self.inner
    }

    /// Gives the inner dynamics back.
    pub fn into_inner(self) -> D {
        self.inner
    }
}

impl<D: Dynamics + Sync> Parallel<D> {
    /// Knots `first..` of the batch on up to `tasks` threads: halves run by
    /// `rayon::join` (no heap allocation) until a block is shorter than
    /// `2 · min_knots` or one task is left. The left half's error wins.
    #[allow(clippy::too_many_arguments)]
    fn split(
        &self,
        (n, m): (usize, usize),
        tasks: usize,
        first: usize,
        xs: &[f64],
        us: &[f64],
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        let knots = xs.len() / n;
        if tasks < 2 || knots < 2 * self.min_knots {
            return self.inner.jacobians_along(first, xs, us, a, b);
        }
        let left_tasks = tasks / 2;
        // knots in proportion to the tasks, each half at least min_knots
        let left = (knots * left_tasks / tasks).clamp(self.min_knots, knots - self.min_knots);
        let (xl, xr) = xs.split_at(left * n);
        let (ul, ur) = us.split_at(left * m);
        let (al, ar) = a.split_at_mut(left * n * n);
        let (bl, br) = b.split_at_mut(left * n * m);
        let (rl, rr) = rayon::join(
            || self.split((n, m), left_tasks, first, xl, ul, al, bl),
            || self.split((n, m), tasks - left_tasks, first + left, xr, ur, ar, br),
        );
        rl.and(rr)
    }
}

impl<D: Dynamics + Sync> Dynamics for Parallel<D> {
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.inner.control_dim()
    }
    fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        self.inner.step(x, u, k, x_next)
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        self.inner.jacobians(x, u, k, a, b)
    }
    /// The inner dynamics' `jacobians_along` on blocks of knots, in parallel.
    fn jacobians_along(
        &self,
        first: usize,
        xs: &[f64],
        us: &[f64],
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        let (n, m) = (self.state_dim(), self.control_dim());
        let knots = check_along(n, m, xs, us, a, b)?;
        if n == 0 || knots < 2 * self.min_knots {
            return self.inner.jacobians_along(first, xs, us, a, b);
        }
        self.split((n, m), rayon::current_num_threads(), first, xs, us, a, b)
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        self.inner.second_derivatives(x, u, k, w, out)
    }
}
