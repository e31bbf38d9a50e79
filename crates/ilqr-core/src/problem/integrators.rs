//! Discretizers: turn a [`ContinuousDynamics`] `ẋ = F(x, u)` into a
//! [`Dynamics`] `x[k+1] = f(x[k], u[k])`.
//!
//! Each discretizer's Jacobians are computed exactly from `F`'s Jacobians by
//! the chain rule, so exact model derivatives stay exact after
//! discretization.

use crate::error::{Error, ModelResult};
use crate::linalg;
use crate::problem::dynamics::{check_along, ClosedLoop, ContinuousDynamics, Dynamics, Hessians};
use crate::problem::scheme::{Integrator, Scheme};
use crate::scratch::with_scratch;

fn check_dt(dt: f64) -> Result<(), Error> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::Invalid {
            what: "dt",
            reason: format!("time step must be positive and finite, got {dt}"),
        });
    }
    Ok(())
}

/// `v *= s`, four entries at a time (which the compiler turns into SIMD
/// multiplies; the plain loop over a slice of unknown length ran one entry
/// at a time).
#[inline]
fn scale(v: &mut [f64], s: f64) {
    let mut chunks = v.chunks_exact_mut(4);
    for c in &mut chunks {
        for x in c {
            *x *= s;
        }
    }
    for x in chunks.into_remainder() {
        *x *= s;
    }
}

/// Explicit (forward) Euler, `f(x, u) = x + dt · F(x, u)`: the discretization
/// the paper's problems use (see `docs/models.md`).
///
/// ```
/// use ilqr_core::{ContinuousDynamics, Dynamics, Euler, ModelResult};
/// struct Decay;
/// impl ContinuousDynamics for Decay {
///     fn state_dim(&self) -> usize { 1 }
///     fn control_dim(&self) -> usize { 1 }
///     fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
///         xd[0] = -x[0] + u[0];
///         Ok(())
///     }
/// }
/// let f = Euler::new(Decay, 0.1).unwrap();
/// let (mut a, mut b) = ([0.0], [0.0]);
/// f.jacobians(&[1.0], &[0.0], 0, &mut a, &mut b).unwrap();
/// assert!((a[0] - 0.9).abs() < 1e-9 && (b[0] - 0.1).abs() < 1e-9);
/// ```
#[derive(Debug, Clone)]
pub struct Euler<F> {
    /// The continuous-time system.
    pub system: F,
    dt: f64,
}

impl<F: ContinuousDynamics> Euler<F> {
    /// Discretizes `system` with time step `dt` (> 0).
    pub fn new(system: F, dt: f64) -> Result<Self, Error> {
        check_dt(dt)?;
        Ok(Self { system, dt })
    }
    /// The time step.
    pub fn dt(&self) -> f64 {
        self.dt
    }
}

impl<F: ContinuousDynamics> Dynamics for Euler<F> {
    fn state_dim(&self) -> usize {
        self.system.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.system.control_dim()
    }
    fn step(&self, x: &[f64], u: &[f64], _k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        self.system.derivative(x, u, x_next)?;
        for (xn, xi) in x_next.iter_mut().zip(x) {
            *xn = xi + self.dt * *xn;
        }
        Ok(())
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        _k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        self.system.jacobians(x, u, a, b)?;
        euler_jacobians(self.dt, x.len(), a, b);
        Ok(())
    }
    /// One call of [`ContinuousDynamics::jacobians_along`] for all knots.
    fn jacobians_along(
        &self,
        _first: usize,
        xs: &[f64],
        us: &[f64],
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        continuous_along(&self.system, xs, us, a, b, |n, _, a, b| {
            euler_jacobians(self.dt, n, a, b)
        })
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        _k: usize,
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        let n = x.len();
        with_scratch(n, |wd| {
            for (s, wi) in wd.iter_mut().zip(w) {
                *s = self.dt * wi;
            }
            self.system.second_derivatives(x, u, wd, out)
        })
    }
    fn closed_loop_rollout(
        &self,
        law: &ClosedLoop<'_>,
        xs: &mut [f64],
        us: &mut [f64],
    ) -> ModelResult<bool> {
        let scheme = Scheme {
            integrator: Integrator::Euler,
            dt: self.dt,
            nq: 0,
        };
        self.system.closed_loop_rollout(scheme, law, xs, us)
    }
}

