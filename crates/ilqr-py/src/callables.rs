//! Adapters that make Python callables a core `Dynamics`, `ContinuousDynamics`
//! or `Cost`; a vectorized Jacobian callable (`vectorized=True`) becomes the
//! core's `jacobians_along`, a vectorized cost gradient (and Hessian) the
//! core's `running_derivatives_along`, one call per linearisation. Each call attaches to the interpreter for its duration; a
//! Python exception travels through the core inside `ModelError` and is
//! re-raised unchanged by [`crate::convert::core_err`].

use std::marker::PhantomData;
use std::sync::Arc;

use ilqr_core::{
    hessians_from_gradient, hessians_from_gradient_along, BatchedDifferences, ClosedLoop,
    ContinuousDynamics, Cost, Dynamics, Hessians, ModelError, ModelResult, Noise, Scheme,
};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{real, shaped, vector};
use crate::stepped::{SharedStepped, StepContinuous};
use crate::type_name;

/// Calls `f(x, u)` (or `f(x)` when `u` is `None`, `f(x, u, k)` with the
/// step index `k`).
fn call<'py>(
    py: Python<'py>,
    f: &Py<PyAny>,
    x: &[f64],
    u: Option<&[f64]>,
    k: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let xa = PyArray1::from_slice(py, x);
    match (u, k) {
        (Some(u), Some(k)) => f.bind(py).call1((xa, PyArray1::from_slice(py, u), k)),
        (Some(u), None) => f.bind(py).call1((xa, PyArray1::from_slice(py, u))),
        (None, _) => f.bind(py).call1((xa,)),
    }
}

/// `f(x, u)` (or `f(x, u, k)`) → a vector of length `out.len()` written
/// into `out`.
fn call_vector(
    f: &Py<PyAny>,
    what: &str,
    (x, u, k): (&[f64], &[f64], Option<usize>),
    out: &mut [f64],
) -> ModelResult<()> {
    Python::attach(|py| {
        let r = call(py, f, x, Some(u), k)?;
        // the common case, a contiguous float64 vector, read in place
        if let Ok(a) = r.cast::<PyArray1<f64>>() {
            if let Ok(view) = a.try_readonly() {
                if let Ok(v) = view.as_slice() {
                    if v.len() == out.len() {
                        out.copy_from_slice(v);
                        return Ok(());
                    }
                }
            }
        }
        let v = vector(&r, what, Some(out.len()))?;
        out.copy_from_slice(&v);
        Ok::<(), PyErr>(())
    })
    .map_err(ModelError::new)
}

/// `jac(x, u)` (or `jac(x, u, k)`) → `(A, B)` with shapes (n, n) and
/// (n, m), written row-major.
fn call_jacobian(
    jac: &Py<PyAny>,
    what: &str,
    (x, u, k): (&[f64], &[f64], Option<usize>),
    a: &mut [f64],
    b: &mut [f64],
) -> ModelResult<()> {
    let (n, m) = (x.len(), u.len());
    Python::attach(|py| {
        let r = call(py, jac, x, Some(u), k)?;
        let (ra, rb) = pair(&r, what)?;
        a.copy_from_slice(&shaped(&ra, &format!("{what}[0] (A = df/dx)"), &[n, n])?);
        b.copy_from_slice(&shaped(&rb, &format!("{what}[1] (B = df/du)"), &[n, m])?);
        Ok::<(), PyErr>(())
    })
    .map_err(ModelError::new)
}

/// Names of the Jacobian callable in its two forms, for error messages.
const PER_KNOT: &str = "jacobian(x, u)";
const PER_KNOT_K: &str = "jacobian(x, u, k)";
const ALONG: &str = "jacobian(xs, us)";

/// `jac(xs, us)` with `xs` (K, n) and `us` (K, m), the states and controls
/// of K knots → `(A, B)` of shapes (K, n, n) and (K, n, m), written knot
/// after knot: one Python call for all knots of a linearisation.
fn call_jacobians_along(
    jac: &Py<PyAny>,
    (n, m): (usize, usize),
    xs: &[f64],
    us: &[f64],
    a: &mut [f64],
    b: &mut [f64],
) -> ModelResult<()> {
    let knots = xs.len().checked_div(n).unwrap_or(0);
    if [
        (xs.len(), n),
        (us.len(), m),
        (a.len(), n * n),
        (b.len(), n * m),
    ]
    .iter()
    .any(|&(len, per)| knots.checked_mul(per) != Some(len))
    {
        return Err(ModelError::msg(format!(
            "{ALONG}: slices of inconsistent lengths for n = {n}, m = {m}"
        )));
    }
    Python::attach(|py| {
        let xa = PyArray1::from_slice(py, xs).reshape([knots, n])?;
        let ua = PyArray1::from_slice(py, us).reshape([knots, m])?;
        let r = jac.bind(py).call1((xa, ua))?;
        let (ra, rb) = pair(&r, ALONG)?;
        a.copy_from_slice(&shaped(
            &ra,
            &format!("{ALONG}[0] (A = df/dx at every knot)"),
            &[knots, n, n],
        )?);
        b.copy_from_slice(&shaped(
            &rb,
            &format!("{ALONG}[1] (B = df/du at every knot)"),
            &[knots, n, m],
        )?);
        Ok::<(), PyErr>(())
    })
    .map_err(ModelError::new)
}

