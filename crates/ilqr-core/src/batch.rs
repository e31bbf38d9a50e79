//! Many solves at once: one problem from many initial control sequences
//! (multi-start, the paper's Figs. 4–5), or many problems (a parameter
//! sweep), spread over rayon's threads.
//!
//! Each solve runs on one thread with a solver of its own, so a batch's
//! results are those of solving its jobs one by one, in any thread count
//! (bit for bit; only the wall-clock times differ). The number of threads is
//! rayon's: the global pool, or the pool a caller runs the batch in
//! (`rayon::ThreadPoolBuilder::new().num_threads(k).build()?.install(|| …)`).

use rayon::prelude::*;

use crate::error::Error;
use crate::options::Options;
use crate::problem::{Cost, Dynamics, Problem};
use crate::random::splitmix_units;
use crate::solution::{Observer, Solution};
use crate::solver::Solver;

/// `len` values drawn i.i.d. uniform in `[lo, hi)` from a splitmix64
/// generator seeded with `seed`. The same seed gives the same values on
/// every platform.
///
/// ```
/// use ilqr_core::batch::random_controls;
/// let u = random_controls(100, -1.0, 1.0, 3);
/// assert!(u.iter().all(|v| (-1.0..1.0).contains(v)));
/// assert_eq!(u, random_controls(100, -1.0, 1.0, 3));
/// assert_ne!(u, random_controls(100, -1.0, 1.0, 4));
/// ```
pub fn random_controls(len: usize, lo: f64, hi: f64, seed: u64) -> Vec<f64> {
    splitmix_units(seed)
        .take(len)
        .map(|unit| lo + (hi - lo) * unit)
        .collect()
}

/// `count` initial control sequences (`N · m` values each) for `problem`,
/// drawn i.i.d. uniform per control and time step: within the problem's
/// bounds, or within `range = (lo, hi)` for every control if given (a
/// solver clamps them into the bounds). Sequence `i` comes from a
/// splitmix64 generator seeded with `seed + i`, so the first `c` sequences
/// of any larger `count` are the same, and the same seed gives the same
/// values on every platform.
///
/// Errors: a control without finite bounds and no `range`; a `range` that
/// is not finite or has `lo > hi`; more values than memory holds.
///
/// ```
/// use ilqr_core::batch::random_initial_controls;
/// use ilqr_core::{Bounds, LinearDynamics, Problem, QuadraticCost};
/// let dynamics = LinearDynamics::new(vec![1.0, 0.1, 0.0, 1.0], vec![0.0, 0.1], 2, 1)?;
/// let cost = QuadraticCost::diagonal(&[0.0; 2], &[0.1], &[1.0; 2], &[1.0, 0.0], 1.0)?;
/// let problem = Problem::new(dynamics, cost, vec![0.0; 2], 20)?
///     .with_bounds(Bounds::new(vec![-2.0], vec![2.0])?)?;
/// let starts = random_initial_controls(&problem, 8, 42, None)?;
/// assert_eq!((starts.len(), starts[0].len()), (8, 20));
/// assert!(starts.iter().flatten().all(|u| (-2.0..2.0).contains(u)));
/// assert_eq!(starts[..3], random_initial_controls(&problem, 3, 42, None)?[..]);
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub fn random_initial_controls<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    count: usize,
    seed: u64,
    range: Option<(f64, f64)>,
) -> Result<Vec<Vec<f64>>, Error> {
    // a sequence's own vector: its values and its header (3 words)
    let draw = RandomStarts::new(problem, count, range, 3)?;
    let mut starts = crate::memory::reserve("count", count)?;
    for i in 0..count {
        let mut u = crate::memory::reserve("count", draw.len)?;
        u.extend(draw.sequence(seed, i));
        starts.push(u);
    }
    Ok(starts)
}

/// [`random_initial_controls`] in one flat vector of `count · N · m`
/// values, sequence `i` at `i · N · m` (the same values; one allocation,
/// which is what a caller packing them into one array wants).
///
/// ```
/// use ilqr_core::batch::{random_initial_controls, random_initial_controls_flat};
/// use ilqr_core::{Bounds, LinearDynamics, Problem, QuadraticCost};
/// let dynamics = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1)?;
/// let cost = QuadraticCost::diagonal(&[0.0], &[0.1], &[1.0], &[1.0], 1.0)?;
/// let problem = Problem::new(dynamics, cost, vec![0.0], 5)?
///     .with_bounds(Bounds::new(vec![-1.0], vec![1.0])?)?;
/// let flat = random_initial_controls_flat(&problem, 3, 7, None)?;
/// assert_eq!(flat, random_initial_controls(&problem, 3, 7, None)?.concat());
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub fn random_initial_controls_flat<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    count: usize,
    seed: u64,
    range: Option<(f64, f64)>,
) -> Result<Vec<f64>, Error> {
    let draw = RandomStarts::new(problem, count, range, 0)?;
    // the count fits (RandomStarts::new checked count · len)
    let mut flat = crate::memory::reserve("count", count.saturating_mul(draw.len))?;
    for i in 0..count {
        flat.extend(draw.sequence(seed, i));
    }
    Ok(flat)
}

