//! The problem parts as frozen Python classes: immutable values, shared by
//! `Arc`, turned into core objects when a problem is solved.

use std::sync::{Arc, RwLock};

use ilqr_core::{ContinuousDynamics, Dynamics, LinearDynamics, QuadraticCost};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::callables::{
    takes_index_after, Callback, Continuous, Discrete, PerKnot, PyCallable, PyCallableCost,
    VectorizedJacobian, WithJacobian, WithParams, WithRollout,
};
use crate::convert::{count, dense, fmt_shape, optional_real, vector, CoreResultExt, Dense};
use crate::stepped::{ContinuousModel, SharedStepped};
use crate::type_name;

/// Shared core dynamics.
pub(crate) type SharedDynamics = Arc<dyn Dynamics + Send + Sync>;
/// Shared core continuous dynamics.
pub(crate) type SharedContinuous = Arc<dyn ContinuousDynamics + Send + Sync>;

fn matrix_out<'py>(
    py: Python<'py>,
    v: &[f64],
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_slice(py, v).reshape([rows, cols])
}

pub(crate) fn check_callable(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<()> {
    if obj.is_callable() {
        Ok(())
    } else {
        Err(PyTypeError::new_err(format!(
            "{what}: expected a callable, got {}",
            type_name(obj)
        )))
    }
}

pub(crate) fn dim(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<usize> {
    let d = count(obj, what)?;
    if d == 0 {
        return Err(PyValueError::new_err(format!(
            "{what}: must be at least 1, got 0"
        )));
    }
    Ok(d)
}

/// Linear dynamics `x[k+1] = A[k] x[k] + B[k] u[k] + c[k]`, time-invariant
/// (`A` of shape (n, n), `B` (n, m), `c` (n,)) or time-varying (`A` (N, n, n),
/// `B` (N, n, m), `c` (N, n)), with exact derivatives and no Python calls.
///
/// Time-varying dynamics have one matrix per step: a problem using them must
/// have `horizon` equal to their number of steps N (otherwise building the
/// problem raises ValueError naming both).
#[pyclass(frozen, name = "LinearDynamics", module = "ilqr._ilqr")]
pub struct PyLinearDynamics {
    pub(crate) inner: Arc<LinearDynamics>,
    /// The number of steps N when time-varying (A of shape (N, n, n)): a
    /// problem's horizon must equal it.
    pub(crate) time_varying_steps: Option<usize>,
    n: usize,
    m: usize,
    /// The arguments as converted (float64, logical order), for pickling.
    args: [Option<Dense>; 3],
}

#[pymethods]
impl PyLinearDynamics {
    #[new]
    #[pyo3(signature = (A, B, c=None))]
    #[allow(non_snake_case)]
    fn new(
        A: &Bound<'_, PyAny>,
        B: &Bound<'_, PyAny>,
        c: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let a = dense(A, "A")?;
        let b = dense(B, "B")?;
        let (n, steps) = match a.shape.as_slice() {
            [r, c] if r == c => (*r, None),
            [s, r, c] if r == c => (*r, Some(*s)),
            s => {
                return Err(PyValueError::new_err(format!(
                    "A: expected shape (n, n) or (N, n, n), got shape {}",
                    fmt_shape(s)
                )))
            }
        };
        let m = match (b.shape.as_slice(), steps) {
            ([r, m], None) if *r == n => *m,
            ([s, r, m], Some(steps)) if *r == n && *s == steps => *m,
            (s, None) => {
                return Err(PyValueError::new_err(format!(
                    "B: expected shape ({n}, m) to match A, got shape {}",
                    fmt_shape(s)
                )))
            }
            (s, Some(steps)) => {
                return Err(PyValueError::new_err(format!(
                    "B: expected shape ({steps}, {n}, m) to match A, got shape {}",
                    fmt_shape(s)
                )))
            }
        };
        let mut sys = LinearDynamics::new(a.data.clone(), b.data.clone(), n, m).py()?;
        let mut c_arg = None;
        if let Some(c) = c.filter(|c| !c.is_none()) {
            let cd = dense(c, "c")?;
            let ok = match (cd.shape.as_slice(), steps) {
                ([l], _) => *l == n,
                ([s, l], Some(steps)) => *l == n && *s == steps,
                _ => false,
            };
            if !ok {
                return Err(PyValueError::new_err(format!(
                    "c: expected shape ({n},){}, got shape {}",
                    steps.map(|s| format!(" or ({s}, {n})")).unwrap_or_default(),
                    fmt_shape(&cd.shape)
                )));
            }
            sys = sys.with_offset(cd.data.clone()).py()?;
            c_arg = Some(cd);
        }
        Ok(Self {
            inner: Arc::new(sys),
            time_varying_steps: steps,
            n,
            m,
            args: [Some(a), Some(b), c_arg],
        })
    }

    /// Pickling: the class and its arguments `(A, B, c)` as given (as float64).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let args = slf
            .get()
            .args
            .iter()
            .map(|d| match d {
                Some(d) => Ok(PyArray1::from_slice(py, &d.data)
                    .reshape(d.shape.as_slice())?
                    .into_any()),
                None => Ok(py.None().into_bound(py)),
            })
            .collect::<PyResult<Vec<_>>>()?;
        Ok((slf.get_type().into_any(), PyTuple::new(py, args)?))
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
    /// Number of stored steps (1 if time-invariant).
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps()
    }
    fn __repr__(&self) -> String {
        format!(
            "LinearDynamics(n={}, m={}, steps={})",
            self.n,
            self.m,
            self.inner.steps()
        )
    }
}

/// What `DiscreteDynamics` and `ContinuousDynamics` keep of their
/// arguments, checked: the dimensions, the number of positions `nq`
/// (continuous only), `f`, `jacobian` and `vectorized` as given (for
/// pickling), and whether `f` and a per-knot `jacobian` take the step index
/// (`f(x, u, k)`, see [`takes_index`]); with a parameter vector `params`,
/// the callables the model calls, `f` and `jacobian` with it bound as their
/// third argument ([`WithParams`]).
struct CallableArgs {
    n: usize,
    m: usize,
    nq: Option<usize>,
    f: Py<PyAny>,
    jacobian: Option<Py<PyAny>>,
    vectorized: bool,
    f_takes_k: bool,
    jacobian_takes_k: bool,
    rollout: Option<Py<PyAny>>,
    /// The parameter vector (a read-only float64 array), if any.
    params: Option<Py<PyAny>>,
    /// The parameters' exact derivatives (`vjp` and `jvp` of the discretised
    /// step, what `ilqr.jax` gives), if given.
    param_derivatives: Option<Py<PyAny>>,
    /// `f` and `jacobian` as the model calls them: with `params` bound.
    model_f: Py<PyAny>,
    model_jacobian: Option<Py<PyAny>>,
}

impl CallableArgs {
    // the constructor's keywords, one each
    #[allow(clippy::too_many_arguments)]
    fn new(
        f: &Bound<'_, PyAny>,
        state_dim: &Bound<'_, PyAny>,
        control_dim: &Bound<'_, PyAny>,
        jacobian: Option<&Bound<'_, PyAny>>,
        nq: Option<&Bound<'_, PyAny>>,
        vectorized: bool,
        rollout: Option<&Bound<'_, PyAny>>,
        (params, param_derivatives): (Option<&Bound<'_, PyAny>>, Option<&Bound<'_, PyAny>>),
        discrete: bool,
    ) -> PyResult<Self> {
        check_callable(f, "f")?;
        let py = f.py();
        let params = params.filter(|p| !p.is_none());
        let param_derivatives = param_derivatives.filter(|d| !d.is_none());
        if let Some(d) = param_derivatives {
            if params.is_none() {
                return Err(PyValueError::new_err(
                    "param_derivatives: given without params (the derivatives are with respect \
                     to them)",
                ));
            }
            for method in ["vjp", "jvp"] {
                if !d.getattr(method).is_ok_and(|m| m.is_callable()) {
                    return Err(PyTypeError::new_err(format!(
                        "param_derivatives: expected an object with vjp and jvp methods (as \
                         ilqr.jax gives), got {} without {method}",
                        type_name(d)
                    )));
                }
            }
        }
        // x, u, and params when there are parameters, before a step index
        let fixed = 2 + usize::from(params.is_some());
        let f_takes_k = takes_index_after(f, fixed);
        let rollout = rollout.filter(|r| !r.is_none());
        let params = match params {
            None => None,
            Some(p) => {
                let values = vector(p, "params", None)?;
                if values.is_empty() {
                    return Err(PyValueError::new_err(
                        "params: expected a 1-D array of at least one parameter, got an empty one",
                    ));
                }
                if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                    return Err(PyValueError::new_err(format!(
                        "params: entry {i} is {v}, expected a finite number"
                    )));
                }
                if rollout.is_some() {
                    return Err(PyValueError::new_err(
                        "rollout: dynamics with params are stepped by f(x, u, params); a rollout \
                         callable takes no parameters",
                    ));
                }
                let array = PyArray1::from_vec(py, values);
                array.call_method1("setflags", (false,))?;
                Some(array.into_any().unbind())
            }
        };
        if let Some(r) = rollout {
            check_callable(r, "rollout")?;
            if f_takes_k && !discrete {
                return Err(PyValueError::new_err(
                    "rollout: time-dependent continuous dynamics f(x, u, k) are stepped knot \
                     by knot (no rollout)",
                ));
            }
        }
        if f_takes_k && vectorized && !discrete {
            return Err(PyValueError::new_err(
                "vectorized: time-dependent continuous dynamics f(x, u, k) take a per-knot \
                 jacobian(x, u, k) (vectorized=False)",
            ));
        }
        let (n, m) = (
            dim(state_dim, "state_dim")?,
            dim(control_dim, "control_dim")?,
        );
        let nq = nq.map(|q| dim(q, "nq")).transpose()?;
        // a Jacobian callable if one is given (not None); `vectorized` needs one
        let jacobian = jacobian.filter(|j| !j.is_none());
        match jacobian {
            Some(j) => check_callable(j, "jacobian")?,
            None if vectorized => {
                return Err(PyValueError::new_err(
                    "vectorized: True needs a jacobian callable (jacobian(xs, us) for all knots); \
                     without one the Jacobians are finite differences of f",
                ))
            }
            None => {}
        }
        let jacobian_takes_k = !vectorized && jacobian.is_some_and(|j| takes_index_after(j, fixed));
        let bind = |c: &Bound<'_, PyAny>| -> PyResult<Py<PyAny>> {
            Ok(match &params {
                Some(p) => {
                    Py::new(py, WithParams::new(c.clone().unbind(), p.clone_ref(py)))?.into_any()
                }
                None => c.clone().unbind(),
            })
        };
        Ok(Self {
            n,
            m,
            nq,
            f: f.clone().unbind(),
            jacobian: jacobian.map(|j| j.clone().unbind()),
            vectorized,
            f_takes_k,
            jacobian_takes_k,
            rollout: rollout.map(|r| r.clone().unbind()),
            model_f: bind(f)?,
            model_jacobian: jacobian.map(bind).transpose()?,
            params,
            param_derivatives: param_derivatives.map(|d| d.clone().unbind()),
        })
    }

    /// The parameter vector, if the dynamics have one.
    pub(crate) fn params(&self) -> Option<&Py<PyAny>> {
        self.params.as_ref()
    }

    /// The parameters' exact derivatives, if given.
    pub(crate) fn param_derivatives(&self) -> Option<&Py<PyAny>> {
        self.param_derivatives.as_ref()
    }

    fn repr(&self, class: &str) -> String {
        format!(
            "{class}(n={}, m={}{})",
            self.n,
            self.m,
            if self.vectorized {
                ", vectorized=True"
            } else {
                ""
            }
        )
    }
}