/// The system's Jacobians at every knot from one
/// [`ContinuousDynamics::jacobians_along`] call, each knot's pair then turned
/// into the discretization's by `finish(n, m, a_k, b_k)`.
fn continuous_along<F: ContinuousDynamics>(
    system: &F,
    xs: &[f64],
    us: &[f64],
    a: &mut [f64],
    b: &mut [f64],
    mut finish: impl FnMut(usize, usize, &mut [f64], &mut [f64]),
) -> ModelResult<()> {
    let (n, m) = (system.state_dim(), system.control_dim());
    let knots = check_along(n, m, xs, us, a, b)?;
    system.jacobians_along(xs, us, a, b)?;
    for k in 0..knots {
        let ak = &mut a[k * n * n..(k + 1) * n * n];
        finish(n, m, ak, &mut b[k * n * m..(k + 1) * n * m]);
    }
    Ok(())
}

/// `A = I + dt F_x`, `B = dt F_u` in place of `F_x` (n × n) and `F_u`.
fn euler_jacobians(dt: f64, n: usize, a: &mut [f64], b: &mut [f64]) {
    scale(a, dt);
    scale(b, dt);
    for i in 0..n {
        a[i * n + i] += 1.0;
    }
}

/// Classic fourth-order Runge–Kutta with the control held over the step.
///
/// Its Jacobians evaluate the system's at the four stage points of each
/// knot, which depend on the stages before: [`Dynamics::jacobians_along`]
/// is the knot-by-knot default here.
///
/// ```
/// use ilqr_core::{ContinuousDynamics, Dynamics, ModelResult, Rk4};
/// struct Decay;
/// impl ContinuousDynamics for Decay {
///     fn state_dim(&self) -> usize { 1 }
///     fn control_dim(&self) -> usize { 1 }
///     fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
///         xd[0] = -x[0] + u[0];
///         Ok(())
///     }
/// }
/// let f = Rk4::new(Decay, 0.1).unwrap();
/// let mut next = [0.0];
/// f.step(&[1.0], &[0.0], 0, &mut next).unwrap();
/// assert!((next[0] - (-0.1f64).exp()).abs() < 1e-6);
/// ```
#[derive(Debug, Clone)]
pub struct Rk4<F> {
    /// The continuous-time system.
    pub system: F,
    dt: f64,
}

impl<F: ContinuousDynamics> Rk4<F> {
    /// Discretizes `system` with time step `dt` (> 0).
    pub fn new(system: F, dt: f64) -> Result<Self, Error> {
        check_dt(dt)?;
        Ok(Self { system, dt })
    }
    /// The time step.
    pub fn dt(&self) -> f64 {
        self.dt
    }
}

/// Stage offsets and weights of RK4.
const RK4_C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
const RK4_W: [f64; 4] = [1.0 / 6.0, 2.0 / 6.0, 2.0 / 6.0, 1.0 / 6.0];

