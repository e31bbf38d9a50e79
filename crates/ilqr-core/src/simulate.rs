//! Closed-loop simulation under noise: many trials of the nonlinear system
//! (the *plant*) driven by a feedback law around a nominal trajectory
//! ([`simulate`]) or by any [`Policy`] — a receding-horizon controller
//! ([`Mpc`](crate::mpc::Mpc)) planning with the same model or another one
//! ([`simulate_policy`]) — with the problem's [`Noise`](crate::Noise)
//! drawn afresh at every step.
//!
//! Each trial starts from the problem's `x0` and, at every step k,
//!
//! ```text
//! u     = clamp(ū[k] + K[k] (x − x̄[k]))            commanded control (K = 0 open loop;
//!                                                    a policy's control otherwise)
//! u'    = clamp(u + Σᵢ gᵢ(x, u, k) ξᵢ)               noisy control
//! x⁺    = f(x, u', k) + Σᵢ hᵢ(x, u, k) ξᵢ + d[k]      next state
//! ```
//!
//! with `ξ ~ N(0, I_p)` (the noise model's p channels) and `d[k]` an
//! optional deterministic [perturbation](SimulationOptions::perturbation).
//! `clamp` is the problem's [`Bounds::clamp`](crate::Bounds::clamp): the
//! commanded control always lies in the bounds, and so does the control
//! that drives the system. (The linearised noise model the stochastic
//! method plans with ignores this second clamp.) A trial's cost is the
//! problem's total cost of its states and *commanded* controls.
//!
//! **Reproducibility.** Trial `t` draws its normals (Box–Muller on a
//! splitmix64 stream) from a generator seeded by `(seed, t)` alone, and
//! trials run independently on rayon's threads: the same seed gives the
//! same trials bit for bit in any thread count (the global pool, or one a
//! caller installs: `rayon::ThreadPoolBuilder::new().num_threads(k)`), and
//! the first `t` trials of a larger run are the same.
//!
//! **Failed trials.** A trial whose state turns non-finite, or whose
//! dynamics, cost or noise reports a [domain error](crate::ModelError::domain),
//! stops there: its cost is +∞ and its remaining states and controls are
//! NaN. Any other model error makes [`simulate`] return that error (the
//! first failing trial's, in trial order).

use rayon::prelude::*;

use crate::error::{check_finite, check_len, outside_domain, Error};
use crate::linalg;
use crate::problem::{Cost, Dynamics, Problem};
use crate::random::{trial_seed, Normals};
use crate::solution::Solution;

/// What [`simulate`] runs: how many trials, the seed, open or closed loop,
/// and an optional perturbation.
///
/// ```
/// use ilqr_core::SimulationOptions;
/// let o = SimulationOptions { trials: 500, seed: 7, ..SimulationOptions::default() };
/// assert!(!o.open_loop && o.perturbation.is_none());
/// assert_eq!(SimulationOptions::default().trials, 100);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationOptions {
    /// Number of trials (≥ 1).
    pub trials: usize,
    /// Seed of the noise: the same seed gives the same trials.
    pub seed: u64,
    /// Ignore the gains (`K = 0`): replay the nominal controls open loop.
    pub open_loop: bool,
    /// State increments `d[k]` (`N · n` values, `d[k]` at `k · n`) added to
    /// `x[k + 1]` at every step of every trial — a torque pulse, say, as a
    /// velocity kick. `None`: no perturbation.
    pub perturbation: Option<Vec<f64>>,
}

impl Default for SimulationOptions {
    /// 100 closed-loop trials from seed 0, no perturbation.
    fn default() -> Self {
        Self {
            trials: 100,
            seed: 0,
            open_loop: false,
            perturbation: None,
        }
    }
}

/// The trials of a [`simulate`] run.
///
/// ```
/// use ilqr_core::Simulation;
/// let sim = Simulation {
///     trials: 2, n: 1, m: 1, horizon: 1,
///     states: vec![0.0, 1.0, 0.0, 3.0],
///     controls: vec![1.0, 3.0],
///     costs: vec![1.0, 3.0],
/// };
/// assert_eq!(sim.final_state(1), &[3.0]);
/// assert_eq!(sim.mean_cost(), 2.0);
/// assert!((sim.cost_std_error() - 1.0).abs() < 1e-15); // std √2, over √2
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// Number of trials.
    pub trials: usize,
    /// State dimension n.
    pub n: usize,
    /// Control dimension m.
    pub m: usize,
    /// Horizon N.
    pub horizon: usize,
    /// Every trial's states, `trials · (N + 1) · n` values: trial `t`'s
    /// `x[k]` at `(t · (N + 1) + k) · n`.
    pub states: Vec<f64>,
    /// Every trial's commanded controls (clamped into the bounds, before
    /// the noise), `trials · N · m` values: trial `t`'s `u[k]` at
    /// `(t · N + k) · m`.
    pub controls: Vec<f64>,
    /// Every trial's total cost of its states and commanded controls (+∞
    /// for a failed trial, see the [module docs](self)).
    pub costs: Vec<f64>,
}

