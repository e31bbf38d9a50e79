//! Problem definition: the system ([`dynamics`], discretised by
//! [`integrators`], or [`linear`]), the [`cost`], control [`bounds`], and
//! [`Problem`], which holds them together with the initial state and the
//! horizon; [`parallel`] linearises on several threads; [`scheme`] names the
//! discretization.

pub mod batched;
pub mod bounds;
pub mod cost;
pub mod dynamics;
pub(crate) mod finite_diff;
pub mod integrators;
pub mod linear;
pub mod noise;
pub mod parallel;
pub mod scheme;

pub use batched::BatchedDifferences;
pub use bounds::Bounds;
pub use cost::{hessians_from_gradient, hessians_from_gradient_along, Cost, QuadraticCost};
pub use dynamics::{state_second_derivatives, ClosedLoop, ContinuousDynamics, Dynamics, Hessians};
pub use integrators::{Discretized, Euler, Rk4, SemiImplicitEuler};
pub use linear::LinearDynamics;
pub use noise::{AdditiveNoise, Noise, SignalDependentNoise};
pub use parallel::Parallel;
pub use scheme::{Integrator, Scheme};

use std::sync::Arc;

use crate::error::{check_finite, check_len, Error};

/// An optimal control problem: minimise `φ(x[N]) + Σ_{k<N} l(x[k], u[k], k)`
/// subject to `x[k+1] = f(x[k], u[k], k)`, `x[0] = x0` and optional control
/// bounds.
///
/// States are stored flat, `x[k]` at `k * n .. (k + 1) * n`; likewise
/// controls.
///
/// ```
/// use ilqr_core::{ContinuousDynamics, Euler, ModelResult, Problem, QuadraticCost};
/// struct DoubleIntegrator;
/// impl ContinuousDynamics for DoubleIntegrator {
///     fn state_dim(&self) -> usize { 2 }
///     fn control_dim(&self) -> usize { 1 }
///     fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
///         xd[0] = x[1];
///         xd[1] = u[0];
///         Ok(())
///     }
/// }
/// let dyn_ = Euler::new(DoubleIntegrator, 0.1).unwrap();
/// let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1.0], &[1.0, 1.0], &[1.0, 0.0], 0.1).unwrap();
/// let problem = Problem::new(dyn_, cost, vec![0.0, 0.0], 20).unwrap();
/// let rollout = problem.rollout(&vec![0.0; 20]).unwrap();
/// assert!((rollout.cost - 0.5).abs() < 1e-15);
/// ```
#[derive(Clone)]
pub struct Problem<D, C> {
    /// The discrete dynamics.
    pub dynamics: D,
    /// The cost.
    pub cost: C,
    /// The initial state `x[0]`.
    pub x0: Vec<f64>,
    /// The number of steps N.
    pub horizon: usize,
    /// Optional control bounds.
    pub bounds: Option<Bounds>,
    /// Optional noise: what [`Method::Ilqg`](crate::Method::Ilqg) plans
    /// for and closed-loop simulation ([`simulate`](crate::simulate::simulate))
    /// draws; the deterministic methods ignore it.
    pub noise: Option<Arc<dyn Noise>>,
}

impl<D: std::fmt::Debug, C: std::fmt::Debug> std::fmt::Debug for Problem<D, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Problem")
            .field("dynamics", &self.dynamics)
            .field("cost", &self.cost)
            .field("x0", &self.x0)
            .field("horizon", &self.horizon)
            .field("bounds", &self.bounds)
            .field(
                "noise",
                &self
                    .noise
                    .as_ref()
                    .map(|w| format!("{} channels", w.channels())),
            )
            .finish()
    }
}

/// States and total cost of an open-loop rollout.
#[derive(Debug, Clone)]
pub struct Rollout {
    /// `x[0..=N]`, flat, `(N + 1) · n` values.
    pub states: Vec<f64>,
    /// Total cost.
    pub cost: f64,
}

impl<D: Dynamics, C: Cost> Problem<D, C> {
    /// A problem without bounds; checks every input (see [`Problem::validate`]).
    pub fn new(dynamics: D, cost: C, x0: Vec<f64>, horizon: usize) -> Result<Self, Error> {
        let p = Self {
            dynamics,
            cost,
            x0,
            horizon,
            bounds: None,
            noise: None,
        };
        p.validate()?;
        Ok(p)
    }