/// A Python class of dynamics given by callables, `DiscreteDynamics` or
/// `ContinuousDynamics` (whose extra argument `nq` is given as `+ nq`):
/// the two differ only in the core trait their callable implements.
macro_rules! callable_dynamics_class {
    (
        $(#[$doc:meta])*
        $class:ident = $name:literal, $kind:ty, $object:ty $(, + $nq:ident)?
    ) => {
        $(#[$doc])*
        #[pyclass(frozen, name = $name, module = "ilqr._ilqr")]
        pub struct $class {
            pub(crate) inner: Arc<$object>,
            /// The time-dependent dynamics of a continuous `f(x, u, k)`.
            // read by the continuous class only (discrete `Dynamics` take the step)
            #[allow(dead_code)]
            stepped: Option<SharedStepped>,
            args: CallableArgs,
        }

        #[pymethods]
        impl $class {
            #[new]
            #[pyo3(signature = (f, state_dim, control_dim, jacobian=None, $($nq=None,)?
                                vectorized=false, rollout=None, params=None,
                                param_derivatives=None))]
            #[allow(clippy::too_many_arguments)]
            fn new(
                f: &Bound<'_, PyAny>,
                state_dim: &Bound<'_, PyAny>,
                control_dim: &Bound<'_, PyAny>,
                jacobian: Option<&Bound<'_, PyAny>>,
                $($nq: Option<&Bound<'_, PyAny>>,)?
                vectorized: bool,
                rollout: Option<&Bound<'_, PyAny>>,
                params: Option<&Bound<'_, PyAny>>,
                param_derivatives: Option<&Bound<'_, PyAny>>,
            ) -> PyResult<Self> {
                let nq: Option<&Bound<'_, PyAny>> = None $(.or($nq))?;
                let args = CallableArgs::new(
                    f, state_dim, control_dim, jacobian, nq, vectorized, rollout,
                    (params, param_derivatives), <$kind>::DISCRETE,
                )?;
                let (py, n, m) = (f.py(), args.n, args.m);
                let base =
                    PyCallable::<$kind>::new(args.model_f.clone_ref(py), n, m, args.f_takes_k);
                // `base` alone, or with its Jacobian callable, per knot or
                // vectorized
                let inner: Arc<$object> = match args.model_jacobian.as_ref().map(|j| j.clone_ref(py)) {
                    Some(j) if args.vectorized => Arc::new(WithJacobian {
                        jac: VectorizedJacobian::new(j, n, m),
                        base,
                    }),
                    Some(j) => Arc::new(WithJacobian {
                        base,
                        jac: PerKnot { jac: j, takes_k: args.jacobian_takes_k },
                    }),
                    None => Arc::new(base),
                };
                // with a rollout callable, each closed-loop trial is one call
                let inner: Arc<$object> = match args.rollout.as_ref() {
                    Some(r) => Arc::new(WithRollout { model: inner, rollout: r.clone_ref(py) }),
                    None => inner,
                };
                let stepped = <$kind>::stepped(
                    py,
                    &args.model_f,
                    args.model_jacobian.as_ref(),
                    (n, m),
                    (args.f_takes_k, args.jacobian_takes_k),
                );
                Ok(Self { inner, stepped, args })
            }

            /// Pickling: the class and its arguments as given; it pickles if
            /// the callables do (module-level functions, not lambdas).
            fn __reduce__<'py>(
                slf: &Bound<'py, Self>,
            ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
                let (py, a) = (slf.py(), &slf.get().args);
                let args = (
                    a.f.clone_ref(py),
                    a.n,
                    a.m,
                    a.jacobian.as_ref().map(|j| j.clone_ref(py)),
                    $(a.$nq,)?
                    a.vectorized,
                    a.rollout.as_ref().map(|r| r.clone_ref(py)),
                    // the sensitivities rebuild the dynamics with other params: second to last
                    a.params.as_ref().map(|p| p.clone_ref(py)),
                    a.param_derivatives.as_ref().map(|d| d.clone_ref(py)),
                );
                Ok((slf.get_type().into_any(), args.into_pyobject(py)?))
            }
            /// The parameter vector passed to `f(x, u, params)` (read-only),
            /// or None.
            #[getter]
            fn params(&self, py: Python<'_>) -> Option<Py<PyAny>> {
                self.args.params().map(|p| p.clone_ref(py))
            }
            /// The parameters' exact derivatives (`param_derivatives`), or None.
            #[getter]
            fn param_derivatives(&self, py: Python<'_>) -> Option<Py<PyAny>> {
                self.args.param_derivatives().map(|d| d.clone_ref(py))
            }
            /// State dimension n.
            #[getter]
            fn state_dim(&self) -> usize {
                self.args.n
            }
            /// Control dimension m.
            #[getter]
            fn control_dim(&self) -> usize {
                self.args.m
            }
            /// Whether the Jacobian callable takes all knots at once.
            #[getter]
            fn vectorized(&self) -> bool {
                self.args.vectorized
            }
            fn __repr__(&self) -> String {
                self.args.repr($name)
            }
        }
    };
}