/// A Jacobian callable's result as the pair `(A, B)`.
fn pair<'py>(
    r: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    r.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "{what} must return a pair (A, B) of arrays, got {}",
            type_name(r)
        ))
    })
}

/// The kind of a [`PyCallable`]: `f(x, u)` (or `f(x, u, k)`) is the next
/// state.
pub(crate) struct Discrete;
/// The kind of a [`PyCallable`]: `f(x, u)` (or `f(x, u, k)`, a
/// [`StepContinuous`]) is ẋ.
pub(crate) struct Continuous;

impl Discrete {
    /// Whether the kind is discrete.
    pub const DISCRETE: bool = true;

    /// Discrete dynamics take the step in the core's `Dynamics`: never a
    /// [`StepContinuous`].
    pub fn stepped(
        _py: Python<'_>,
        _f: &Py<PyAny>,
        _jacobian: Option<&Py<PyAny>>,
        _dims: (usize, usize),
        _takes_k: (bool, bool),
    ) -> Option<SharedStepped> {
        None
    }
}

impl Continuous {
    /// Whether the kind is discrete.
    pub const DISCRETE: bool = false;

    /// The time-dependent dynamics of `f(x, u, k)` (with a per-knot
    /// `jacobian(x, u[, k])`) if `f` takes the step (`takes_k.0`; `takes_k.1`:
    /// whether the Jacobian does).
    pub fn stepped(
        py: Python<'_>,
        f: &Py<PyAny>,
        jacobian: Option<&Py<PyAny>>,
        (n, m): (usize, usize),
        (f_takes_k, jacobian_takes_k): (bool, bool),
    ) -> Option<SharedStepped> {
        if !f_takes_k {
            return None;
        }
        let base = PyCallable::<Continuous>::new(f.clone_ref(py), n, m, true);
        Some(match jacobian {
            Some(j) => Arc::new(WithJacobian {
                base,
                jac: PerKnot {
                    jac: j.clone_ref(py),
                    takes_k: jacobian_takes_k,
                },
            }),
            None => Arc::new(base),
        })
    }
}

/// A Python callable `f(x, u)` of a system of `n` states and `m` controls,
/// [`Discrete`] (a core `Dynamics`, also `f(x, u, k)` with the step index
/// if `takes_k`) or [`Continuous`] (a core `ContinuousDynamics`); Jacobians
/// by the core's finite differences.
pub(crate) struct PyCallable<K> {
    f: Py<PyAny>,
    n: usize,
    m: usize,
    takes_k: bool,
    kind: PhantomData<K>,
}

impl<K> PyCallable<K> {
    pub fn new(f: Py<PyAny>, n: usize, m: usize, takes_k: bool) -> Self {
        Self {
            f,
            n,
            m,
            takes_k,
            kind: PhantomData,
        }
    }

    /// `f(x, u)` (or `f(x, u, k)`) into `out`.
    fn eval(&self, x: &[f64], u: &[f64], k: usize, out: &mut [f64]) -> ModelResult<()> {
        let (what, k) = match self.takes_k {
            true => ("dynamics f(x, u, k)", Some(k)),
            false => ("dynamics f(x, u)", None),
        };
        call_vector(&self.f, what, (x, u, k), out)
    }
}

/// A [`PyCallable`] with a Jacobian callable: [`PerKnot`] or
/// [`VectorizedJacobian`].
pub(crate) struct WithJacobian<K, J> {
    pub base: PyCallable<K>,
    pub jac: J,
}

/// A `jacobian(x, u) -> (A, B)` callable (`jacobian(x, u, k)` with the
/// step index if `takes_k`), called once per knot.
pub(crate) struct PerKnot {
    pub jac: Py<PyAny>,
    pub takes_k: bool,
}

impl PerKnot {
    fn at_knot(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        match self.takes_k {
            true => call_jacobian(&self.jac, PER_KNOT_K, (x, u, Some(k)), a, b),
            false => call_jacobian(&self.jac, PER_KNOT, (x, u, None), a, b),
        }
    }
}

/// A vectorized `jacobian(xs, us) -> (A, B)` callable of a system with `n`
/// states and `m` controls: called once for all knots of a linearisation
/// (and with one row where a single knot is asked for), and once more for
/// the perturbed points of every knot that the second-order terms' finite
/// differences need ([`BatchedDifferences`]).
pub(crate) struct VectorizedJacobian {
    jac: Py<PyAny>,
    dims: (usize, usize),
    second: BatchedDifferences,
}

impl VectorizedJacobian {
    pub fn new(jac: Py<PyAny>, n: usize, m: usize) -> Self {
        let second = BatchedDifferences::new(n, n, m);
        Self {
            jac,
            dims: (n, m),
            second,
        }
    }