/// The draw of random initial controls: the sequence length `N · m` and
/// each control's interval.
struct RandomStarts {
    len: usize,
    m: usize,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl RandomStarts {
    /// Checks the range and that `count` sequences (of `N · m` values and
    /// `overhead` more each) fit in the memory.
    fn new<D: Dynamics, C: Cost>(
        problem: &Problem<D, C>,
        count: usize,
        range: Option<(f64, f64)>,
        overhead: usize,
    ) -> Result<Self, Error> {
        let m = problem.control_dim();
        let len = problem.horizon.checked_mul(m);
        crate::memory::check_values(
            "count",
            len.and_then(|l| l.checked_add(overhead)?.checked_mul(count)),
        )?;
        let len = len.unwrap_or(0);
        let (lower, upper): (Vec<f64>, Vec<f64>) = match range {
            Some((lo, hi)) => {
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err(Error::Invalid {
                        what: "range",
                        reason: format!("expected finite (lo, hi) with lo <= hi, got ({lo}, {hi})"),
                    });
                }
                (vec![lo; m], vec![hi; m])
            }
            None => {
                let b = problem.bounds.as_ref();
                let lower = b.map_or(vec![f64::NEG_INFINITY; m], |b| b.lower().to_vec());
                let upper = b.map_or(vec![f64::INFINITY; m], |b| b.upper().to_vec());
                if let Some(j) = (0..m).find(|&j| !(lower[j].is_finite() && upper[j].is_finite())) {
                    return Err(Error::Invalid {
                        what: "range",
                        reason: format!(
                            "control {j} has no finite bounds (lower = {}, upper = {}); give a \
                             range (lo, hi) to draw it from",
                            lower[j], upper[j]
                        ),
                    });
                }
                (lower, upper)
            }
        };
        Ok(Self {
            len,
            m,
            lower,
            upper,
        })
    }

    /// Sequence `i`'s values, from the generator seeded with `seed + i`.
    fn sequence(&self, seed: u64, i: usize) -> impl Iterator<Item = f64> + '_ {
        splitmix_units(seed.wrapping_add(i as u64))
            .take(self.len)
            .enumerate()
            .map(move |(k, unit)| {
                let j = k % self.m;
                self.lower[j] + (self.upper[j] - self.lower[j]) * unit
            })
    }
}

/// One solve of a batch: a problem and its initial controls (`None`: the
/// solver's default, zeros clamped into the bounds).
#[derive(Debug)]
pub struct Job<'a, D, C> {
    /// The problem.
    pub problem: &'a Problem<D, C>,
    /// Initial controls, `N · m` values.
    pub u_init: Option<&'a [f64]>,
}

// not derived: a derive would ask D and C to be Clone, which a reference
// does not need
impl<D, C> Clone for Job<'_, D, C> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<D, C> Copy for Job<'_, D, C> {}

/// Every solution of a batch, in the order of its jobs, and what a
/// multi-start study reads off them: the best, the sorted final costs, the
/// fraction of runs near the best, the iteration counts.
///
/// ```
/// use ilqr_core::batch::Batch;
/// let batch = Batch { solutions: vec![] };
/// assert_eq!(batch.best(), None);
/// assert_eq!(batch.fraction_within(1e-3), 0.0);
/// ```
#[derive(Debug, Clone)]
pub struct Batch {
    /// The solutions, in the order of the jobs.
    pub solutions: Vec<Solution>,
}

impl Batch {
    /// The final costs, in the order of the jobs.
    pub fn costs(&self) -> Vec<f64> {
        self.solutions.iter().map(|s| s.cost).collect()
    }

    /// The index of the solution of lowest final cost (the first of equal
    /// ones; non-finite costs never win), `None` if there is none.
    pub fn best(&self) -> Option<usize> {
        let mut best: Option<usize> = None;
        for (i, s) in self.solutions.iter().enumerate() {
            if s.cost.is_finite() && best.is_none_or(|b| s.cost < self.solutions[b].cost) {
                best = Some(i);
            }
        }
        best
    }

    /// The final costs in increasing order (non-finite ones last).
    pub fn sorted_costs(&self) -> Vec<f64> {
        let mut c = self.costs();
        c.sort_by(|a, b| a.total_cmp(b));
        c
    }

    /// Whether each solution's cost is within `rtol` of the best one,
    /// relative: `cost − best ≤ rtol · |best|`.
    pub fn within(&self, rtol: f64) -> Vec<bool> {
        let best = self.best().map(|b| self.solutions[b].cost);
        self.solutions
            .iter()
            .map(|s| best.is_some_and(|b| s.cost - b <= rtol * b.abs()))
            .collect()
    }

    /// The fraction of solutions within `rtol` of the best (see
    /// [`Batch::within`]); 0 for an empty batch.
    pub fn fraction_within(&self, rtol: f64) -> f64 {
        if self.solutions.is_empty() {
            return 0.0;
        }
        let near = self.within(rtol).iter().filter(|&&w| w).count();
        near as f64 / self.solutions.len() as f64
    }