callable_dynamics_class! {
    /// Discrete dynamics `x_next = f(x, u)` given by a Python callable, with an
    /// optional `jacobian(x, u) -> (A, B)` (finite differences otherwise).
    /// With `params` (a 1-D array), `f(x, u, params)` and `jacobian(x, u,
    /// params)` take it (read-only) as their third argument, before a step
    /// index, and `ilqr.vjp`/`ilqr.jvp` differentiate with respect to it
    /// (`"dynamics.params"`, by central differences of `f`, or exactly by
    /// `param_derivatives`: an object whose `vjp(xs, us, lam, w, ax, au,
    /// params, *, dt, integrator, nq)` and `jvp(xs, us, lam, params, dp, *,
    /// dt, integrator, nq)` give the discretised step's parameter derivatives
    /// as `ilqr.jax`'s do).
    /// Time-dependent dynamics take the step index as a third argument,
    /// `f(x, u, k)` (and `jacobian(x, u, k)`): a callable whose signature
    /// requires three positional arguments is called so.
    /// With `vectorized=True` the Jacobian callable takes every knot at once:
    /// `jacobian(xs, us) -> (A, B)` with `xs` (N, n), `us` (N, m), `A`
    /// (N, n, n), `B` (N, n, m) — one call per linearisation instead of N, and
    /// for the finite-difference second-order terms one more per linearisation,
    /// with the 2 (n + m) perturbed points of every knot as rows, instead of
    /// 2 (n + m) per knot.
    /// With `rollout`, every line-search trial is one call `rollout(x0, xs, us,
    /// feedforward, gains, alpha, lower, upper, *, first) -> (xs, us)` instead
    /// of one call of `f` per knot, as for `ContinuousDynamics` (with
    /// `x[k+1] = f(x[k], u[k])`, at step `first + k`).
    PyDiscreteDynamics = "DiscreteDynamics", Discrete, dyn Dynamics + Send + Sync
}