    /// The Jacobians at the points `xs`, `us` (one call, a row per point).
    fn at(&self, xs: &[f64], us: &[f64], a: &mut [f64], b: &mut [f64]) -> ModelResult<()> {
        call_jacobians_along(&self.jac, self.dims, xs, us, a, b)
    }

    /// The Jacobians at one knot (a call with one row).
    fn at_knot(
        &self,
        x: &[f64],
        u: &[f64],
        _k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        self.at(x, u, a, b)
    }

    /// The Jacobians at the knots of a linearisation, remembered for
    /// [`second_derivatives`](Self::second_derivatives).
    fn along(&self, xs: &[f64], us: &[f64], a: &mut [f64], b: &mut [f64]) -> ModelResult<()> {
        self.second.remember(xs, us);
        self.at(xs, us, a, b)
    }

    /// The finite-difference second derivatives of `w · f` at `(x, u)`.
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        let jac = |xs: &[f64], us: &[f64], a: &mut [f64], b: &mut [f64]| self.at(xs, us, a, b);
        self.second.second_derivatives(x, u, w, jac, out)
    }
}

/// The dimensions of a [`PyCallable`] (`dims!()`) or of a [`WithJacobian`]
/// (`dims!(base)`: its base's), in an impl of a core trait.
macro_rules! dims {
    ($($base:ident)?) => {
        fn state_dim(&self) -> usize {
            self$(.$base)?.n
        }
        fn control_dim(&self) -> usize {
            self$(.$base)?.m
        }
    };
}

/// What every [`WithJacobian`] of a core trait (`Dynamics` or
/// `ContinuousDynamics`) shares: its base's dimensions and `f`, its
/// callable's Jacobians.
macro_rules! with_jacobian {
    (Dynamics) => {
        dims!(base);
        fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()> {
            self.base.eval(x, u, k, x_next)
        }
        fn jacobians(
            &self,
            x: &[f64],
            u: &[f64],
            k: usize,
            a: &mut [f64],
            b: &mut [f64],
        ) -> ModelResult<()> {
            self.jac.at_knot(x, u, k, a, b)
        }
    };
    (ContinuousDynamics) => {
        dims!(base);
        fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
            self.base.eval(x, u, 0, xdot)
        }
        fn jacobians(
            &self,
            x: &[f64],
            u: &[f64],
            fx: &mut [f64],
            fu: &mut [f64],
        ) -> ModelResult<()> {
            self.jac.at_knot(x, u, 0, fx, fu)
        }
    };
}

impl Dynamics for PyCallable<Discrete> {
    dims!();
    fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        self.eval(x, u, k, x_next)
    }
}

impl Dynamics for WithJacobian<Discrete, PerKnot> {
    with_jacobian!(Dynamics);
}

impl Dynamics for WithJacobian<Discrete, VectorizedJacobian> {
    with_jacobian!(Dynamics);
    fn jacobians_along(
        &self,
        _first: usize,
        xs: &[f64],
        us: &[f64],
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        self.jac.along(xs, us, a, b)
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        _k: usize,
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        self.jac.second_derivatives(x, u, w, out)
    }
}

impl ContinuousDynamics for PyCallable<Continuous> {
    dims!();
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        self.eval(x, u, 0, xdot)
    }
}

impl ContinuousDynamics for WithJacobian<Continuous, PerKnot> {
    with_jacobian!(ContinuousDynamics);
}

impl StepContinuous for PyCallable<Continuous> {
    dims!();
    fn derivative(&self, x: &[f64], u: &[f64], k: usize, xdot: &mut [f64]) -> ModelResult<()> {
        self.eval(x, u, k, xdot)
    }
    fn has_jacobians(&self) -> bool {
        false
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        _k: usize,
        _fx: &mut [f64],
        _fu: &mut [f64],
    ) -> ModelResult<()> {
        let (n, m) = (x.len(), u.len());
        Err(ModelError::msg(format!(
            "dynamics f(x, u, k) of n = {n}, m = {m}: no jacobian callable"
        )))
    }
}

impl StepContinuous for WithJacobian<Continuous, PerKnot> {
    dims!(base);
    fn derivative(&self, x: &[f64], u: &[f64], k: usize, xdot: &mut [f64]) -> ModelResult<()> {
        self.base.eval(x, u, k, xdot)
    }
    fn has_jacobians(&self) -> bool {
        true
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) -> ModelResult<()> {
        self.jac.at_knot(x, u, k, fx, fu)
    }
}

impl ContinuousDynamics for WithJacobian<Continuous, VectorizedJacobian> {
    with_jacobian!(ContinuousDynamics);
    fn jacobians_along(
        &self,
        xs: &[f64],
        us: &[f64],
        fx: &mut [f64],
        fu: &mut [f64],
    ) -> ModelResult<()> {
        self.jac.along(xs, us, fx, fu)
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        self.jac.second_derivatives(x, u, w, out)
    }
}