impl Simulation {
    /// `trials` trials of zeros, for a run to fill (its memory checked
    /// before; the buffers reserved fallibly, a refusal an error naming
    /// `trials`).
    fn zeros(trials: usize, n: usize, m: usize, horizon: usize) -> Result<Self, Error> {
        let zeros = |len: usize| crate::memory::zeros("trials", len);
        Ok(Self {
            trials,
            n,
            m,
            horizon,
            states: zeros(trials * (horizon + 1) * n)?,
            controls: zeros(trials * horizon * m)?,
            costs: zeros(trials)?,
        })
    }

    /// Trial `trial`'s states `x[0..=N]`, `(N + 1) · n` values.
    pub fn trial_states(&self, trial: usize) -> &[f64] {
        let len = (self.horizon + 1) * self.n;
        &self.states[trial * len..(trial + 1) * len]
    }
    /// Trial `trial`'s commanded controls `u[0..N]`, `N · m` values.
    pub fn trial_controls(&self, trial: usize) -> &[f64] {
        let len = self.horizon * self.m;
        &self.controls[trial * len..(trial + 1) * len]
    }
    /// Trial `trial`'s state `x[k]`.
    pub fn state(&self, trial: usize, k: usize) -> &[f64] {
        &self.trial_states(trial)[k * self.n..(k + 1) * self.n]
    }
    /// Trial `trial`'s commanded control `u[k]`.
    pub fn control(&self, trial: usize, k: usize) -> &[f64] {
        &self.trial_controls(trial)[k * self.m..(k + 1) * self.m]
    }
    /// Trial `trial`'s final state `x[N]`.
    pub fn final_state(&self, trial: usize) -> &[f64] {
        self.state(trial, self.horizon)
    }
    /// The mean cost over the trials (+∞ if a trial failed; NaN for none).
    pub fn mean_cost(&self) -> f64 {
        self.costs.iter().sum::<f64>() / self.costs.len() as f64
    }
    /// The standard error of [`Simulation::mean_cost`]: the sample
    /// standard deviation of the costs (denominator `trials − 1`) over
    /// `√trials`; NaN for fewer than two trials or if a trial failed.
    pub fn cost_std_error(&self) -> f64 {
        let t = self.costs.len();
        if t < 2 {
            return f64::NAN;
        }
        let mean = self.mean_cost();
        if !mean.is_finite() {
            return f64::NAN;
        }
        let var = self.costs.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (t - 1) as f64;
        (var / t as f64).sqrt()
    }
}

/// Checks a simulation's inputs against the problem.
fn check_inputs<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    states: &[f64],
    controls: &[f64],
    gains: &[f64],
    options: &SimulationOptions,
) -> Result<(), Error> {
    problem.validate()?;
    let (n, m, big_n) = (problem.state_dim(), problem.control_dim(), problem.horizon);
    let len = |a: usize, b: usize| a.saturating_mul(b);
    check_len("states", states, len(big_n.saturating_add(1), n))?;
    check_finite("states", states)?;
    check_len("controls", controls, len(big_n, m))?;
    check_finite("controls", controls)?;
    check_len("gains", gains, len(len(big_n, m), n))?;
    check_finite("gains", gains)?;
    check_options(problem, options)
}

/// Checks the options of a simulation of `problem` (already validated).
fn check_options<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    options: &SimulationOptions,
) -> Result<(), Error> {
    let (n, m, big_n) = (problem.state_dim(), problem.control_dim(), problem.horizon);
    let len = |a: usize, b: usize| a.saturating_mul(b);
    if let Some(d) = &options.perturbation {
        check_len("perturbation", d, len(big_n, n))?;
        check_finite("perturbation", d)?;
    }
    if options.trials == 0 {
        return Err(Error::Invalid {
            what: "trials",
            reason: "must be at least 1, got 0".into(),
        });
    }
    let per_trial = big_n
        .checked_add(1)
        .and_then(|h| h.checked_mul(n))
        .and_then(|s| s.checked_add(big_n.checked_mul(m)?))
        .and_then(|v| v.checked_add(1));
    crate::memory::check_values(
        "trials",
        per_trial.and_then(|v| v.checked_mul(options.trials)),
    )
}