callable_dynamics_class! {
    /// Continuous dynamics `xdot = f(x, u)` given by a Python callable, with an
    /// optional `jacobian(x, u) -> (dF/dx, dF/du)` (finite differences
    /// otherwise); the problem's `dt` and `integrator` discretise it. `nq` (the
    /// number of positions) is needed only by the semi-implicit Euler integrator.
    /// With `params` (a 1-D array), `f(x, u, params)` and `jacobian(x, u,
    /// params)` take it as for `DiscreteDynamics`.
    /// Time-dependent dynamics take the step index as a third argument,
    /// `f(x, u, k)` (and `jacobian(x, u, k)`), constant within the step: each
    /// step is the integrator applied to `f(·, ·, k)`.
    /// With `vectorized=True` the Jacobian callable takes every knot at once,
    /// as for `DiscreteDynamics`; the Euler integrators then call it once per
    /// linearisation, RK4 (whose stage points depend on each other) once per
    /// stage point, with arrays of one row; the finite-difference second-order
    /// terms of the Euler integrators once more per linearisation, with the
    /// 2 (n + m) perturbed points of every knot as rows.
    /// With `rollout` (what `ilqr.jax` gives), every line-search trial is one
    /// call `rollout(x0, xs, us, feedforward, gains, alpha, lower, upper, *,
    /// first, dt, integrator, nq) -> (xs, us)` instead of one call of `f` per
    /// knot: from `x0`, `u[k] = clamp(us[k] + alpha feedforward[k] + gains[k]
    /// (x[k] - xs[k]))` onto `[lower, upper]` (None: unbounded; a value within
    /// 4 eps of a finite bound is on it), then `x[k+1]` the integrator's step
    /// (`integrator` "euler", "rk4" or "semi-implicit-euler" with `nq`
    /// positions, time step `dt`); it returns the states (N + 1, n) and the
    /// controls (N, m). `first` is the step index of `k = 0`. A NaN in its
    /// result rejects the trial; it must agree with stepping `f`.
    PyContinuousDynamics = "ContinuousDynamics", Continuous,
    dyn ContinuousDynamics + Send + Sync, + nq
}