/// The name of a `rollout` callable, for error messages.
const ROLLOUT: &str = "rollout(x0, xs, us, feedforward, gains, alpha, lower, upper)";

/// A model with a `rollout` callable (`ilqr.ContinuousDynamics(...,
/// rollout=...)`, which `ilqr.jax` gives): each line-search trial's closed
/// loop is one Python call ([`Dynamics::closed_loop_rollout`]) instead of
/// one per knot; everything else is the model's.
pub(crate) struct WithRollout<T: ?Sized> {
    pub model: Arc<T>,
    pub rollout: Py<PyAny>,
}

/// Calls `rollout(x0, xs, us, feedforward, gains, alpha, lower, upper,
/// first=..., [dt=..., integrator=..., nq=...])` with the nominal `xs`
/// (N + 1, n), `us` (N, m), the feedforward (N, m), the gains (N, m, n) and
/// the bounds (m,) or None (and the continuous system's discretization);
/// it returns the pair `(xs, us)` of the closed loop, written into `xs`
/// and `us`.
fn call_rollout(
    rollout: &Py<PyAny>,
    (n, m): (usize, usize),
    law: &ClosedLoop<'_>,
    scheme: Option<Scheme>,
    xs: &mut [f64],
    us: &mut [f64],
) -> ModelResult<bool> {
    let steps = law.us.len().checked_div(m).unwrap_or(0);
    Python::attach(|py| {
        let array = |v: &[f64], shape: &[usize]| PyArray1::from_slice(py, v).reshape(shape);
        let (lower, upper) = match law.bounds {
            Some((lo, hi)) => (
                PyArray1::from_slice(py, lo).into_any(),
                PyArray1::from_slice(py, hi).into_any(),
            ),
            None => (py.None().into_bound(py), py.None().into_bound(py)),
        };
        let args = (
            PyArray1::from_slice(py, law.x0),
            array(law.xs, &[steps + 1, n])?,
            array(law.us, &[steps, m])?,
            array(law.feedforward, &[steps, m])?,
            array(law.gains, &[steps, m, n])?,
            law.alpha,
            lower,
            upper,
        );
        let kwargs = PyDict::new(py);
        kwargs.set_item("first", law.first)?;
        if let Some(scheme) = scheme {
            kwargs.set_item("dt", scheme.dt)?;
            kwargs.set_item("integrator", scheme.integrator.name())?;
            kwargs.set_item("nq", scheme.nq)?;
        }
        let r = rollout.bind(py).call(args, Some(&kwargs))?;
        let (rx, ru): (Bound<'_, PyAny>, Bound<'_, PyAny>) = r.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "{ROLLOUT} must return a pair (xs, us) of arrays, got {}",
                type_name(&r)
            ))
        })?;
        xs.copy_from_slice(&shaped(
            &rx,
            &format!("{ROLLOUT}[0] (the states)"),
            &[steps + 1, n],
        )?);
        us.copy_from_slice(&shaped(
            &ru,
            &format!("{ROLLOUT}[1] (the controls)"),
            &[steps, m],
        )?);
        Ok::<bool, PyErr>(true)
    })
    .map_err(ModelError::new)
}

impl Dynamics for WithRollout<dyn Dynamics + Send + Sync> {
    fn state_dim(&self) -> usize {
        self.model.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.model.control_dim()
    }
    fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        self.model.step(x, u, k, x_next)
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        self.model.jacobians(x, u, k, a, b)
    }
    fn jacobians_along(
        &self,
        first: usize,
        xs: &[f64],
        us: &[f64],
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        self.model.jacobians_along(first, xs, us, a, b)
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        self.model.second_derivatives(x, u, k, w, out)
    }
    fn closed_loop_rollout(
        &self,
        law: &ClosedLoop<'_>,
        xs: &mut [f64],
        us: &mut [f64],
    ) -> ModelResult<bool> {
        let dims = (self.state_dim(), self.control_dim());
        call_rollout(&self.rollout, dims, law, None, xs, us)
    }
}

impl ContinuousDynamics for WithRollout<dyn ContinuousDynamics + Send + Sync> {
    fn state_dim(&self) -> usize {
        self.model.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.model.control_dim()
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        self.model.derivative(x, u, xdot)
    }
    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
        self.model.jacobians(x, u, fx, fu)
    }
    fn jacobians_along(
        &self,
        xs: &[f64],
        us: &[f64],
        fx: &mut [f64],
        fu: &mut [f64],
    ) -> ModelResult<()> {
        self.model.jacobians_along(xs, us, fx, fu)
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        self.model.second_derivatives(x, u, w, out)
    }
    fn closed_loop_rollout(
        &self,
        scheme: Scheme,
        law: &ClosedLoop<'_>,
        xs: &mut [f64],
        us: &mut [f64],
    ) -> ModelResult<bool> {
        let dims = (self.state_dim(), self.control_dim());
        call_rollout(&self.rollout, dims, law, Some(scheme), xs, us)
    }
}

