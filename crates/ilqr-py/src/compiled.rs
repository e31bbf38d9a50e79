//! Models compiled by numba (`ilqr.numba`): each of the user's functions
//! becomes a C function of one signature ([`CFunction`]) that the core
//! calls directly, with no Python call and without the GIL, from any
//! thread. Finite differences of compiled functions run in the core, in
//! Rust.
//!
//! `ilqr.numba` compiles a function `f` into a wrapper with the C signature
//!
//! ```text
//! int32 wrapper(const double *x, int64 n, const double *u, int64 m, int64 k,
//!               double *out1, int64 len1, double *out2, int64 len2,
//!               double *out3, int64 len3)
//! ```
//!
//! that calls `f(x, u)` (or `f(x, u, k)`, or `f(x)` for a terminal cost),
//! checks that each part of the result has the length asked for, writes it
//! flat (row-major) into the outputs and returns 0; 1 if `f` raised, 2 if a
//! part has the wrong length. A failure is reported by calling the Python
//! function itself at the same arguments: its exception reaches the caller
//! unchanged.

use ilqr_core::{
    hessians_from_gradient, ContinuousDynamics, Cost, Dynamics, Hessians, ModelError, ModelResult,
};
use std::sync::Arc;

use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::classes::{dim, SharedContinuous, SharedDynamics};
use crate::stepped::{ContinuousModel, SharedStepped, StepContinuous};
use crate::type_name;

/// The C signature of every compiled function (see the module's docs).
type RawFunction = unsafe extern "C" fn(
    *const f64,
    i64,
    *const f64,
    i64,
    i64,
    *mut f64,
    i64,
    *mut f64,
    i64,
    *mut f64,
    i64,
) -> i32;

/// A user's function compiled by numba, as `ilqr.numba` hands it over: the
/// tuple `(cfunc, rerun, name, takes_k, expected)` of numba's `CFunc`
/// object (whose code lives as long as it does), `rerun(x, u, k)`, which
/// calls the Python function it was compiled from as the compiled one
/// calls it (to raise its exception), how it is called (`"f(x, u, k)"`),
/// whether it takes the step index, and what it must return (for error
/// messages).
pub(crate) struct CFunction {
    raw: RawFunction,
    /// Keeps the compiled code alive.
    _cfunc: Py<PyAny>,
    rerun: Py<PyAny>,
    name: String,
    takes_k: bool,
    expected: String,
}

/// `len` as the C side's `int64`.
fn c_len(len: usize) -> i64 {
    i64::try_from(len).unwrap_or(i64::MAX)
}

impl CFunction {
    /// Reads `ilqr.numba`'s tuple (see [`CFunction`]), named `what` in
    /// errors. The object must be a numba `CFunc`: its address is called
    /// with the signature above, which only `ilqr.numba` guarantees.
    pub fn new(spec: &Bound<'_, PyAny>, what: &str) -> PyResult<Self> {
        let bad = || {
            PyTypeError::new_err(format!(
                "{what}: expected a function compiled by ilqr.numba, got {}",
                type_name(spec)
            ))
        };
        let t = spec.cast::<PyTuple>().map_err(|_| bad())?;
        if t.len() != 5 {
            return Err(bad());
        }
        let cfunc = t.get_item(0)?;
        let module: String = cfunc
            .get_type()
            .getattr("__module__")
            .and_then(|m| m.extract())
            .unwrap_or_default();
        if type_name(&cfunc) != "CFunc" || !module.starts_with("numba") {
            return Err(bad());
        }
        let address: usize = cfunc.getattr("address")?.extract()?;
        if address == 0 {
            return Err(bad());
        }
        // SAFETY: `address` is the entry point of numba's compiled wrapper,
        // whose signature `ilqr.numba` fixes to `RawFunction`'s; the `CFunc`
        // object kept in `_cfunc` owns the code.
        let raw = unsafe { std::mem::transmute::<usize, RawFunction>(address) };
        Ok(Self {
            raw,
            _cfunc: cfunc.unbind(),
            rerun: t.get_item(1)?.unbind(),
            name: t.get_item(2)?.extract()?,
            takes_k: t.get_item(3)?.extract()?,
            expected: t.get_item(4)?.extract()?,
        })
    }

    /// How it is called, e.g. `f(x, u, k)`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether it takes the step index.
    pub fn takes_k(&self) -> bool {
        self.takes_k
    }