/// Simulates `options.trials` noisy trials of `problem` under the feedback
/// law `u = ū[k] + K[k] (x − x̄[k])` around the nominal `states` x̄
/// (`(N + 1) · n`), `controls` ū (`N · m`) with `gains` K (`N · m · n`,
/// `K[k]` row-major m × n), drawing the problem's noise (none: every trial
/// is the deterministic closed loop). See the [module docs](self) for the
/// step, the bounds, reproducibility and failed trials.
///
/// Errors: an input of the wrong length or not finite (named: `states`,
/// `controls`, `gains`, `perturbation`), `trials` = 0 or too many values
/// for the memory, an invalid problem, or a model error.
///
/// ```
/// use ilqr_core::{simulate, AdditiveNoise, LinearDynamics, Problem, QuadraticCost,
///                 SimulationOptions};
/// // a noisy integrator x⁺ = x + u + w held at 0 by u = −0.5 x
/// let sys = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1)?;
/// let cost = QuadraticCost::diagonal(&[1.0], &[0.1], &[1.0], &[0.0], 1.0)?;
/// let problem = Problem::new(sys, cost, vec![0.0], 10)?
///     .with_noise(AdditiveNoise::diagonal(&[0.01], 1)?)?;
/// let (xs, us, gains) = (vec![0.0; 11], vec![0.0; 10], vec![-0.5; 10]);
/// let options = SimulationOptions { trials: 200, seed: 1, ..Default::default() };
/// let closed = simulate(&problem, &xs, &us, &gains, &options)?;
/// let open = simulate(&problem, &xs, &us, &gains,
///                     &SimulationOptions { open_loop: true, ..options.clone() })?;
/// assert_eq!(closed.states.len(), 200 * 11);
/// assert!(closed.mean_cost() < open.mean_cost()); // feedback holds the state near 0
/// assert_eq!(closed, simulate(&problem, &xs, &us, &gains, &options)?); // same seed
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub fn simulate<D: Dynamics + Sync, C: Cost + Sync>(
    problem: &Problem<D, C>,
    states: &[f64],
    controls: &[f64],
    gains: &[f64],
    options: &SimulationOptions,
) -> Result<Simulation, Error> {
    // the threads before the memory check and the buffers it admits
    crate::memory::start_threads()?;
    check_inputs(problem, states, controls, gains, options)?;
    let (n, m, big_n, trials) = (
        problem.state_dim(),
        problem.control_dim(),
        problem.horizon,
        options.trials,
    );
    let mut sim = Simulation::zeros(trials, n, m, big_n)?;
    let perturbation = options.perturbation.as_deref();
    let results: Vec<Result<(), Error>> = sim
        .states
        .par_chunks_mut((big_n + 1) * n)
        .zip(sim.controls.par_chunks_mut(big_n * m))
        .zip(sim.costs.par_iter_mut())
        .enumerate()
        .map(|(t, ((xs, us), cost))| {
            let mut law = FeedbackLaw {
                states,
                controls,
                gains,
                open_loop: options.open_loop,
            };
            let seed = trial_seed(options.seed, t as u64);
            *cost = trial(problem, &mut law, perturbation, seed, xs, us)?;
            Ok(())
        })
        .collect();
    results.into_iter().collect::<Result<(), Error>>()?;
    Ok(sim)
}