/// A Python callable of the running cost, with how it is called: with the
/// step index as a third argument or not ([`takes_index`]), and its name in
/// that form for error messages (`cost gradient(x, u, k)`).
pub(crate) struct Callback {
    f: Py<PyAny>,
    takes_k: bool,
    name: String,
}

impl Callback {
    /// `f`, named `what` (`running`, `gradient`, `hessian`), called with
    /// `(x, u)` or, `vectorized`, `(xs, us)`, plus the index if it takes one.
    pub fn new(f: &Bound<'_, PyAny>, what: &str, vectorized: bool) -> Self {
        let takes_k = takes_index(f);
        let args = match (vectorized, takes_k) {
            (false, false) => "x, u",
            (false, true) => "x, u, k",
            (true, false) => "xs, us",
            (true, true) => "xs, us, ks",
        };
        Self {
            f: f.clone().unbind(),
            takes_k,
            name: format!("{what}({args})"),
        }
    }

    pub fn clone_ref(&self, py: Python<'_>) -> Self {
        Self {
            f: self.f.clone_ref(py),
            takes_k: self.takes_k,
            name: self.name.clone(),
        }
    }

    /// The callable as given.
    pub fn callable(&self) -> &Py<PyAny> {
        &self.f
    }

    /// How it is called: `running(x, u, k)`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether it is called with the step index.
    pub fn takes_k(&self) -> bool {
        self.takes_k
    }

    /// `f(x, u)` or `f(x, u, k)` at one knot.
    fn at<'py>(
        &self,
        py: Python<'py>,
        x: &[f64],
        u: &[f64],
        k: usize,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (xa, ua) = (PyArray1::from_slice(py, x), PyArray1::from_slice(py, u));
        if self.takes_k {
            self.f.bind(py).call1((xa, ua, k))
        } else {
            self.f.bind(py).call1((xa, ua))
        }
    }

    /// `f(xs, us)` or `f(xs, us, ks)` at the rows of `xs` ((rows, n)) and
    /// `us` ((rows, m)), row `r` at the knot `first + r / per`.
    #[allow(clippy::too_many_arguments)]
    fn along<'py>(
        &self,
        py: Python<'py>,
        (n, m): (usize, usize),
        first: usize,
        per: usize,
        xs: &[f64],
        us: &[f64],
    ) -> PyResult<Bound<'py, PyAny>> {
        let rows = us.len().checked_div(m).unwrap_or(0);
        let xa = PyArray1::from_slice(py, xs).reshape([rows, n])?;
        let ua = PyArray1::from_slice(py, us).reshape([rows, m])?;
        if self.takes_k {
            let ks: Vec<i64> = (0..rows)
                .map(|r| i64::try_from(first + r / per.max(1)).unwrap_or(i64::MAX))
                .collect();
            self.f.bind(py).call1((xa, ua, PyArray1::from_vec(py, ks)))
        } else {
            self.f.bind(py).call1((xa, ua))
        }
    }
}

/// Whether the callable `f` takes the step index: whether its signature
/// (`inspect.signature`) requires at least three positional arguments
/// (positional parameters without a default). A signature that cannot be
/// read, a third parameter with a default (`lambda x, u, w=w: …`) or
/// `*args` alone past two say no.
pub(crate) fn takes_index(f: &Bound<'_, PyAny>) -> bool {
    takes_index_after(f, 2)
}

/// Whether the callable `f` takes the step index after `fixed` positional
/// arguments (`x, u`, and `params` when it has parameters): whether its
/// signature requires more than `fixed`, as [`takes_index`] reads it.
pub(crate) fn takes_index_after(f: &Bound<'_, PyAny>, fixed: usize) -> bool {
    let required = || -> PyResult<usize> {
        let py = f.py();
        let inspect = py.import("inspect")?;
        let empty = inspect.getattr("Parameter")?.getattr("empty")?;
        let signature = inspect.getattr("signature")?.call1((f,))?;
        let mut count = 0;
        for p in signature
            .getattr("parameters")?
            .call_method0("values")?
            .try_iter()?
        {
            let p = p?;
            let kind: String = p.getattr("kind")?.getattr("name")?.extract()?;
            let positional = kind == "POSITIONAL_ONLY" || kind == "POSITIONAL_OR_KEYWORD";
            if positional && p.getattr("default")?.is(&empty) {
                count += 1;
            }
        }
        Ok(count)
    };
    required().is_ok_and(|count| count > fixed)
}

/// A callable of the dynamics' parameters: `f` called with the parameter
/// vector `params` (a read-only array) as its third argument,
/// `f(x, u, params, *rest)`, so that the adapters call it as they call any
/// `f(x, u, *rest)`.
#[pyclass(frozen, name = "_WithParams", module = "ilqr._ilqr")]
pub(crate) struct WithParams {
    f: Py<PyAny>,
    params: Py<PyAny>,
}