impl PyContinuousDynamics {
    /// The number of positions, if given.
    pub(crate) fn nq(&self) -> Option<usize> {
        self.args.nq
    }

    /// The dynamics, time-dependent if `f` takes the step.
    pub(crate) fn model(&self) -> ContinuousModel {
        match &self.stepped {
            Some(s) => ContinuousModel::Stepped(s.clone()),
            None => ContinuousModel::Invariant(self.inner.clone()),
        }
    }
}

/// The quadratic cost
/// `½ (x[N] − x*)ᵀ Qf (x[N] − x*) + Σ dt · ½ [(x − x*)ᵀ Q (x − x*) + uᵀ R u]`,
/// or, with a tracking reference `x_ref` (L + 1, n) and `u_ref` (L, m),
/// `½ (x[N] − x_ref[L])ᵀ Qf (…) + Σ_k dt · ½ [(x[k] − x_ref[j])ᵀ Q (…) + (u[k] − u_ref[i])ᵀ R (…)]`
/// with `j = min(k, L)`, `i = min(k, L − 1)` (the core's
/// `QuadraticCost::with_reference`; `x_target` is then not used). `x_ref`
/// without `u_ref` tracks the states with `u_ref = 0` (L, m).
///
/// Each weight is a matrix or a 1-D diagonal. `dt=None` takes the problem's
/// time step (1 for a discrete problem without one).
///
/// The class is immutable except for the reference, which
/// `shift_reference` moves in place (behind a lock: a problem already built
/// from the cost, a running solve, keeps the reference it was given).
#[pyclass(frozen, name = "QuadraticCost", module = "ilqr._ilqr")]
pub struct PyQuadraticCost {
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) dt: Option<f64>,
    /// The core cost with running weight `dt` (1 if None): the weights, the
    /// target and the reference, validated.
    core: RwLock<QuadraticCost>,
}

/// A square weight: (k, k), or a 1-D diagonal (k,), or a scalar when `k` is 1.
fn weight(
    obj: &Bound<'_, PyAny>,
    what: &str,
    k: Option<(usize, &str)>,
) -> PyResult<(usize, Vec<f64>)> {
    let d = dense(obj, what)?;
    let side = match d.shape.as_slice() {
        [r, c] if r == c => *r,
        [l] => *l,
        [] => 1,
        s => {
            return Err(PyValueError::new_err(format!(
                "{what}: expected a square matrix or a 1-D diagonal, got shape {}",
                fmt_shape(s)
            )))
        }
    };
    if side == 0 {
        return Err(PyValueError::new_err(format!(
            "{what}: expected a non-empty weight, got shape {}",
            fmt_shape(&d.shape)
        )));
    }
    if let Some((k, against)) = k {
        if side != k {
            return Err(PyValueError::new_err(format!(
                "{what}: expected shape ({k}, {k}) or ({k},) to match {against}, got shape {}",
                fmt_shape(&d.shape)
            )));
        }
    }
    let full = if d.shape.len() == 1 {
        let mut a = vec![0.0; side * side];
        for (i, v) in d.data.iter().enumerate() {
            a[i * side + i] = *v;
        }
        a
    } else {
        d.data
    };
    Ok((side, full))
}

/// `x_ref` (L + 1, n) and `u_ref` (L, m), L ≥ 1, as flat rows; no `u_ref`
/// is L rows of zeros.
fn reference(
    x_ref: &Bound<'_, PyAny>,
    u_ref: Option<&Bound<'_, PyAny>>,
    n: usize,
    m: usize,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let x = dense(x_ref, "x_ref")?;
    let rows = match x.shape.as_slice() {
        [rows, cols] if *cols == n && *rows >= 2 => *rows,
        s => {
            return Err(PyValueError::new_err(format!(
                "x_ref: expected shape (L + 1, n) with n = {n} and L >= 1, got shape {}",
                fmt_shape(s)
            )))
        }
    };
    let Some(u_ref) = u_ref else {
        return Ok((x.data, vec![0.0; (rows - 1) * m]));
    };
    let u = dense(u_ref, "u_ref")?;
    if u.shape != [rows - 1, m] {
        return Err(PyValueError::new_err(format!(
            "u_ref: expected shape (L, m) = ({}, {m}) for the L + 1 = {rows} rows of x_ref, \
             got shape {}",
            rows - 1,
            fmt_shape(&u.shape)
        )));
    }
    Ok((x.data, u.data))
}