/// Simulates `options.trials` trials of the plant `problem` under
/// `policy` — for example an [`Mpc`](crate::mpc::Mpc) planning with the
/// same model or another one — one after the other (the policy is
/// [reset](Policy::reset) before each), drawing the plant's noise; the
/// step, bounds, seeds and failed trials are those of [`simulate`] (see
/// the [module docs](self)), with the policy's control as the commanded
/// one. The plant's horizon is the number of steps.
///
/// Errors: as [`simulate`]'s (`perturbation`, `trials`, the problem),
/// `open_loop` set (a policy has no open loop), and the policy's errors.
///
/// ```
/// use ilqr_core::mpc::{Mpc, MpcOptions};
/// use ilqr_core::{simulate_policy, solve, AdditiveNoise, LinearDynamics, Options, Problem,
///                 QuadraticCost, SimulationOptions};
/// let sys = LinearDynamics::new(vec![1.0, 0.1, 0.0, 1.0], vec![0.0, 0.1], 2, 1)?;
/// let cost = QuadraticCost::diagonal(&[0.0; 2], &[0.1], &[10.0; 2], &[1.0, 0.0], 0.1)?;
/// let model = Problem::new(sys, cost, vec![0.0; 2], 30)?;
/// // the plant: the model with a kick to the velocity at step 10
/// let mut kick = vec![0.0; 30 * 2];
/// kick[10 * 2 + 1] = 0.5;
/// let options = SimulationOptions { trials: 1, perturbation: Some(kick), ..Default::default() };
/// let mut mpc = Mpc::new(&model, MpcOptions::default())?;
/// let closed = simulate_policy(&model, &mut mpc, &options)?;
/// let fixed = ilqr_core::simulate_solution(&model, &solve(&model, None, &Options::default())?,
///                                          &options)?;
/// assert!(closed.costs[0] <= fixed.costs[0] + 1e-12); // re-planning is at least as good
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub fn simulate_policy<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    policy: &mut dyn Policy,
    options: &SimulationOptions,
) -> Result<Simulation, Error> {
    problem.validate()?;
    check_options(problem, options)?;
    if options.open_loop {
        return Err(Error::Invalid {
            what: "open_loop",
            reason: "applies to a feedback law; a policy is always closed loop".into(),
        });
    }
    let (n, m, big_n, trials) = (
        problem.state_dim(),
        problem.control_dim(),
        problem.horizon,
        options.trials,
    );
    let mut sim = Simulation::zeros(trials, n, m, big_n)?;
    let perturbation = options.perturbation.as_deref();
    for (t, ((xs, us), cost)) in sim
        .states
        .chunks_mut((big_n + 1) * n)
        .zip(sim.controls.chunks_mut(big_n * m))
        .zip(sim.costs.iter_mut())
        .enumerate()
    {
        policy.reset();
        let seed = trial_seed(options.seed, t as u64);
        *cost = trial(problem, policy, perturbation, seed, xs, us)?;
    }
    Ok(sim)
}

/// [`simulate`] around a solution's trajectory and feedback gains.
///
/// ```
/// use ilqr_core::{simulate_solution, solve, LinearDynamics, Options, Problem, QuadraticCost,
///                 SimulationOptions};
/// let sys = LinearDynamics::new(vec![1.0, 0.1, 0.0, 1.0], vec![0.0, 0.1], 2, 1)?;
/// let cost = QuadraticCost::diagonal(&[0.0; 2], &[0.1], &[1.0; 2], &[1.0, 0.0], 1.0)?;
/// let problem = Problem::new(sys, cost, vec![0.0; 2], 20)?;
/// let solution = solve(&problem, None, &Options::default())?;
/// // no noise: every trial is the nominal
/// let sim = simulate_solution(&problem, &solution, &SimulationOptions::default())?;
/// assert!((sim.final_state(99)[0] - solution.final_state()[0]).abs() < 1e-12);
/// assert!((sim.mean_cost() - solution.cost).abs() < 1e-12);
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub fn simulate_solution<D: Dynamics + Sync, C: Cost + Sync>(
    problem: &Problem<D, C>,
    solution: &Solution,
    options: &SimulationOptions,
) -> Result<Simulation, Error> {
    simulate(
        problem,
        &solution.states,
        &solution.controls,
        &solution.gains,
        options,
    )
}

/// A controller for the closed loop of [`simulate_policy`]: the control
/// at each step from the state.
///
/// ```
/// use ilqr_core::simulate::Policy;
/// /// u = −2 x, a proportional law
/// struct Proportional;
/// impl Policy for Proportional {
///     fn control(&mut self, x: &[f64], _k: usize, u: &mut [f64]) -> Result<(), ilqr_core::Error> {
///         u[0] = -2.0 * x[0];
///         Ok(())
///     }
/// }
/// let mut u = [0.0];
/// Proportional.control(&[0.5], 0, &mut u).unwrap();
/// assert_eq!(u, [-1.0]);
/// ```
pub trait Policy {
    /// The control `u` (m values) at step `k` in the state `x` (n); the
    /// simulation clamps it into the plant's bounds. An error ends the
    /// simulation with it.
    fn control(&mut self, x: &[f64], k: usize, u: &mut [f64]) -> Result<(), Error>;
    /// Called before each trial (default: nothing): forget what the last
    /// trial taught.
    fn reset(&mut self) {}
}