impl WithParams {
    /// `f` with `params` bound as its third argument.
    pub(crate) fn new(f: Py<PyAny>, params: Py<PyAny>) -> Self {
        Self { f, params }
    }
}

#[pymethods]
impl WithParams {
    #[pyo3(signature = (*args))]
    fn __call__(&self, py: Python<'_>, args: &Bound<'_, PyTuple>) -> PyResult<Py<PyAny>> {
        let mut all: Vec<Bound<'_, PyAny>> = args.iter().collect();
        all.insert(all.len().min(2), self.params.bind(py).clone());
        self.f.call1(py, PyTuple::new(py, all)?)
    }
}

/// A callable's result as a tuple (or list) of the parts `names`.
fn parts<'py>(
    r: &Bound<'py, PyAny>,
    what: &str,
    names: &[&str],
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let fail = || {
        PyTypeError::new_err(format!(
            "{what} must return a tuple ({}) of arrays, got {}",
            names.join(", "),
            type_name(r)
        ))
    };
    let parts: Vec<Bound<'py, PyAny>> = if let Ok(t) = r.cast::<pyo3::types::PyTuple>() {
        t.iter().collect()
    } else if let Ok(l) = r.cast::<pyo3::types::PyList>() {
        l.iter().collect()
    } else {
        return Err(fail());
    };
    if parts.len() != names.len() {
        return Err(fail());
    }
    Ok(parts)
}

/// Writes `part` (of `shape`) into `out`; `None` writes zeros if
/// `none_is_zero`.
fn read_part(
    part: &Bound<'_, PyAny>,
    what: &str,
    shape: &[usize],
    none_is_zero: bool,
    out: &mut [f64],
) -> PyResult<()> {
    if none_is_zero && part.is_none() {
        out.fill(0.0);
        return Ok(());
    }
    out.copy_from_slice(&shaped(part, what, shape)?);
    Ok(())
}

/// A cost given by Python callables: `running(x, u[, k]) -> float` and
/// `terminal(x) -> float`, with optional derivative callables — the
/// running cost's `gradient` (and `hessian`), per knot or, `vectorized`,
/// for all knots at once, and the terminal cost's `terminal_gradient` (and
/// `terminal_hessian`). Without a gradient the derivatives are the core's
/// finite differences of the values, without a Hessian differences of the
/// gradient ([`hessians_from_gradient`]).
pub(crate) struct PyCallableCost {
    pub n: usize,
    pub m: usize,
    pub running: Callback,
    pub terminal: Py<PyAny>,
    pub gradient: Option<Callback>,
    pub hessian: Option<Callback>,
    pub terminal_gradient: Option<Py<PyAny>>,
    pub terminal_hessian: Option<Py<PyAny>>,
    pub vectorized: bool,
    /// `total(xs, us, first) -> float`, a whole trajectory's cost in one call.
    pub total: Option<Py<PyAny>>,
}

/// The values of a [`PyCallableCost`] alone: the core's finite-difference
/// derivatives of them (the trait's defaults).
struct Values<'a>(&'a PyCallableCost);

impl Cost for Values<'_> {
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        self.0.running(x, u, k)
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        self.0.terminal(x)
    }
}