impl PyQuadraticCost {
    /// The core cost, read under the lock (a poisoned lock still holds a
    /// valid cost: no method panics while writing it).
    fn core(&self) -> std::sync::RwLockReadGuard<'_, QuadraticCost> {
        self.core.read().unwrap_or_else(|e| e.into_inner())
    }

    /// The class around a validated core cost; `dt` is the time step it
    /// keeps (None: the problem's), the core's own running weight being
    /// replaced by [`build`](Self::build) when they differ.
    pub(crate) fn from_core(cost: QuadraticCost, dt: Option<f64>) -> Self {
        Self {
            n: cost.state_dim(),
            m: cost.control_dim(),
            dt,
            core: RwLock::new(cost),
        }
    }

    /// The core cost with running weight `dt`: its weights, target and
    /// reference as validated when it was made (not checked again: a
    /// dense definiteness check is O(n³)).
    pub(crate) fn build(&self, dt: f64) -> PyResult<QuadraticCost> {
        let c = self.core().clone();
        if c.dt() == dt {
            return Ok(c);
        }
        c.with_dt(dt).py()
    }
}

#[pymethods]
impl PyQuadraticCost {
    #[new]
    #[pyo3(signature = (Q, R, Qf, x_target=None, dt=None, x_ref=None, u_ref=None))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn new(
        Q: &Bound<'_, PyAny>,
        R: &Bound<'_, PyAny>,
        Qf: &Bound<'_, PyAny>,
        x_target: Option<&Bound<'_, PyAny>>,
        dt: Option<&Bound<'_, PyAny>>,
        x_ref: Option<&Bound<'_, PyAny>>,
        u_ref: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let dt = optional_real(dt, "dt")?;
        let x_target = x_target
            .filter(|t| !t.is_none())
            .map(|t| vector(t, "x_target", None))
            .transpose()?;
        let (n, q) = weight(Q, "Q", x_target.as_ref().map(|t| (t.len(), "x_target")))?;
        let (_, qf) = weight(Qf, "Qf", Some((n, "Q")))?;
        let (m, r) = weight(R, "R", None)?;
        let x_target = x_target.unwrap_or_else(|| vec![0.0; n]);
        // validates symmetry, definiteness, dt
        let cost = QuadraticCost::new(q, r, qf, x_target, dt.unwrap_or(1.0)).py()?;
        let cost = match (
            x_ref.filter(|x| !x.is_none()),
            u_ref.filter(|u| !u.is_none()),
        ) {
            (None, None) => cost,
            (Some(x), u) => {
                let (x, u) = reference(x, u, n, m)?;
                cost.with_reference(x, u).py()?
            }
            (None, Some(_)) => {
                return Err(PyTypeError::new_err(
                    "x_ref: a tracking reference needs x_ref, got u_ref without x_ref",
                ))
            }
        };
        Ok(Self {
            n,
            m,
            dt,
            core: RwLock::new(cost),
        })
    }

    /// Pickling: the class and `(Q, R, Qf, x_target, dt, x_ref, u_ref)`
    /// (full matrices; the reference as it is now).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let (py, c) = (slf.py(), slf.get());
        let args = (
            c.q(py)?,
            c.r(py)?,
            c.qf(py)?,
            c.x_target(py),
            c.dt,
            c.x_ref(py)?,
            c.u_ref(py)?,
        );
        Ok((slf.get_type().into_any(), args.into_pyobject(py)?))
    }

    /// Shifts the tracking reference `steps` rows earlier, in place:
    /// `x_ref[j] ← x_ref[min(j + steps, L)]`, `u_ref[i] ← u_ref[min(i + steps,
    /// L − 1)]`, the last rows repeated into the vacated tail (the core's
    /// `QuadraticCost::shift_reference`). Without a reference, ValueError.
    fn shift_reference(&self, steps: &Bound<'_, PyAny>) -> PyResult<()> {
        let steps = count(steps, "steps")?;
        let mut c = self.core.write().unwrap_or_else(|e| e.into_inner());
        if c.reference().is_none() {
            return Err(PyValueError::new_err(
                "shift_reference: this QuadraticCost has no tracking reference (x_ref, u_ref)",
            ));
        }
        c.shift_reference(steps);
        Ok(())
    }

    /// Running state weight Q (n, n).
    #[getter(Q)]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_out(py, self.core().q(), self.n, self.n)
    }
    /// Control weight R (m, m).
    #[getter(R)]
    fn r<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_out(py, self.core().r(), self.m, self.m)
    }
    /// Terminal weight Qf (n, n).
    #[getter(Qf)]
    fn qf<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix_out(py, self.core().qf(), self.n, self.n)
    }
    /// Target state x* (n,) (not used while a reference is set).
    #[getter]
    fn x_target<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.core().x_target())
    }
    /// Reference states x_ref (L + 1, n), a copy, or None without a reference.
    #[getter]
    fn x_ref<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let c = self.core();
        c.reference()
            .map(|(x, _)| matrix_out(py, x, x.len() / self.n, self.n))
            .transpose()
    }
    /// Reference controls u_ref (L, m), a copy, or None without a reference.
    #[getter]
    fn u_ref<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let c = self.core();
        c.reference()
            .map(|(_, u)| matrix_out(py, u, u.len() / self.m, self.m))
            .transpose()
    }
    /// Number of steps L of the reference, or None without a reference.
    #[getter]
    pub(crate) fn reference_steps(&self) -> Option<usize> {
        self.core().reference_steps()
    }
    /// Time step weighting the running part, or None (the problem's).
    #[getter]
    fn dt(&self) -> Option<f64> {
        self.dt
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
    fn __repr__(&self) -> String {
        let c = self.core();
        let dt = self
            .dt
            .map(|d| d.to_string())
            .unwrap_or_else(|| "None".into());
        match c.reference_steps() {
            Some(steps) => format!(
                "QuadraticCost(n={}, m={}, reference of {steps} steps, dt={dt})",
                self.n, self.m
            ),
            None => format!(
                "QuadraticCost(n={}, m={}, x_target={:?}, dt={dt})",
                self.n,
                self.m,
                c.x_target()
            ),
        }
    }
}