    /// The same problem with control bounds.
    pub fn with_bounds(mut self, bounds: Bounds) -> Result<Self, Error> {
        self.bounds = Some(bounds);
        self.validate()?;
        Ok(self)
    }

    /// The same problem with noise (see [`noise`]): what
    /// [`Method::Ilqg`](crate::Method::Ilqg) plans for and closed-loop
    /// simulation draws.
    pub fn with_noise(self, noise: impl Noise + 'static) -> Result<Self, Error> {
        self.with_shared_noise(Arc::new(noise))
    }

    /// [`Problem::with_noise`] with a noise model shared with other problems.
    pub fn with_shared_noise(mut self, noise: Arc<dyn Noise>) -> Result<Self, Error> {
        self.noise = Some(noise);
        self.validate()?;
        Ok(self)
    }

    /// State dimension n.
    pub fn state_dim(&self) -> usize {
        self.dynamics.state_dim()
    }
    /// Control dimension m.
    pub fn control_dim(&self) -> usize {
        self.dynamics.control_dim()
    }

    /// Checks dimensions, finiteness of `x0`, a non-zero horizon, the
    /// bounds' length, and that a time-varying cost is defined for the
    /// horizon ([`Cost::steps`]).
    pub fn validate(&self) -> Result<(), Error> {
        if self.horizon == 0 {
            return Err(Error::ZeroHorizon);
        }
        let (n, m) = (self.state_dim(), self.control_dim());
        if n == 0 || m == 0 {
            return Err(Error::Invalid {
                what: "dynamics",
                reason: format!(
                    "state and control dimensions must be at least 1, got n = {n}, m = {m}"
                ),
            });
        }
        check_len("x0", &self.x0, n)?;
        check_finite("x0", &self.x0)?;
        if let Some(b) = &self.bounds {
            check_len("bounds.lower", b.lower(), m)?;
        }
        if let Some(w) = &self.noise {
            noise::check_noise(w.as_ref(), n, m)?;
        }
        if let Some(steps) = self.cost.steps() {
            if steps != self.horizon {
                return Err(Error::Invalid {
                    what: "cost",
                    reason: format!(
                        "is defined for {steps} steps (a tracking reference of L = {steps}), \
                         but the horizon is {}",
                        self.horizon
                    ),
                });
            }
        }
        Ok(())
    }

    /// Checks a control sequence: length `N · m`, all finite. (Solvers clamp
    /// it into the bounds.)
    pub fn check_controls(&self, us: &[f64]) -> Result<(), Error> {
        let m = self.control_dim();
        check_len("u_init", us, self.horizon.saturating_mul(m))?;
        check_finite("u_init", us)?;
        Ok(())
    }

    /// Total cost of states `xs` (`(N + 1) · n`) and controls `us` (`N · m`).
    pub fn total_cost(&self, xs: &[f64], us: &[f64]) -> Result<f64, Error> {
        let (n, m, big_n) = (self.state_dim(), self.control_dim(), self.horizon);
        // saturating: no slice is that long, so a huge horizon is a length error
        check_len("x", xs, big_n.saturating_add(1).saturating_mul(n))?;
        check_len("u", us, big_n.saturating_mul(m))?;
        let mut j = self.cost.terminal(&xs[big_n * n..(big_n + 1) * n])?;
        for k in 0..big_n {
            j += self
                .cost
                .running(&xs[k * n..(k + 1) * n], &us[k * m..(k + 1) * m], k)?;
        }
        Ok(j)
    }
}

/// A problem that borrows another's dynamics and cost (copying its initial
/// state and bounds), so that a [`Solver`](crate::Solver) — which owns its
/// problem — can be built from a reference.
impl<'a, D, C> From<&'a Problem<D, C>> for Problem<&'a D, &'a C> {
    fn from(p: &'a Problem<D, C>) -> Self {
        Problem {
            dynamics: &p.dynamics,
            cost: &p.cost,
            x0: p.x0.clone(),
            horizon: p.horizon,
            bounds: p.bounds.clone(),
            noise: p.noise.clone(),
        }
    }
}