fn call_scalar(
    what: &str,
    f: impl FnOnce(Python<'_>) -> PyResult<Bound<'_, PyAny>>,
) -> ModelResult<f64> {
    Python::attach(|py| {
        let r = f(py)?;
        real(&r, what).map_err(|e| {
            PyTypeError::new_err(format!(
                "{what} must return a real number, got {}: {e}",
                type_name(&r)
            ))
        })
    })
    .map_err(ModelError::new)
}

impl PyCallableCost {
    /// `gradient` at the rows `xs`, `us` (row `r` at knot `first + r /
    /// per`; one knot if not vectorized) into `gx`, `gu`.
    #[allow(clippy::too_many_arguments)]
    fn gradient_rows(
        &self,
        gradient: &Callback,
        first: usize,
        per: usize,
        xs: &[f64],
        us: &[f64],
        gx: &mut [f64],
        gu: &mut [f64],
    ) -> ModelResult<()> {
        let (n, m) = (self.n, self.m);
        let rows = us.len().checked_div(m).unwrap_or(0);
        let what = format!("cost {}", gradient.name());
        Python::attach(|py| {
            let (r, shape_x, shape_u) = if self.vectorized {
                let r = gradient.along(py, (n, m), first, per, xs, us)?;
                (r, vec![rows, n], vec![rows, m])
            } else {
                (gradient.at(py, xs, us, first)?, vec![n], vec![m])
            };
            let p = parts(&r, &what, &["l_x", "l_u"])?;
            read_part(&p[0], &format!("{what}[0] (l_x)"), &shape_x, false, gx)?;
            read_part(&p[1], &format!("{what}[1] (l_u)"), &shape_u, false, gu)?;
            Ok::<(), PyErr>(())
        })
        .map_err(ModelError::new)
    }

    /// `hessian` at the knots `xs`, `us` from `first` (one if not
    /// vectorized) into `hess`.
    fn hessian_rows(
        &self,
        hessian: &Callback,
        first: usize,
        xs: &[f64],
        us: &[f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        let (n, m) = (self.n, self.m);
        let knots = us.len().checked_div(m).unwrap_or(0);
        let what = format!("cost {}", hessian.name());
        Python::attach(|py| {
            let (r, lead) = if self.vectorized {
                (hessian.along(py, (n, m), first, 1, xs, us)?, vec![knots])
            } else {
                (hessian.at(py, xs, us, first)?, vec![])
            };
            let shape = |dims: [usize; 2]| [&lead[..], &dims[..]].concat();
            let p = parts(&r, &what, &["l_xx", "l_uu", "l_ux"])?;
            read_part(
                &p[0],
                &format!("{what}[0] (l_xx)"),
                &shape([n, n]),
                true,
                hess.xx,
            )?;
            read_part(
                &p[1],
                &format!("{what}[1] (l_uu)"),
                &shape([m, m]),
                true,
                hess.uu,
            )?;
            read_part(
                &p[2],
                &format!("{what}[2] (l_ux)"),
                &shape([m, n]),
                true,
                hess.ux,
            )?;
            Ok::<(), PyErr>(())
        })
        .map_err(ModelError::new)
    }

    /// `terminal_gradient(x)` into `vx`.
    fn terminal_gradient_at(&self, f: &Py<PyAny>, x: &[f64], vx: &mut [f64]) -> ModelResult<()> {
        let what = "cost terminal_gradient(x)";
        Python::attach(|py| {
            let r = call(py, f, x, None, None)?;
            read_part(&r, what, &[self.n], false, vx)
        })
        .map_err(ModelError::new)
    }
}

impl Cost for PyCallableCost {
    fn trajectory_cost(&self, first: usize, xs: &[f64], us: &[f64]) -> ModelResult<Option<f64>> {
        let Some(total) = &self.total else {
            return Ok(None);
        };
        let (n, m) = (self.n, self.m);
        let steps = us.len().checked_div(m).unwrap_or(0);
        call_scalar("cost total(xs, us, first)", |py| {
            let xa = PyArray1::from_slice(py, xs).reshape([steps + 1, n])?;
            let ua = PyArray1::from_slice(py, us).reshape([steps, m])?;
            total.bind(py).call1((xa, ua, first))
        })
        .map(Some)
    }
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        let what = format!("cost {}", self.running.name());
        call_scalar(&what, |py| self.running.at(py, x, u, k))
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        call_scalar("cost terminal(x)", |py| {
            call(py, &self.terminal, x, None, None)
        })
    }
    fn running_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        let Some(gradient) = &self.gradient else {
            return Values(self).running_derivatives(x, u, k, lx, lu, hess);
        };
        if self.vectorized {
            // the vectorized callables with one row
            return self.running_derivatives_along(k, x, u, lx, lu, hess);
        }
        match &self.hessian {
            Some(hessian) => {
                self.gradient_rows(gradient, k, 1, x, u, lx, lu)?;
                self.hessian_rows(hessian, k, x, u, hess)
            }
            None => {
                let g = |x: &[f64], u: &[f64], gx: &mut [f64], gu: &mut [f64]| {
                    self.gradient_rows(gradient, k, 1, x, u, gx, gu)
                };
                hessians_from_gradient(x, u, g, lx, lu, hess)
            }
        }
    }
    fn running_derivatives_along(
        &self,
        first: usize,
        xs: &[f64],
        us: &[f64],
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        let (n, m) = (self.n, self.m);
        let knots = us.len().checked_div(m).unwrap_or(0);
        if [
            (xs.len(), n),
            (us.len(), m),
            (lx.len(), n),
            (lu.len(), m),
            (hess.xx.len(), n * n),
            (hess.ux.len(), m * n),
            (hess.uu.len(), m * m),
        ]
        .iter()
        .any(|&(len, per)| knots.checked_mul(per) != Some(len))
        {
            return Err(ModelError::msg(format!(
                "cost running_derivatives_along: slices of inconsistent lengths for n = {n}, m = {m}"
            )));
        }
        let gradient = match &self.gradient {
            Some(g) if self.vectorized => g,
            // knot by knot, as the core's default
            _ => {
                for k in 0..knots {
                    self.running_derivatives(
                        &xs[k * n..(k + 1) * n],
                        &us[k * m..(k + 1) * m],
                        first + k,
                        &mut lx[k * n..(k + 1) * n],
                        &mut lu[k * m..(k + 1) * m],
                        Hessians {
                            xx: &mut hess.xx[k * n * n..(k + 1) * n * n],
                            ux: &mut hess.ux[k * m * n..(k + 1) * m * n],
                            uu: &mut hess.uu[k * m * m..(k + 1) * m * m],
                        },
                    )?;
                }
                return Ok(());
            }
        };
        match &self.hessian {
            Some(hessian) => {
                self.gradient_rows(gradient, first, 1, xs, us, lx, lu)?;
                self.hessian_rows(hessian, first, xs, us, hess)
            }
            None => {
                let rows = |f: usize,
                            per: usize,
                            xs: &[f64],
                            us: &[f64],
                            gx: &mut [f64],
                            gu: &mut [f64]| {
                    self.gradient_rows(gradient, f, per, xs, us, gx, gu)
                };
                hessians_from_gradient_along(first, xs, us, rows, lx, lu, hess)
            }
        }
    }
    fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
        let Some(gradient) = &self.terminal_gradient else {
            return Values(self).terminal_derivatives(x, vx, vxx);
        };
        match &self.terminal_hessian {
            Some(hessian) => {
                self.terminal_gradient_at(gradient, x, vx)?;
                let what = "cost terminal_hessian(x)";
                Python::attach(|py| {
                    let r = call(py, hessian, x, None, None)?;
                    read_part(&r, what, &[self.n, self.n], false, vxx)
                })
                .map_err(ModelError::new)
            }
            None => {
                let g = |x: &[f64], _: &[f64], gx: &mut [f64], _: &mut [f64]| {
                    self.terminal_gradient_at(gradient, x, gx)
                };
                let hess = Hessians {
                    xx: vxx,
                    ux: &mut [],
                    uu: &mut [],
                };
                hessians_from_gradient(x, &[], g, vx, &mut [], hess)
            }
        }
    }
}