/// The feedback law `u = ū[k] + K[k] (x − x̄[k])` around a nominal (`K = 0`
/// open loop): [`simulate`]'s policy.
struct FeedbackLaw<'a> {
    states: &'a [f64],
    controls: &'a [f64],
    gains: &'a [f64],
    open_loop: bool,
}

impl Policy for FeedbackLaw<'_> {
    fn control(&mut self, x: &[f64], k: usize, u: &mut [f64]) -> Result<(), Error> {
        let (n, m) = (x.len(), u.len());
        u.copy_from_slice(&self.controls[k * m..(k + 1) * m]);
        if !self.open_loop {
            let gain = &self.gains[k * m * n..(k + 1) * m * n];
            let x_bar = &self.states[k * n..(k + 1) * n];
            for (i, ui) in u.iter_mut().enumerate() {
                *ui += gain[i * n..(i + 1) * n]
                    .iter()
                    .zip(x.iter().zip(x_bar))
                    .map(|(kij, (xj, xbj))| kij * (xj - xbj))
                    .sum::<f64>();
            }
        }
        Ok(())
    }
}

/// One trial under `policy` into `xs` (`(N + 1) · n`) and `us` (`N · m`);
/// returns its cost (+∞ for a failed trial, whose remaining values are NaN).
fn trial<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    policy: &mut dyn Policy,
    perturbation: Option<&[f64]>,
    seed: u64,
    xs: &mut [f64],
    us: &mut [f64],
) -> Result<f64, Error> {
    let (n, m, big_n) = (problem.state_dim(), problem.control_dim(), problem.horizon);
    let noise = problem.noise.as_deref();
    let p = noise.map_or(0, |w| w.channels());
    // per-trial scratch: the directions, the normals, the noisy control
    let (mut h, mut g) = (vec![0.0; p * n], vec![0.0; p * m]);
    let (mut xi, mut u_noisy) = (vec![0.0; p], vec![0.0; m]);
    let mut normals = Normals::from_seed(seed);
    let clamp = |u: &mut [f64]| {
        if let Some(b) = &problem.bounds {
            b.clamp(u);
        }
    };
    let failed = |xs: &mut [f64], us: &mut [f64], k: usize| -> Result<f64, Error> {
        xs[(k + 1) * n..].fill(f64::NAN);
        us[k * m..].fill(f64::NAN);
        Ok(f64::INFINITY)
    };
    xs[..n].copy_from_slice(&problem.x0);
    let mut cost = 0.0;
    for k in 0..big_n {
        let (head, tail) = xs.split_at_mut((k + 1) * n);
        let (x, x_next) = (&head[k * n..], &mut tail[..n]);
        let u = &mut us[k * m..(k + 1) * m];
        policy.control(x, k, u)?;
        clamp(u);
        let Some(l) = outside_domain(problem.cost.running(x, u, k))? else {
            return failed(xs, us, k);
        };
        cost += l;
        u_noisy.copy_from_slice(u);
        if let Some(w) = noise {
            if outside_domain(w.directions(x, u, k, &mut h, &mut g))?.is_none() {
                return failed(xs, us, k);
            }
            xi.iter_mut().for_each(|v| *v = normals.next());
            linalg::add_matvec_t(&mut u_noisy, &g, &xi, p, m);
            clamp(&mut u_noisy);
        }
        if outside_domain(problem.dynamics.step(x, &u_noisy, k, x_next))?.is_none() {
            return failed(xs, us, k);
        }
        if noise.is_some() {
            linalg::add_matvec_t(x_next, &h, &xi, p, n);
        }
        if let Some(d) = perturbation {
            for (v, di) in x_next.iter_mut().zip(&d[k * n..(k + 1) * n]) {
                *v += di;
            }
        }
        if x_next.iter().any(|v| !v.is_finite()) {
            return failed(xs, us, k);
        }
    }
    let Some(phi) = outside_domain(problem.cost.terminal(&xs[big_n * n..]))? else {
        return Ok(f64::INFINITY);
    };
    cost += phi;
    Ok(if cost.is_finite() || cost == f64::NEG_INFINITY {
        cost
    } else {
        f64::INFINITY
    })
}