    /// Calls the compiled function at `(x, u, k)` (`u` empty for a terminal
    /// cost), writing the parts of its result into `outs` (at most three).
    fn call(&self, x: &[f64], u: &[f64], k: usize, outs: &mut [&mut [f64]]) -> ModelResult<()> {
        let mut parts = [(std::ptr::null_mut::<f64>(), 0i64); 3];
        for (part, out) in parts.iter_mut().zip(outs.iter_mut()) {
            *part = (out.as_mut_ptr(), c_len(out.len()));
        }
        let [(o1, l1), (o2, l2), (o3, l3)] = parts;
        // SAFETY: every pointer is valid for the length passed beside it
        // (the outputs are distinct slices, the unused ones null with length
        // 0), and the wrapper reads and writes within those lengths only.
        let code = unsafe {
            (self.raw)(
                x.as_ptr(),
                c_len(x.len()),
                u.as_ptr(),
                c_len(u.len()),
                c_len(k),
                o1,
                l1,
                o2,
                l2,
                o3,
                l3,
            )
        };
        match code {
            0 => Ok(()),
            _ => Err(self.failure(code, x, u, k)),
        }
    }

    /// The error of a call that returned `code`: the Python function's own
    /// exception at the same arguments where it raises one.
    fn failure(&self, code: i32, x: &[f64], u: &[f64], k: usize) -> ModelError {
        if code == 2 {
            let dims = match u.len() {
                0 => format!("n = {}", x.len()),
                m => format!("n = {}, m = {m}", x.len()),
            };
            let message = format!("{} must return {} ({dims})", self.name, self.expected);
            return ModelError::new(PyValueError::new_err(message));
        }
        let raised = Python::attach(|py| {
            let (xa, ua) = (PyArray1::from_slice(py, x), PyArray1::from_slice(py, u));
            self.rerun.bind(py).call1((xa, ua, k)).err()
        });
        match raised {
            Some(e) => ModelError::new(e),
            None => ModelError::msg(format!(
                "{} raised an exception when compiled by numba (code {code}) but not when run \
                 as Python at x = {x:?}, u = {u:?}, k = {k}",
                self.name
            )),
        }
    }
}

/// Dynamics compiled by numba: `f` (the next state for
/// [`Dynamics`], ẋ for [`ContinuousDynamics`]) and optionally its
/// `jacobian` (finite differences of `f` in the core otherwise).
pub(crate) struct CompiledDynamics {
    pub n: usize,
    pub m: usize,
    pub f: CFunction,
    pub jacobian: Option<CFunction>,
}

/// [`CompiledDynamics`] without its Jacobian: the core's finite
/// differences (the traits' defaults).
struct Values<'a>(&'a CompiledDynamics);

impl Dynamics for Values<'_> {
    fn state_dim(&self) -> usize {
        self.0.n
    }
    fn control_dim(&self) -> usize {
        self.0.m
    }
    fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        self.0.f.call(x, u, k, &mut [x_next])
    }
}

impl ContinuousDynamics for Values<'_> {
    fn state_dim(&self) -> usize {
        self.0.n
    }
    fn control_dim(&self) -> usize {
        self.0.m
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        self.0.f.call(x, u, 0, &mut [xdot])
    }
}

impl Dynamics for CompiledDynamics {
    fn state_dim(&self) -> usize {
        self.n
    }
    fn control_dim(&self) -> usize {
        self.m
    }
    fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        self.f.call(x, u, k, &mut [x_next])
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        match &self.jacobian {
            Some(j) => j.call(x, u, k, &mut [a, b]),
            None => Dynamics::jacobians(&Values(self), x, u, k, a, b),
        }
    }
}

impl StepContinuous for CompiledDynamics {
    fn state_dim(&self) -> usize {
        self.n
    }
    fn control_dim(&self) -> usize {
        self.m
    }
    fn derivative(&self, x: &[f64], u: &[f64], k: usize, xdot: &mut [f64]) -> ModelResult<()> {
        self.f.call(x, u, k, &mut [xdot])
    }
    fn has_jacobians(&self) -> bool {
        self.jacobian.is_some()
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) -> ModelResult<()> {
        match &self.jacobian {
            Some(j) => j.call(x, u, k, &mut [fx, fu]),
            None => Err(ModelError::msg(format!("{}: no jacobian", self.f.name()))),
        }
    }
}

