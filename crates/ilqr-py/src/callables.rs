//! Adapters that make Python callables a core `Dynamics`, `ContinuousDynamics`
//! or `Cost`; a vectorized Jacobian callable (`vectorized=True`) becomes the
//! core's `jacobians_along`, one call per linearisation. Each call attaches to the interpreter for its duration; a
//! Python exception travels through the core inside `ModelError` and is
//! re-raised unchanged by [`crate::convert::core_err`].

use std::marker::PhantomData;

use ilqr_core::{
    BatchedDifferences, ContinuousDynamics, Cost, Dynamics, Hessians, ModelError, ModelResult,
    Noise,
};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

use crate::convert::{real, shaped, vector};
use crate::type_name;

/// Calls `f(x, u)` (or `f(x)` when `u` is `None`).
fn call<'py>(
    py: Python<'py>,
    f: &Py<PyAny>,
    x: &[f64],
    u: Option<&[f64]>,
) -> PyResult<Bound<'py, PyAny>> {
    let xa = PyArray1::from_slice(py, x);
    match u {
        Some(u) => f.bind(py).call1((xa, PyArray1::from_slice(py, u))),
        None => f.bind(py).call1((xa,)),
    }
}

/// `f(x, u)` → a vector of length `out.len()` written into `out`.
fn call_vector(
    f: &Py<PyAny>,
    what: &str,
    x: &[f64],
    u: &[f64],
    out: &mut [f64],
) -> ModelResult<()> {
    Python::attach(|py| {
        let r = call(py, f, x, Some(u))?;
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

/// `jac(x, u)` → `(A, B)` with shapes (n, n) and (n, m), written row-major.
fn call_jacobian(
    jac: &Py<PyAny>,
    what: &str,
    x: &[f64],
    u: &[f64],
    a: &mut [f64],
    b: &mut [f64],
) -> ModelResult<()> {
    let (n, m) = (x.len(), u.len());
    Python::attach(|py| {
        let r = call(py, jac, x, Some(u))?;
        let (ra, rb) = pair(&r, what)?;
        a.copy_from_slice(&shaped(&ra, &format!("{what}[0] (A = df/dx)"), &[n, n])?);
        b.copy_from_slice(&shaped(&rb, &format!("{what}[1] (B = df/du)"), &[n, m])?);
        Ok::<(), PyErr>(())
    })
    .map_err(ModelError::new)
}

/// Names of the Jacobian callable in its two forms, for error messages.
const PER_KNOT: &str = "jacobian(x, u)";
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

/// The kind of a [`PyCallable`]: `f(x, u)` is the next state.
pub(crate) struct Discrete;
/// The kind of a [`PyCallable`]: `f(x, u)` is ẋ.
pub(crate) struct Continuous;

/// A Python callable `f(x, u)` of a system of `n` states and `m` controls,
/// [`Discrete`] (a core `Dynamics`) or [`Continuous`] (a core
/// `ContinuousDynamics`); Jacobians by the core's finite differences.
pub(crate) struct PyCallable<K> {
    f: Py<PyAny>,
    n: usize,
    m: usize,
    kind: PhantomData<K>,
}

impl<K> PyCallable<K> {
    pub fn new(f: Py<PyAny>, n: usize, m: usize) -> Self {
        Self {
            f,
            n,
            m,
            kind: PhantomData,
        }
    }

    /// `f(x, u)` into `out`.
    fn eval(&self, x: &[f64], u: &[f64], out: &mut [f64]) -> ModelResult<()> {
        call_vector(&self.f, "dynamics f(x, u)", x, u, out)
    }
}

/// A [`PyCallable`] with a Jacobian callable: [`PerKnot`] or
/// [`VectorizedJacobian`].
pub(crate) struct WithJacobian<K, J> {
    pub base: PyCallable<K>,
    pub jac: J,
}

/// A `jacobian(x, u) -> (A, B)` callable, called once per knot.
pub(crate) struct PerKnot(pub Py<PyAny>);

impl PerKnot {
    fn at(&self, x: &[f64], u: &[f64], a: &mut [f64], b: &mut [f64]) -> ModelResult<()> {
        call_jacobian(&self.0, PER_KNOT, x, u, a, b)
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
        fn step(&self, x: &[f64], u: &[f64], _k: usize, x_next: &mut [f64]) -> ModelResult<()> {
            self.base.eval(x, u, x_next)
        }
        fn jacobians(
            &self,
            x: &[f64],
            u: &[f64],
            _k: usize,
            a: &mut [f64],
            b: &mut [f64],
        ) -> ModelResult<()> {
            self.jac.at(x, u, a, b)
        }
    };
    (ContinuousDynamics) => {
        dims!(base);
        fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
            self.base.eval(x, u, xdot)
        }
        fn jacobians(
            &self,
            x: &[f64],
            u: &[f64],
            fx: &mut [f64],
            fu: &mut [f64],
        ) -> ModelResult<()> {
            self.jac.at(x, u, fx, fu)
        }
    };
}

impl Dynamics for PyCallable<Discrete> {
    dims!();
    fn step(&self, x: &[f64], u: &[f64], _k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        self.eval(x, u, x_next)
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
        self.eval(x, u, xdot)
    }
}

impl ContinuousDynamics for WithJacobian<Continuous, PerKnot> {
    with_jacobian!(ContinuousDynamics);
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

/// `running(x, u) -> float` and `terminal(x) -> float`; derivatives by
/// finite differences.
pub(crate) struct PyCallableCost {
    pub running: Py<PyAny>,
    pub terminal: Py<PyAny>,
}

impl PyCallableCost {
    /// A second handle on the same callables.
    pub fn clone_ref(&self, py: Python<'_>) -> Self {
        Self {
            running: self.running.clone_ref(py),
            terminal: self.terminal.clone_ref(py),
        }
    }
}

fn call_scalar(f: &Py<PyAny>, what: &str, x: &[f64], u: Option<&[f64]>) -> ModelResult<f64> {
    Python::attach(|py| {
        let r = call(py, f, x, u)?;
        real(&r, what).map_err(|e| {
            PyTypeError::new_err(format!(
                "{what} must return a real number, got {}: {e}",
                type_name(&r)
            ))
        })
    })
    .map_err(ModelError::new)
}

impl Cost for PyCallableCost {
    fn running(&self, x: &[f64], u: &[f64], _k: usize) -> ModelResult<f64> {
        call_scalar(&self.running, "cost running(x, u)", x, Some(u))
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        call_scalar(&self.terminal, "cost terminal(x)", x, None)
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