impl<F: ContinuousDynamics> Dynamics for Rk4<F> {
    fn state_dim(&self) -> usize {
        self.system.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.system.control_dim()
    }
    fn step(&self, x: &[f64], u: &[f64], _k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        let n = x.len();
        let dt = self.dt;
        with_scratch(2 * n, |s| {
            let (stage, kk) = s.split_at_mut(n);
            x_next.copy_from_slice(x);
            stage.copy_from_slice(x);
            for i in 0..4 {
                self.system.derivative(stage, u, kk)?;
                for j in 0..n {
                    x_next[j] += dt * RK4_W[i] * kk[j];
                    if i < 3 {
                        stage[j] = x[j] + RK4_C[i + 1] * dt * kk[j];
                    }
                }
            }
            Ok(())
        })
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        _k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        let (n, m) = (x.len(), u.len());
        let dt = self.dt;
        with_scratch(3 * n * n + 3 * n * m + 2 * n, |s| {
            let (fx, s) = s.split_at_mut(n * n);
            let (fu, s) = s.split_at_mut(n * m);
            let (dsx, s) = s.split_at_mut(n * n);
            let (dsu, s) = s.split_at_mut(n * m);
            let (jx, s) = s.split_at_mut(n * n);
            let (ju, s) = s.split_at_mut(n * m);
            let (stage, kk) = s.split_at_mut(n);
            linalg::set_identity(a, n);
            b.fill(0.0);
            stage.copy_from_slice(x);
            for i in 0..4 {
                self.system.derivative(stage, u, kk)?;
                self.system.jacobians(stage, u, fx, fu)?;
                if i == 0 {
                    // dS1/dx = I, dS1/du = 0
                    jx.copy_from_slice(fx);
                    ju.copy_from_slice(fu);
                } else {
                    // J = Fx(S_i) dS_i + [0 | Fu(S_i)]
                    linalg::matmul(jx, fx, dsx, n, n, n);
                    linalg::matmul(ju, fx, dsu, n, n, m);
                    for (j, f) in ju.iter_mut().zip(fu.iter()) {
                        *j += f;
                    }
                }
                let w = dt * RK4_W[i];
                for (av, jv) in a.iter_mut().zip(jx.iter()) {
                    *av += w * jv;
                }
                for (bv, jv) in b.iter_mut().zip(ju.iter()) {
                    *bv += w * jv;
                }
                if i < 3 {
                    let c = RK4_C[i + 1] * dt;
                    for j in 0..n {
                        stage[j] = x[j] + c * kk[j];
                    }
                    for (d, jv) in dsx.iter_mut().zip(jx.iter()) {
                        *d = c * jv;
                    }
                    for j in 0..n {
                        dsx[j * n + j] += 1.0;
                    }
                    for (d, jv) in dsu.iter_mut().zip(ju.iter()) {
                        *d = c * jv;
                    }
                }
            }
            Ok(())
        })
    }
    fn closed_loop_rollout(
        &self,
        law: &ClosedLoop<'_>,
        xs: &mut [f64],
        us: &mut [f64],
    ) -> ModelResult<bool> {
        let scheme = Scheme {
            integrator: Integrator::Rk4,
            dt: self.dt,
            nq: 0,
        };
        self.system.closed_loop_rollout(scheme, law, xs, us)
    }
}

/// Semi-implicit (symplectic) Euler for mechanical states
/// `x = (q, q̇, r)` with `nq` positions, `nq` velocities and any remaining
/// states `r` (for example muscle activations):
/// `q̇[k+1] = q̇ + dt · F_q̇(x, u)`, `q[k+1] = q + dt · q̇[k+1]`,
/// `r[k+1] = r + dt · F_r(x, u)`.
///
/// This is what Crocoddyl's `IntegratedActionModelEuler` and MuJoCo do, so
/// benchmarks can solve identical problems. The position rows of `F` are
/// assumed to be `q̇` and are not evaluated.
///
/// ```
/// use ilqr_core::{ContinuousDynamics, Dynamics, ModelResult, SemiImplicitEuler};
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
/// let f = SemiImplicitEuler::new(DoubleIntegrator, 0.1, 1).unwrap();
/// let mut next = [0.0; 2];
/// f.step(&[0.0, 1.0], &[1.0], 0, &mut next).unwrap();
/// assert!((next[1] - 1.1).abs() < 1e-15 && (next[0] - 0.11).abs() < 1e-15);
/// ```
#[derive(Debug, Clone)]
pub struct SemiImplicitEuler<F> {
    /// The continuous-time system.
    pub system: F,
    dt: f64,
    nq: usize,
}

