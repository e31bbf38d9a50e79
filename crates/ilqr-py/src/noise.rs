//! The noise models as frozen Python classes (`ilqr.noise`): the core's
//! `AdditiveNoise` and `SignalDependentNoise`, and `Noise` for Python
//! callables. Each holds the core model in an `Arc`, shared by every
//! problem that uses it.

use std::sync::Arc;

use ilqr_core::{AdditiveNoise, Noise, SignalDependentNoise};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::callables::{PyCallableNoise, PyCallableNoiseDu};
use crate::classes::{check_callable, dim};
use crate::convert::{dense, fmt_shape, CoreResultExt, Dense};
use crate::type_name;

/// A shared core noise model.
pub(crate) type SharedNoise = Arc<dyn Noise>;

/// The core noise model of a Python noise object, or a `TypeError` naming
/// `noise`.
pub(crate) fn shared_noise(obj: &Bound<'_, PyAny>) -> PyResult<SharedNoise> {
    if let Ok(w) = obj.cast::<PyAdditiveNoise>() {
        return Ok(w.get().inner.clone());
    }
    if let Ok(w) = obj.cast::<PySignalDependentNoise>() {
        return Ok(w.get().inner.clone());
    }
    if let Ok(w) = obj.cast::<PyNoise>() {
        return Ok(w.get().inner.clone());
    }
    Err(PyTypeError::new_err(format!(
        "noise: expected AdditiveNoise, SignalDependentNoise or Noise from ilqr.noise, got {}",
        type_name(obj)
    )))
}

fn array<'py>(py: Python<'py>, d: &Dense) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_slice(py, &d.data)
        .reshape(d.shape.as_slice())?
        .into_any())
}

/// State noise `w ~ N(0, Σ)` added to the next state at every step: `cov`
/// is the per-step covariance Σ (n, n), symmetric positive semi-definite,
/// or a 1-D array (n,) of per-state variances (a diagonal Σ); `control_dim`
/// is the system's number of controls m.
#[pyclass(frozen, name = "AdditiveNoise", module = "ilqr._ilqr")]
pub struct PyAdditiveNoise {
    inner: Arc<AdditiveNoise>,
    /// `cov` as given (float64), for pickling and the getter.
    cov: Dense,
    m: usize,
}

#[pymethods]
impl PyAdditiveNoise {
    #[new]
    fn new(cov: &Bound<'_, PyAny>, control_dim: &Bound<'_, PyAny>) -> PyResult<Self> {
        let m = dim(control_dim, "control_dim")?;
        let d = dense(cov, "cov")?;
        let full = match d.shape.as_slice() {
            [r, c] if r == c && *r > 0 => d.data.clone(),
            [n] if *n > 0 => {
                let mut full = vec![0.0; n * n];
                for (i, v) in d.data.iter().enumerate() {
                    full[i * n + i] = *v;
                }
                full
            }
            s => {
                return Err(PyValueError::new_err(format!(
                    "cov: expected a covariance (n, n) or per-state variances (n,), n >= 1, \
                     got shape {}",
                    fmt_shape(s)
                )))
            }
        };
        let inner = AdditiveNoise::new(&full, m).py()?;
        Ok(Self {
            inner: Arc::new(inner),
            cov: d,
            m,
        })
    }

    /// Pickling: the class and `(cov, control_dim)` as given (as float64).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let (py, w) = (slf.py(), slf.get());
        let args = (array(py, &w.cov)?, w.m);
        Ok((slf.get_type().into_any(), args.into_pyobject(py)?))
    }
    /// The covariance or variances as given.
    #[getter]
    fn cov<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.cov)
    }
    /// State dimension n.
    #[getter]
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    /// Control dimension m.
    #[getter]
    fn control_dim(&self) -> usize {
        self.m
    }
    /// Number of channels p (= n).
    #[getter]
    fn channels(&self) -> usize {
        self.inner.channels()
    }
    fn __repr__(&self) -> String {
        format!("AdditiveNoise(n={}, m={})", self.inner.state_dim(), self.m)
    }
}

/// Control noise whose standard deviation is proportional to the control:
/// `u'_j = u_j (1 + sigma_j xi_j)` at every step (Harris & Wolpert 1998),
/// `sigma` (m,) the relative standard deviations (each >= 0), `state_dim`
/// the system's number of states n.
#[pyclass(frozen, name = "SignalDependentNoise", module = "ilqr._ilqr")]
pub struct PySignalDependentNoise {
    inner: Arc<SignalDependentNoise>,
    n: usize,
}