    /// The iteration counts, in the order of the jobs.
    pub fn iterations(&self) -> Vec<usize> {
        self.solutions.iter().map(|s| s.iterations).collect()
    }
}

/// Solves `problem` from every initial control sequence of `u_inits` in
/// parallel (see the [module docs](self) for threads and reproducibility).
///
/// Every start is checked before any solve runs; an invalid one is an
/// error naming its index. A solve that fails (a model error) makes the
/// batch fail with the error of the first such job.
///
/// ```
/// use ilqr_core::batch::{random_initial_controls, solve_many};
/// use ilqr_core::{ContinuousDynamics, Euler, ModelResult, Options, Problem, QuadraticCost};
///
/// /// The paper's inverted pendulum (eq. 33–34), θ measured from upright.
/// struct Pendulum;
/// impl ContinuousDynamics for Pendulum {
///     fn state_dim(&self) -> usize { 2 }
///     fn control_dim(&self) -> usize { 1 }
///     fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
///         xd[0] = x[1];
///         xd[1] = 9.8 * x[0].sin() - 0.01 * x[1] + u[0];
///         Ok(())
///     }
/// }
/// let cost = QuadraticCost::diagonal(&[0.0; 2], &[1e-5], &[1.0; 2], &[0.0; 2], 0.01)?;
/// let problem = Problem::new(Euler::new(Pendulum, 0.01)?, cost, vec![std::f64::consts::PI, 0.0], 200)?;
/// let starts = random_initial_controls(&problem, 4, 1, Some((-1.0, 1.0)))?;
/// let batch = solve_many(&problem, &starts, &Options::default())?;
/// assert_eq!(batch.solutions.len(), 4);
/// let best = batch.best().unwrap();
/// assert!(batch.solutions[best].status.is_converged());
/// assert!(batch.fraction_within(1e-3) > 0.0);
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub fn solve_many<D, C, U>(
    problem: &Problem<D, C>,
    u_inits: &[U],
    options: &Options,
) -> Result<Batch, Error>
where
    D: Dynamics + Sync,
    C: Cost + Sync,
    U: AsRef<[f64]> + Sync,
{
    let jobs: Vec<Job<'_, D, C>> = u_inits
        .iter()
        .map(|u| Job {
            problem,
            u_init: Some(u.as_ref()),
        })
        .collect();
    solve_batch(&jobs, options, |_| |_: &_| crate::ObserverAction::Continue)
}

/// Solves every job in parallel with `options`, each watched by the
/// observer `observer(index)` makes for it (one that stops on a shared
/// flag stops the batch within an iteration of every running solve). See
/// [`solve_many`] for errors.
///
/// ```
/// use ilqr_core::batch::{solve_batch, Job};
/// use ilqr_core::{LinearDynamics, ObserverAction, Options, Problem, QuadraticCost};
/// // a sweep over the control weight
/// let problems: Vec<_> = [1e-3, 1e-2, 1e-1]
///     .iter()
///     .map(|&r| {
///         let dynamics = LinearDynamics::new(vec![1.0, 0.1, 0.0, 1.0], vec![0.0, 0.1], 2, 1)?;
///         let cost = QuadraticCost::diagonal(&[0.0; 2], &[r], &[1.0; 2], &[1.0, 0.0], 1.0)?;
///         Problem::new(dynamics, cost, vec![0.0; 2], 30)
///     })
///     .collect::<Result<_, _>>()?;
/// let jobs: Vec<_> = problems.iter().map(|p| Job { problem: p, u_init: None }).collect();
/// let batch = solve_batch(&jobs, &Options::default(), |_| |_: &_| ObserverAction::Continue)?;
/// let costs = batch.costs();
/// assert!(costs[0] < costs[1] && costs[1] < costs[2]); // dearer control, dearer optimum
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub fn solve_batch<D, C, O, F>(
    jobs: &[Job<'_, D, C>],
    options: &Options,
    observer: F,
) -> Result<Batch, Error>
where
    D: Dynamics + Sync,
    C: Cost + Sync,
    O: Observer,
    F: Fn(usize) -> O + Sync,
{
    // the threads before the solvers' memory checks and buffers
    crate::memory::start_threads()?;
    for (i, job) in jobs.iter().enumerate() {
        if let Some(u) = job.u_init {
            job.problem.check_controls(u).map_err(|e| Error::Invalid {
                what: "u_inits",
                reason: format!("start {i}: {e}"),
            })?;
        }
    }
    let results: Vec<Result<Solution, Error>> = jobs
        .par_iter()
        .enumerate()
        .map(|(i, job)| {
            // a solver per job: no state carries over from one job to the
            // next, whichever thread runs them
            Solver::new(job.problem)?.solve_with_observer(job.u_init, options, &mut observer(i))
        })
        .collect();
    let solutions = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    Ok(Batch { solutions })
}