impl<F: ContinuousDynamics> SemiImplicitEuler<F> {
    /// Discretizes `system` with time step `dt` (> 0) and `nq` positions
    /// (`2 nq ≤ n`).
    pub fn new(system: F, dt: f64, nq: usize) -> Result<Self, Error> {
        check_dt(dt)?;
        if nq == 0 || 2 * nq > system.state_dim() {
            return Err(Error::Invalid {
                what: "nq",
                reason: format!(
                    "number of positions must be in 1..={} for a state of dimension {}, got {nq}",
                    system.state_dim() / 2,
                    system.state_dim()
                ),
            });
        }
        Ok(Self { system, dt, nq })
    }
    /// The time step.
    pub fn dt(&self) -> f64 {
        self.dt
    }
}

impl<F: ContinuousDynamics> Dynamics for SemiImplicitEuler<F> {
    fn state_dim(&self) -> usize {
        self.system.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.system.control_dim()
    }
    fn step(&self, x: &[f64], u: &[f64], _k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        let (nq, dt) = (self.nq, self.dt);
        self.system.derivative(x, u, x_next)?;
        for j in nq..x.len() {
            x_next[j] = x[j] + dt * x_next[j];
        }
        for j in 0..nq {
            x_next[j] = x[j] + dt * x_next[nq + j];
        }
        Ok(())
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        _k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        self.system.jacobians(x, u, a, b)?;
        self.finish_jacobians(x.len(), u.len(), a, b);
        Ok(())
    }
    /// One call of [`ContinuousDynamics::jacobians_along`] for all knots.
    fn jacobians_along(
        &self,
        _first: usize,
        xs: &[f64],
        us: &[f64],
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        continuous_along(&self.system, xs, us, a, b, |n, m, a, b| {
            self.finish_jacobians(n, m, a, b)
        })
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        _k: usize,
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        let (n, nq, dt) = (x.len(), self.nq, self.dt);
        with_scratch(n, |wd| {
            for j in 0..n {
                wd[j] = if j < nq {
                    0.0
                } else if j < 2 * nq {
                    dt * w[j] + dt * dt * w[j - nq]
                } else {
                    dt * w[j]
                };
            }
            self.system.second_derivatives(x, u, wd, out)
        })
    }
    fn closed_loop_rollout(
        &self,
        law: &ClosedLoop<'_>,
        xs: &mut [f64],
        us: &mut [f64],
    ) -> ModelResult<bool> {
        let scheme = Scheme {
            integrator: Integrator::SemiImplicitEuler,
            dt: self.dt,
            nq: self.nq,
        };
        self.system.closed_loop_rollout(scheme, law, xs, us)
    }
}

impl<F> SemiImplicitEuler<F> {
    /// The Jacobians of one step in place of the system's `F_x` (n × n)
    /// and `F_u` (n × m).
    fn finish_jacobians(&self, n: usize, m: usize, a: &mut [f64], b: &mut [f64]) {
        let (nq, dt) = (self.nq, self.dt);
        for i in nq..n {
            a[i * n..(i + 1) * n].iter_mut().for_each(|v| *v *= dt);
            a[i * n + i] += 1.0;
            b[i * m..(i + 1) * m].iter_mut().for_each(|v| *v *= dt);
        }
        // q[k+1] = q + dt q̇[k+1]: its rows are E_q + dt · (rows of q̇[k+1])
        for i in 0..nq {
            let v = nq + i;
            for j in 0..n {
                a[i * n + j] = dt * a[v * n + j];
            }
            a[i * n + i] += 1.0;
            for j in 0..m {
                b[i * m + j] = dt * b[v * m + j];
            }
        }
    }
}