/// A cost given by Python callables: `running(x, u) -> float` or
/// `running(x, u, k) -> float` (the whole running term of step `k`,
/// including any dt weight) and `terminal(x) -> float`, with optional
/// derivatives.
///
/// `running`, `gradient` and `hessian` are called with the step index `k`
/// (an int; the absolute step in `ilqr.MPC`) as a third argument when their
/// signature requires a third positional argument (`def running(x, u, k)`,
/// read by `inspect.signature`), and with `(x, u)` otherwise: also when the
/// third parameter has a default (`lambda x, u, w=w: …`), when the callable
/// takes only `*args`, or when its signature cannot be read.
///
/// - `gradient(x, u[, k]) -> (l_x (n,), l_u (m,))`: the running cost's
///   gradient. Without it the derivatives are central finite differences of
///   `running` (about 2 (n + m)² + 2 (n + m) calls per knot).
/// - `hessian(x, u[, k]) -> (l_xx (n, n), l_uu (m, m), l_ux (m, n))`, any
///   part None for zeros; needs `gradient`. Without it the Hessians are
///   central differences of `gradient`: 2 (n + m) more calls per knot.
/// - `terminal_gradient(x) -> (n,)` and `terminal_hessian(x) -> (n, n)`
///   (needs `terminal_gradient`) likewise for the terminal cost.
/// - `vectorized=True` (needs `gradient`): `gradient` and `hessian` take
///   every knot at once — `xs` (K, n), `us` (K, m) and, if they take it,
///   `ks` (K,) the step of each row — and return the stacked parts
///   (`l_x` (K, n), `l_u` (K, m); `l_xx` (K, n, n), `l_uu` (K, m, m),
///   `l_ux` (K, m, n)): one call of each per linearisation instead of one
///   per knot. Without `hessian`, the one `gradient` call also has the
///   2 (n + m) perturbed points of every knot as rows (1 + 2 (n + m) rows
///   per knot, the knot first), whose differences are the Hessians.
///
/// - `total(xs, us, first) -> float` (what `ilqr.jax.Cost` gives): the whole
///   trajectory's cost, `xs` (N + 1, n), `us` (N, m), `first` the step of its
///   first knot, in one call. The solver asks for it after a line-search
///   trial rolled out in one call (the dynamics' `rollout`); NaN or inf
///   makes it evaluate `running` knot by knot, to find where.
///
/// `running` is called once per step of a rollout otherwise, in either form.
#[pyclass(frozen, name = "Cost", module = "ilqr._ilqr")]
pub struct PyCost {
    running: Callback,
    terminal: Py<PyAny>,
    gradient: Option<Callback>,
    hessian: Option<Callback>,
    terminal_gradient: Option<Py<PyAny>>,
    terminal_hessian: Option<Py<PyAny>>,
    vectorized: bool,
    total: Option<Py<PyAny>>,
}

/// `obj` as an optional callable named `what`: None is None.
fn optional_callable<'py>(
    obj: Option<&Bound<'py, PyAny>>,
    what: &str,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    match obj.filter(|o| !o.is_none()) {
        Some(f) => {
            check_callable(f, what)?;
            Ok(Some(f.clone()))
        }
        None => Ok(None),
    }
}