impl ContinuousDynamics for CompiledDynamics {
    fn state_dim(&self) -> usize {
        self.n
    }
    fn control_dim(&self) -> usize {
        self.m
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        self.f.call(x, u, 0, &mut [xdot])
    }
    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
        match &self.jacobian {
            Some(j) => j.call(x, u, 0, &mut [fx, fu]),
            None => ContinuousDynamics::jacobians(&Values(self), x, u, fx, fu),
        }
    }
}

/// A cost compiled by numba: `running(x, u[, k])` and `terminal(x)`, with
/// optional derivatives as `ilqr.Cost` takes them (the running cost's
/// `gradient` → `(l_x, l_u)` and `hessian` → `(l_xx, l_uu, l_ux)`, the
/// terminal cost's `terminal_gradient` and `terminal_hessian`); what is not
/// given is finite-differenced in the core.
pub(crate) struct CompiledCost {
    pub running: CFunction,
    pub terminal: CFunction,
    pub gradient: Option<CFunction>,
    pub hessian: Option<CFunction>,
    pub terminal_gradient: Option<CFunction>,
    pub terminal_hessian: Option<CFunction>,
}

/// The values of a [`CompiledCost`] alone: the core's finite-difference
/// derivatives of them (the trait's defaults).
struct CostValues<'a>(&'a CompiledCost);

impl Cost for CostValues<'_> {
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        self.0.running(x, u, k)
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        self.0.terminal(x)
    }
}