/// `directions(x, u, k) -> (state (p, n), control (p, m))`, either part
/// `None` for zeros; control derivatives by the core's finite differences.
pub(crate) struct PyCallableNoise {
    pub directions: Py<PyAny>,
    pub n: usize,
    pub m: usize,
    pub p: usize,
}

/// Calls `f(x, u, k)` and writes the pair it returns into `first` (shape
/// `s1`) and `second` (shape `s2`); `None` for either part writes zeros.
#[allow(clippy::too_many_arguments)]
fn call_noise_pair(
    f: &Py<PyAny>,
    what: &str,
    names: [&str; 2],
    (x, u, k): (&[f64], &[f64], usize),
    first: &mut [f64],
    s1: &[usize],
    second: &mut [f64],
    s2: &[usize],
) -> ModelResult<()> {
    Python::attach(|py| {
        let r = f
            .bind(py)
            .call1((PyArray1::from_slice(py, x), PyArray1::from_slice(py, u), k))?;
        let (a, b): (Bound<'_, PyAny>, Bound<'_, PyAny>) = r.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "{what} must return a pair ({}, {}) of arrays (or None for zeros), got {}",
                names[0],
                names[1],
                type_name(&r)
            ))
        })?;
        for (part, out, shape, name) in [
            (a, &mut *first, s1, names[0]),
            (b, &mut *second, s2, names[1]),
        ] {
            if part.is_none() {
                out.fill(0.0);
            } else {
                out.copy_from_slice(&shaped(&part, &format!("{what} {name}"), shape)?);
            }
        }
        Ok::<(), PyErr>(())
    })
    .map_err(ModelError::new)
}

impl PyCallableNoise {
    fn call_directions(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        state: &mut [f64],
        control: &mut [f64],
    ) -> ModelResult<()> {
        let (n, m, p) = (self.n, self.m, self.p);
        call_noise_pair(
            &self.directions,
            "noise directions(x, u, k)",
            ["state", "control"],
            (x, u, k),
            state,
            &[p, n],
            control,
            &[p, m],
        )
    }
}

impl Noise for PyCallableNoise {
    fn state_dim(&self) -> usize {
        self.n
    }
    fn control_dim(&self) -> usize {
        self.m
    }
    fn channels(&self) -> usize {
        self.p
    }
    fn directions(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        state: &mut [f64],
        control: &mut [f64],
    ) -> ModelResult<()> {
        self.call_directions(x, u, k, state, control)
    }
}

/// [`PyCallableNoise`] with `directions_du(x, u, k) -> (state_du (p, n,
/// m), control_du (p, m, m))`.
pub(crate) struct PyCallableNoiseDu {
    pub base: PyCallableNoise,
    pub directions_du: Py<PyAny>,
}

impl Noise for PyCallableNoiseDu {
    fn state_dim(&self) -> usize {
        self.base.n
    }
    fn control_dim(&self) -> usize {
        self.base.m
    }
    fn channels(&self) -> usize {
        self.base.p
    }
    fn directions(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        state: &mut [f64],
        control: &mut [f64],
    ) -> ModelResult<()> {
        self.base.call_directions(x, u, k, state, control)
    }
    fn directions_du(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        state_du: &mut [f64],
        control_du: &mut [f64],
    ) -> ModelResult<()> {
        let (n, m, p) = (self.base.n, self.base.m, self.base.p);
        call_noise_pair(
            &self.directions_du,
            "noise directions_du(x, u, k)",
            ["state_du", "control_du"],
            (x, u, k),
            state_du,
            &[p, n, m],
            control_du,
            &[p, m, m],
        )
    }
}