impl PyCost {
    /// The core cost for dynamics of `n` states and `m` controls.
    pub(crate) fn build(&self, py: Python<'_>, n: usize, m: usize) -> PyCallableCost {
        PyCallableCost {
            n,
            m,
            running: self.running.clone_ref(py),
            terminal: self.terminal.clone_ref(py),
            gradient: self.gradient.as_ref().map(|g| g.clone_ref(py)),
            hessian: self.hessian.as_ref().map(|h| h.clone_ref(py)),
            terminal_gradient: self.terminal_gradient.as_ref().map(|g| g.clone_ref(py)),
            terminal_hessian: self.terminal_hessian.as_ref().map(|h| h.clone_ref(py)),
            vectorized: self.vectorized,
            total: self.total.as_ref().map(|t| t.clone_ref(py)),
        }
    }
}

#[pymethods]
impl PyCost {
    #[new]
    #[pyo3(signature = (running, terminal, gradient=None, hessian=None, terminal_gradient=None,
                        terminal_hessian=None, vectorized=false, total=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        running: &Bound<'_, PyAny>,
        terminal: &Bound<'_, PyAny>,
        gradient: Option<&Bound<'_, PyAny>>,
        hessian: Option<&Bound<'_, PyAny>>,
        terminal_gradient: Option<&Bound<'_, PyAny>>,
        terminal_hessian: Option<&Bound<'_, PyAny>>,
        vectorized: bool,
        total: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let total = optional_callable(total, "total")?;
        check_callable(running, "running")?;
        check_callable(terminal, "terminal")?;
        let gradient = optional_callable(gradient, "gradient")?;
        let hessian = optional_callable(hessian, "hessian")?;
        let terminal_gradient = optional_callable(terminal_gradient, "terminal_gradient")?;
        let terminal_hessian = optional_callable(terminal_hessian, "terminal_hessian")?;
        if hessian.is_some() && gradient.is_none() {
            return Err(PyValueError::new_err(
                "hessian: needs a gradient callable too; without gradient the running cost's \
                 derivatives are finite differences of running",
            ));
        }
        if terminal_hessian.is_some() && terminal_gradient.is_none() {
            return Err(PyValueError::new_err(
                "terminal_hessian: needs a terminal_gradient callable too; without \
                 terminal_gradient the terminal cost's derivatives are finite differences of \
                 terminal",
            ));
        }
        if vectorized && gradient.is_none() {
            return Err(PyValueError::new_err(
                "vectorized: True needs a gradient callable (gradient(xs, us) or \
                 gradient(xs, us, ks) for all knots); without one the derivatives are finite \
                 differences of running",
            ));
        }
        Ok(Self {
            running: Callback::new(running, "running", false),
            terminal: terminal.clone().unbind(),
            gradient: gradient.map(|g| Callback::new(&g, "gradient", vectorized)),
            hessian: hessian.map(|h| Callback::new(&h, "hessian", vectorized)),
            terminal_gradient: terminal_gradient.map(Bound::unbind),
            terminal_hessian: terminal_hessian.map(Bound::unbind),
            vectorized,
            total: total.map(Bound::unbind),
        })
    }
    /// Pickling: the class and its arguments as given; it pickles if the
    /// callables do (module-level functions, not lambdas).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let (py, c) = (slf.py(), slf.get());
        let args = (
            c.running.callable().clone_ref(py),
            c.terminal.clone_ref(py),
            c.gradient.as_ref().map(|g| g.callable().clone_ref(py)),
            c.hessian.as_ref().map(|h| h.callable().clone_ref(py)),
            c.terminal_gradient.as_ref().map(|g| g.clone_ref(py)),
            c.terminal_hessian.as_ref().map(|h| h.clone_ref(py)),
            c.vectorized,
            c.total.as_ref().map(|t| t.clone_ref(py)),
        );
        Ok((slf.get_type().into_any(), args.into_pyobject(py)?))
    }
    /// Whether `gradient` and `hessian` take every knot at once.
    #[getter]
    fn vectorized(&self) -> bool {
        self.vectorized
    }
    /// Whether `running` is called with the step index, `running(x, u, k)`.
    #[getter]
    fn time_indexed(&self) -> bool {
        self.running.takes_k()
    }
    /// How each callable is called, e.g. `Cost(running(x, u, k), terminal(x),
    /// gradient(xs, us, ks), vectorized=True)`.
    fn __repr__(&self) -> String {
        let mut parts = vec![self.running.name().to_string(), "terminal(x)".into()];
        parts.extend(self.gradient.as_ref().map(|g| g.name().to_string()));
        parts.extend(self.hessian.as_ref().map(|h| h.name().to_string()));
        parts.extend(
            self.terminal_gradient
                .as_ref()
                .map(|_| "terminal_gradient(x)".to_string()),
        );
        parts.extend(
            self.terminal_hessian
                .as_ref()
                .map(|_| "terminal_hessian(x)".to_string()),
        );
        if self.vectorized {
            parts.push("vectorized=True".into());
        }
        format!("Cost({})", parts.join(", "))
    }
}