#[pymethods]
impl PySignalDependentNoise {
    #[new]
    fn new(sigma: &Bound<'_, PyAny>, state_dim: &Bound<'_, PyAny>) -> PyResult<Self> {
        let n = dim(state_dim, "state_dim")?;
        let d = dense(sigma, "sigma")?;
        if !matches!(d.shape.as_slice(), [m] if *m > 0) {
            return Err(PyValueError::new_err(format!(
                "sigma: expected a 1-D array (m,), m >= 1, got shape {}",
                fmt_shape(&d.shape)
            )));
        }
        let inner = SignalDependentNoise::new(&d.data, n).py()?;
        Ok(Self {
            inner: Arc::new(inner),
            n,
        })
    }

    /// Pickling: the class and `(sigma, state_dim)`.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let (py, w) = (slf.py(), slf.get());
        let args = (PyArray1::from_slice(py, w.inner.sigma()), w.n);
        Ok((slf.get_type().into_any(), args.into_pyobject(py)?))
    }
    /// The relative standard deviations (m,).
    #[getter]
    fn sigma<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.sigma())
    }
    /// State dimension n.
    #[getter]
    fn state_dim(&self) -> usize {
        self.n
    }
    /// Control dimension m.
    #[getter]
    fn control_dim(&self) -> usize {
        self.inner.control_dim()
    }
    /// Number of channels p (= m).
    #[getter]
    fn channels(&self) -> usize {
        self.inner.channels()
    }
    fn __repr__(&self) -> String {
        format!(
            "SignalDependentNoise(sigma={:?}, n={})",
            self.inner.sigma(),
            self.n
        )
    }
}

/// A noise model of `channels` channels given by a Python callable
/// `directions(x, u, k) -> (state, control)`: `state` (p, n), row i the
/// direction h_i added to the next state, `control` (p, m), row i the
/// direction g_i added to the control, each scaled by its own standard
/// normal xi_i at every step; either may be None for zeros. The optional
/// `directions_du(x, u, k) -> (state_du (p, n, m), control_du (p, m, m))`
/// gives their control derivatives (central finite differences otherwise).
#[pyclass(frozen, name = "Noise", module = "ilqr._ilqr")]
pub struct PyNoise {
    inner: SharedNoise,
    /// The arguments as given, for pickling.
    directions: Py<PyAny>,
    directions_du: Option<Py<PyAny>>,
    n: usize,
    m: usize,
    p: usize,
}

#[pymethods]
impl PyNoise {
    #[new]
    #[pyo3(signature = (directions, state_dim, control_dim, channels, directions_du=None))]
    fn new(
        directions: &Bound<'_, PyAny>,
        state_dim: &Bound<'_, PyAny>,
        control_dim: &Bound<'_, PyAny>,
        channels: &Bound<'_, PyAny>,
        directions_du: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        check_callable(directions, "directions")?;
        let (n, m, p) = (
            dim(state_dim, "state_dim")?,
            dim(control_dim, "control_dim")?,
            dim(channels, "channels")?,
        );
        let directions_du = directions_du.filter(|d| !d.is_none());
        if let Some(d) = directions_du {
            check_callable(d, "directions_du")?;
        }
        let base = PyCallableNoise {
            directions: directions.clone().unbind(),
            n,
            m,
            p,
        };
        let inner: SharedNoise = match directions_du {
            Some(d) => Arc::new(PyCallableNoiseDu {
                base,
                directions_du: d.clone().unbind(),
            }),
            None => Arc::new(base),
        };
        Ok(Self {
            inner,
            directions: directions.clone().unbind(),
            directions_du: directions_du.map(|d| d.clone().unbind()),
            n,
            m,
            p,
        })
    }

    /// Pickling: the class and `(directions, state_dim, control_dim,
    /// channels, directions_du)`; it pickles if the callables do
    /// (module-level functions, not lambdas).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let (py, w) = (slf.py(), slf.get());
        let args = (
            w.directions.clone_ref(py),
            w.n,
            w.m,
            w.p,
            w.directions_du.as_ref().map(|d| d.clone_ref(py)),
        );
        Ok((slf.get_type().into_any(), args.into_pyobject(py)?))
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
    /// Number of channels p.
    #[getter]
    fn channels(&self) -> usize {
        self.p
    }
    fn __repr__(&self) -> String {
        format!(
            "Noise(n={}, m={}, channels={}{})",
            self.n,
            self.m,
            self.p,
            if self.directions_du.is_some() {
                ", directions_du=..."
            } else {
                ""
            }
        )
    }
}