impl Cost for CompiledCost {
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        let mut value = [0.0];
        self.running.call(x, u, k, &mut [&mut value])?;
        Ok(value[0])
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        let mut value = [0.0];
        self.terminal.call(x, &[], 0, &mut [&mut value])?;
        Ok(value[0])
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
            return CostValues(self).running_derivatives(x, u, k, lx, lu, hess);
        };
        match &self.hessian {
            Some(hessian) => {
                gradient.call(x, u, k, &mut [lx, lu])?;
                hessian.call(x, u, k, &mut [hess.xx, hess.uu, hess.ux])
            }
            None => {
                let g = |x: &[f64], u: &[f64], gx: &mut [f64], gu: &mut [f64]| {
                    gradient.call(x, u, k, &mut [gx, gu])
                };
                hessians_from_gradient(x, u, g, lx, lu, hess)
            }
        }
    }
    fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
        let Some(gradient) = &self.terminal_gradient else {
            return CostValues(self).terminal_derivatives(x, vx, vxx);
        };
        match &self.terminal_hessian {
            Some(hessian) => {
                gradient.call(x, &[], 0, &mut [vx])?;
                hessian.call(x, &[], 0, &mut [vxx])
            }
            None => {
                let g = |x: &[f64], _: &[f64], gx: &mut [f64], _: &mut [f64]| {
                    gradient.call(x, &[], 0, &mut [gx])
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

/// `obj` read as an optional compiled function named `what` (None is None).
fn optional(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Option<CFunction>> {
    obj.filter(|o| !o.is_none())
        .map(|o| CFunction::new(o, what))
        .transpose()
}

/// The Python class of compiled dynamics, `CompiledDiscreteDynamics` or
/// `CompiledContinuousDynamics` (whose extra argument `nq` is given as
/// `+ nq`): the base classes of `ilqr.numba`'s, which compile the user's
/// functions and pass them on; they differ only in the core trait their
/// [`CompiledDynamics`] is shared as.
macro_rules! compiled_dynamics_class {
    (
        $(#[$doc:meta])*
        $class:ident = $name:literal, $shared:ty $(, + $nq:ident)?
    ) => {
        $(#[$doc])*
        #[pyclass(frozen, subclass, name = $name, module = "ilqr._ilqr")]
        pub struct $class {
            pub(crate) inner: $shared,
            /// The time-dependent dynamics of `f(x, u, k)` (continuous).
            // read by the continuous class only (discrete `Dynamics` take the step)
            #[allow(dead_code)]
            stepped: Option<SharedStepped>,
            n: usize,
            m: usize,
            $($nq: Option<usize>,)?
        }

        #[pymethods]
        impl $class {
            #[new]
            #[pyo3(signature = (f, state_dim, control_dim, jacobian=None $(, $nq=None)?))]
            fn new(
                f: &Bound<'_, PyAny>,
                state_dim: &Bound<'_, PyAny>,
                control_dim: &Bound<'_, PyAny>,
                jacobian: Option<&Bound<'_, PyAny>>,
                $($nq: Option<&Bound<'_, PyAny>>,)?
            ) -> PyResult<Self> {
                let (n, m) = (dim(state_dim, "state_dim")?, dim(control_dim, "control_dim")?);
                $(let $nq = $nq.filter(|q| !q.is_none()).map(|q| dim(q, "nq")).transpose()?;)?
                let dynamics = CompiledDynamics {
                    n,
                    m,
                    f: CFunction::new(f, "f")?,
                    jacobian: optional(jacobian, "jacobian")?,
                };
                let dynamics = Arc::new(dynamics);
                let stepped: Option<SharedStepped> = match dynamics.f.takes_k() {
                    true => Some(dynamics.clone()),
                    false => None,
                };
                Ok(Self { inner: dynamics, stepped, n, m $(, $nq)? })
            }
            /// State dimension n.
            #[getter]
            fn state_dim(&self) -> usize {
                self.n
            }
            /// Control dimension m.
            #[getter]
            fn control_dim(&self) -> usize {
                self.m
            }
        }
    };
}

compiled_dynamics_class! {
    /// Discrete dynamics compiled by numba: the base class of
    /// `ilqr.numba.DiscreteDynamics`, which compiles the functions it is
    /// given (not for direct use).
    PyCompiledDiscrete = "CompiledDiscreteDynamics", SharedDynamics
}

compiled_dynamics_class! {
    /// Continuous dynamics compiled by numba: the base class of
    /// `ilqr.numba.ContinuousDynamics`, which compiles the functions it is
    /// given (not for direct use).
    PyCompiledContinuous = "CompiledContinuousDynamics", SharedContinuous, + nq
}

impl PyCompiledContinuous {
    /// The number of positions, if given.
    pub(crate) fn nq(&self) -> Option<usize> {
        self.nq
    }

    /// The dynamics, time-dependent if `f` takes the step.
    pub(crate) fn model(&self) -> ContinuousModel {
        match &self.stepped {
            Some(s) => ContinuousModel::Stepped(s.clone()),
            None => ContinuousModel::Invariant(self.inner.clone()),
        }
    }
}

/// A cost compiled by numba: the base class of `ilqr.numba.Cost`, which
/// compiles the functions it is given (not for direct use).
#[pyclass(frozen, subclass, name = "CompiledCost", module = "ilqr._ilqr")]
pub struct PyCompiledCost {
    pub(crate) inner: Arc<CompiledCost>,
}

#[pymethods]
impl PyCompiledCost {
    #[new]
    #[pyo3(signature = (running, terminal, gradient=None, hessian=None, terminal_gradient=None,
                        terminal_hessian=None))]
    fn new(
        running: &Bound<'_, PyAny>,
        terminal: &Bound<'_, PyAny>,
        gradient: Option<&Bound<'_, PyAny>>,
        hessian: Option<&Bound<'_, PyAny>>,
        terminal_gradient: Option<&Bound<'_, PyAny>>,
        terminal_hessian: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let cost = CompiledCost {
            running: CFunction::new(running, "running")?,
            terminal: CFunction::new(terminal, "terminal")?,
            gradient: optional(gradient, "gradient")?,
            hessian: optional(hessian, "hessian")?,
            terminal_gradient: optional(terminal_gradient, "terminal_gradient")?,
            terminal_hessian: optional(terminal_hessian, "terminal_hessian")?,
        };
        for (derivative, of, name) in [
            (cost.hessian.is_some(), cost.gradient.is_some(), "hessian"),
            (
                cost.terminal_hessian.is_some(),
                cost.terminal_gradient.is_some(),
                "terminal_hessian",
            ),
        ] {
            if derivative && !of {
                return Err(PyValueError::new_err(format!(
                    "{name}: needs the matching gradient too"
                )));
            }
        }
        Ok(Self {
            inner: Arc::new(cost),
        })
    }
    /// Whether `running` is called with the step index, `running(x, u, k)`.
    #[getter]
    fn time_indexed(&self) -> bool {
        self.inner.running.takes_k()
    }
}