impl Integrator {
    /// Discretizes `system` with time step `dt`; `nq` is the number of
    /// positions (used by [`Integrator::SemiImplicitEuler`] only).
    ///
    /// ```
    /// use ilqr_core::{ContinuousDynamics, Dynamics, Integrator, ModelResult};
    /// struct Decay;
    /// impl ContinuousDynamics for Decay {
    ///     fn state_dim(&self) -> usize { 1 }
    ///     fn control_dim(&self) -> usize { 1 }
    ///     fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
    ///         xd[0] = -x[0] + u[0];
    ///         Ok(())
    ///     }
    /// }
    /// let f = Integrator::Rk4.discretize(Decay, 0.01, 1)?;
    /// assert_eq!(f.state_dim(), 1);
    /// # Ok::<(), ilqr_core::Error>(())
    /// ```
    pub fn discretize<F: ContinuousDynamics>(
        self,
        system: F,
        dt: f64,
        nq: usize,
    ) -> Result<Discretized<F>, Error> {
        Ok(match self {
            Integrator::Euler => Discretized::Euler(Euler::new(system, dt)?),
            Integrator::Rk4 => Discretized::Rk4(Rk4::new(system, dt)?),
            Integrator::SemiImplicitEuler => {
                Discretized::SemiImplicitEuler(SemiImplicitEuler::new(system, dt, nq)?)
            }
        })
    }
}

/// A continuous model discretized by one of the [`Integrator`]s: a concrete
/// [`Dynamics`] (no dynamic dispatch).
///
/// ```
/// use ilqr_core::{Discretized, Integrator};
/// # use ilqr_core::{ContinuousDynamics, ModelResult};
/// # struct Decay;
/// # impl ContinuousDynamics for Decay {
/// #     fn state_dim(&self) -> usize { 1 }
/// #     fn control_dim(&self) -> usize { 1 }
/// #     fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
/// #         xd[0] = -x[0] + u[0];
/// #         Ok(())
/// #     }
/// # }
/// let f = Integrator::Euler.discretize(Decay, 0.01, 1)?;
/// assert!(matches!(f, Discretized::Euler(_)));
/// assert_eq!(f.dt(), 0.01);
/// # Ok::<(), ilqr_core::Error>(())
/// ```
#[derive(Debug, Clone)]
pub enum Discretized<F> {
    /// Explicit Euler.
    Euler(Euler<F>),
    /// Runge–Kutta 4.
    Rk4(Rk4<F>),
    /// Semi-implicit Euler.
    SemiImplicitEuler(SemiImplicitEuler<F>),
}

impl<F> Discretized<F> {
    /// The continuous-time system.
    pub fn system(&self) -> &F {
        match self {
            Discretized::Euler(d) => &d.system,
            Discretized::Rk4(d) => &d.system,
            Discretized::SemiImplicitEuler(d) => &d.system,
        }
    }
    /// The integrator.
    pub fn integrator(&self) -> Integrator {
        match self {
            Discretized::Euler(_) => Integrator::Euler,
            Discretized::Rk4(_) => Integrator::Rk4,
            Discretized::SemiImplicitEuler(_) => Integrator::SemiImplicitEuler,
        }
    }
}

macro_rules! dispatch {
    ($self:ident, $d:ident => $e:expr) => {
        match $self {
            Discretized::Euler($d) => $e,
            Discretized::Rk4($d) => $e,
            Discretized::SemiImplicitEuler($d) => $e,
        }
    };
}

impl<F: ContinuousDynamics> Discretized<F> {
    /// The time step.
    pub fn dt(&self) -> f64 {
        dispatch!(self, d => d.dt())
    }
}

impl<F: ContinuousDynamics> Dynamics for Discretized<F> {
    fn state_dim(&self) -> usize {
        self.system().state_dim()
    }
    fn control_dim(&self) -> usize {
        self.system().control_dim()
    }
    fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        dispatch!(self, d => d.step(x, u, k, x_next))
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        dispatch!(self, d => d.jacobians(x, u, k, a, b))
    }
    fn jacobians_along(
        &self,
        first: usize,
        xs: &[f64],
        us: &[f64],
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        dispatch!(self, d => d.jacobians_along(first, xs, us, a, b))
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        dispatch!(self, d => d.second_derivatives(x, u, k, w, out))
    }
    fn closed_loop_rollout(
        &self,
        law: &ClosedLoop<'_>,
        xs: &mut [f64],
        us: &mut [f64],
    ) -> ModelResult<bool> {
        dispatch!(self, d => d.closed_loop_rollout(law, xs, us))
    }
}
