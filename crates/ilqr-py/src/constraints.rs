//! `ilqr.constraints`: the Python classes of the core's constraints
//! (`ilqr_core::constrained`), and a constraint given by a Python callable.
//! Each class is frozen and builds its core constraint once; its
//! dimensions are checked against the problem's when the problem is
//! converted ([`core_constraints`]).

use std::sync::Arc;

use biomech_models::hand::{HandConstraint, HandRegion};
use ilqr_core::constrained::{
    AlOptions, ConstrainedSolution, Constraint, ConstraintKind, Knots, Linear, StateBounds,
};
use ilqr_core::{ModelError, ModelResult};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::classes::{check_callable, dim};
use crate::convert::{count, dense, real, shaped, vector, CoreResultExt};
use crate::models::bio_err;
use crate::reach::point;
use crate::type_name;

/// `"eq"` or `"ineq"`.
fn kind(name: &str) -> PyResult<ConstraintKind> {
    match name {
        "eq" => Ok(ConstraintKind::Equality),
        "ineq" => Ok(ConstraintKind::Inequality),
        _ => Err(PyValueError::new_err(format!(
            "kind: expected 'eq' (c = 0) or 'ineq' (g <= 0), got {name:?}"
        ))),
    }
}

fn kind_name(kind: ConstraintKind) -> &'static str {
    match kind {
        ConstraintKind::Equality => "eq",
        ConstraintKind::Inequality => "ineq",
    }
}

/// `knots`: `"path"` (every knot 0 … N − 1), `"terminal"` (the final state)
/// or a pair `(start, end)` of knots `start ≤ k < end`.
fn knots(obj: &Bound<'_, PyAny>) -> PyResult<Knots> {
    if let Ok(name) = obj.extract::<String>() {
        return match name.as_str() {
            "path" => Ok(Knots::Path),
            "terminal" => Ok(Knots::Terminal),
            _ => Err(PyValueError::new_err(format!(
                "knots: expected 'path', 'terminal' or a pair (start, end), got {name:?}"
            ))),
        };
    }
    match obj.extract::<(usize, usize)>() {
        Ok((start, end)) if start < end => Ok(Knots::Range(start, end)),
        Ok((start, end)) => Err(PyValueError::new_err(format!(
            "knots: the range (start, end) must have start < end, got ({start}, {end})"
        ))),
        Err(_) => Err(PyTypeError::new_err(format!(
            "knots: expected 'path', 'terminal' or a pair (start, end) of knot indices, got {}",
            obj.repr()?
        ))),
    }
}

fn knots_object<'py>(py: Python<'py>, k: Knots) -> PyResult<Bound<'py, PyAny>> {
    Ok(match k {
        Knots::Path => "path".into_pyobject(py)?.into_any(),
        Knots::Terminal => "terminal".into_pyobject(py)?.into_any(),
        Knots::Range(a, b) => (a, b).into_pyobject(py)?.into_any(),
    })
}

/// Bounds `lower ≤ x ≤ upper` on the states at `knots` (`"path"`: every knot
/// 0 … N − 1, `"terminal"`: the final state, or `(start, end)`); ±inf for an
/// open side. An inequality with one component per finite side, exact
/// Jacobians. Joint ranges, muscle activations in [0, 1]:
/// `StateBounds(lower=[0, 0, -inf, -inf], upper=[pi, pi, inf, inf])`.
#[pyclass(frozen, name = "StateBounds", module = "ilqr._ilqr")]
pub struct PyStateBounds {
    pub(crate) inner: Arc<StateBounds>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    knots: Knots,
}

#[pymethods]
impl PyStateBounds {
    #[new]
    #[pyo3(signature = (lower, upper, knots=None))]
    fn new(
        lower: &Bound<'_, PyAny>,
        upper: &Bound<'_, PyAny>,
        knots: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let lower = vector(lower, "lower", None)?;
        let upper = vector(upper, "upper", Some(lower.len()))?;
        let k = match knots {
            Some(k) if !k.is_none() => self::knots(k)?,
            _ => Knots::Path,
        };
        let inner = StateBounds::new(lower.clone(), upper.clone(), k).py()?;
        Ok(Self {
            inner: Arc::new(inner),
            lower,
            upper,
            knots: k,
        })
    }
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let (py, s) = (slf.py(), slf.get());
        let args = (
            PyArray1::from_slice(py, &s.lower),
            PyArray1::from_slice(py, &s.upper),
            knots_object(py, s.knots)?,
        );
        Ok((slf.get_type().into_any(), args.into_pyobject(py)?))
    }
    /// The number of components (finite sides).
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn __repr__(&self) -> String {
        format!(
            "StateBounds(n={}, dim={}, knots={:?})",
            self.lower.len(),
            self.inner.dim(),
            self.knots
        )
    }
}

/// The hand of a planar chain of segments `lengths` (m, proximal first; the
/// first `len(lengths)` states are its joint angles, as in the arms and the
/// model-file chains) in one region, at `knots`: `at=(x, y)` (an equality),
/// `half_plane=((nx, ny), b)` (`n · p <= b`: a table under the hand is
/// `((0, -1), -height)`), `outside=((cx, cy), r)` (an obstacle) or
/// `inside=((cx, cy), r)` (a workspace). `knots` defaults to `"terminal"`
/// for `at` and to `"path"` for the regions. Violations are distances in m;
/// exact Jacobians.
#[pyclass(frozen, name = "HandConstraint", module = "ilqr._ilqr")]
pub struct PyHandConstraint {
    pub(crate) inner: Arc<HandConstraint>,
    /// The keyword of the region and its arguments, as given (for pickling).
    region: (&'static str, Py<PyAny>),
    knots: Knots,
}

#[pymethods]
impl PyHandConstraint {
    #[new]
    #[pyo3(signature = (lengths, state_dim, *, at=None, half_plane=None, outside=None,
                        inside=None, knots=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        lengths: &Bound<'_, PyAny>,
        state_dim: &Bound<'_, PyAny>,
        at: Option<&Bound<'_, PyAny>>,
        half_plane: Option<&Bound<'_, PyAny>>,
        outside: Option<&Bound<'_, PyAny>>,
        inside: Option<&Bound<'_, PyAny>>,
        knots: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let lengths = vector(lengths, "lengths", None)?;
        let n = dim(state_dim, "state_dim")?;
        let given: Vec<(&'static str, &Bound<'_, PyAny>)> = [
            ("at", at),
            ("half_plane", half_plane),
            ("outside", outside),
            ("inside", inside),
        ]
        .into_iter()
        .filter_map(|(name, v)| v.filter(|v| !v.is_none()).map(|v| (name, v)))
        .collect();
        let [(name, value)] = given[..] else {
            return Err(PyTypeError::new_err(format!(
                "HandConstraint: give exactly one of at, half_plane, outside, inside; got {}",
                if given.is_empty() {
                    "none".to_string()
                } else {
                    given.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
                }
            )));
        };
        let pair = |what: &str| -> PyResult<(Bound<'_, PyAny>, Bound<'_, PyAny>)> {
            value.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "{what}: expected a pair ({}), got {}",
                    if what == "half_plane" {
                        "normal, offset"
                    } else {
                        "center, radius"
                    },
                    type_name(value)
                ))
            })
        };
        let region = match name {
            "at" => HandRegion::At(point(value, "at")?),
            "half_plane" => {
                let (normal, offset) = pair(name)?;
                HandRegion::HalfPlane {
                    normal: point(&normal, "half_plane: normal")?,
                    offset: real(&offset, "half_plane: offset")?,
                }
            }
            _ => {
                let (center, radius) = pair(name)?;
                let (center, radius) = (point(&center, "center")?, real(&radius, "radius")?);
                if name == "outside" {
                    HandRegion::Outside { center, radius }
                } else {
                    HandRegion::Inside { center, radius }
                }
            }
        };
        let k = match knots {
            Some(k) if !k.is_none() => self::knots(k)?,
            _ if name == "at" => Knots::Terminal,
            _ => Knots::Path,
        };
        let inner = HandConstraint::new(lengths, region, k, n).map_err(bio_err)?;
        Ok(Self {
            inner: Arc::new(inner),
            region: (name, value.clone().unbind()),
            knots: k,
        })
    }
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let (py, s) = (slf.py(), slf.get());
        let kwargs = PyDict::new(py);
        kwargs.set_item(s.region.0, s.region.1.bind(py))?;
        kwargs.set_item("knots", knots_object(py, s.knots)?)?;
        let args = (
            PyArray1::from_slice(py, s.inner.lengths()),
            s.inner.state_dim(),
            kwargs,
        );
        // rebuilt by ilqr.constraints' keyword-taking helper
        let rebuild = py.import("ilqr.constraints")?.getattr("_hand_constraint")?;
        Ok((rebuild, args.into_pyobject(py)?))
    }
    /// The number of components: 2 for `at`, 1 for a region.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    /// The state dimension it is for.
    #[getter]
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    fn __repr__(&self) -> String {
        format!(
            "HandConstraint(lengths={:?}, state_dim={}, {}, knots={:?})",
            self.inner.lengths(),
            self.inner.state_dim(),
            self.region.0,
            self.knots
        )
    }
}

/// A linear constraint `C x + D u + e = 0` (`kind="eq"`) or `≤ 0`
/// (`kind="ineq"`) at `knots`: `C` (p, n), `D` (p, m) or None (states only;
/// always None at the terminal knot), `e` (p,) or None (zeros).
#[pyclass(frozen, name = "LinearConstraint", module = "ilqr._ilqr")]
pub struct PyLinearConstraint {
    pub(crate) inner: Arc<Linear>,
    c: (Vec<f64>, [usize; 2]),
    d: Option<(Vec<f64>, [usize; 2])>,
    e: Vec<f64>,
    kind: ConstraintKind,
    knots: Knots,
}

/// A matrix argument as (row-major values, shape).
fn matrix(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<f64>, [usize; 2])> {
    let d = dense(obj, what)?;
    match d.shape[..] {
        [r, c] => Ok((d.data, [r, c])),
        _ => Err(PyValueError::new_err(format!(
            "{what}: expected a matrix (2-D), got shape {:?}",
            d.shape
        ))),
    }
}

#[pymethods]
impl PyLinearConstraint {
    #[new]
    #[pyo3(signature = (C, D=None, e=None, kind="ineq", knots=None))]
    #[allow(non_snake_case)]
    fn new(
        C: &Bound<'_, PyAny>,
        D: Option<&Bound<'_, PyAny>>,
        e: Option<&Bound<'_, PyAny>>,
        kind: &str,
        knots: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let c = matrix(C, "C")?;
        let [p, n] = c.1;
        let d = match D.filter(|d| !d.is_none()) {
            Some(d) => {
                let d = matrix(d, "D")?;
                if d.1[0] != p {
                    return Err(PyValueError::new_err(format!(
                        "D: expected {p} rows (as C), got shape ({}, {})",
                        d.1[0], d.1[1]
                    )));
                }
                Some(d)
            }
            None => None,
        };
        let e = match e.filter(|e| !e.is_none()) {
            Some(e) => vector(e, "e", Some(p))?,
            None => vec![0.0; p],
        };
        let k = match knots {
            Some(k) if !k.is_none() => self::knots(k)?,
            _ => Knots::Path,
        };
        let kind = self::kind(kind)?;
        let d_values = d.as_ref().map(|d| d.0.clone()).unwrap_or_default();
        let inner = Linear::new(c.0.clone(), d_values, e.clone(), n, kind, k).py()?;
        Ok(Self {
            inner: Arc::new(inner),
            c,
            d,
            e,
            kind,
            knots: k,
        })
    }
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let (py, s) = (slf.py(), slf.get());
        let mat =
            |(v, [r, c]): &(Vec<f64>, [usize; 2])| PyArray1::from_slice(py, v).reshape([*r, *c]);
        let args = (
            mat(&s.c)?,
            s.d.as_ref().map(mat).transpose()?,
            PyArray1::from_slice(py, &s.e),
            kind_name(s.kind),
            knots_object(py, s.knots)?,
        );
        Ok((slf.get_type().into_any(), args.into_pyobject(py)?))
    }
    /// The number of rows p.
    #[getter]
    fn dim(&self) -> usize {
        self.e.len()
    }
    fn __repr__(&self) -> String {
        format!(
            "LinearConstraint(p={}, n={}, kind={:?}, knots={:?})",
            self.e.len(),
            self.c.1[1],
            kind_name(self.kind),
            self.knots
        )
    }
}

/// A constraint given by a Python callable: `fn(x, u) -> (dim,)` on the path
/// (`stage="path"`, every knot 0 … N − 1), `fn(x) -> (dim,)` at the end
/// (`stage="terminal"`); `kind="eq"` for `fn = 0`, `"ineq"` for `fn ≤ 0`.
/// `jacobian(x, u) -> (Cx (dim, n), Cu (dim, m))` (terminal: `jacobian(x)
/// -> Cx`) gives its derivatives; finite differences otherwise.
#[pyclass(frozen, name = "Constraint", module = "ilqr._ilqr")]
pub struct PyConstraint {
    pub(crate) inner: Arc<CallableConstraint>,
}

/// The core constraint of a [`PyConstraint`].
pub(crate) struct CallableConstraint {
    f: Py<PyAny>,
    jacobian: Option<Py<PyAny>>,
    dim: usize,
    kind: ConstraintKind,
    knots: Knots,
}

impl CallableConstraint {
    fn terminal(&self) -> bool {
        self.knots == Knots::Terminal
    }
    fn call<'py>(
        &self,
        py: Python<'py>,
        f: &Py<PyAny>,
        x: &[f64],
        u: &[f64],
    ) -> PyResult<Bound<'py, PyAny>> {
        let xa = PyArray1::from_slice(py, x);
        if self.terminal() {
            f.bind(py).call1((xa,))
        } else {
            f.bind(py).call1((xa, PyArray1::from_slice(py, u)))
        }
    }
    fn name(&self) -> &'static str {
        if self.terminal() {
            "constraint fn(x)"
        } else {
            "constraint fn(x, u)"
        }
    }
}

impl Constraint for CallableConstraint {
    fn dim(&self) -> usize {
        self.dim
    }
    fn kind(&self) -> ConstraintKind {
        self.kind
    }
    fn knots(&self) -> Knots {
        self.knots
    }
    fn value(&self, x: &[f64], u: &[f64], _k: usize, out: &mut [f64]) -> ModelResult<()> {
        Python::attach(|py| {
            let r = self.call(py, &self.f, x, u)?;
            out.copy_from_slice(&vector(&r, self.name(), Some(self.dim))?);
            Ok::<(), PyErr>(())
        })
        .map_err(ModelError::new)
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        cx: &mut [f64],
        cu: &mut [f64],
    ) -> ModelResult<()> {
        let Some(jac) = &self.jacobian else {
            return ilqr_core::constrained::finite_differences(self, x, u, k, cx, cu);
        };
        let (p, n, m) = (self.dim, x.len(), u.len());
        Python::attach(|py| {
            let r = self.call(py, jac, x, u)?;
            if self.terminal() {
                cx.copy_from_slice(&shaped(&r, "constraint jacobian(x)", &[p, n])?);
                return Ok(());
            }
            let (a, b): (Bound<'_, PyAny>, Bound<'_, PyAny>) = r.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "constraint jacobian(x, u) must return a pair (Cx, Cu) of arrays, got {}",
                    type_name(&r)
                ))
            })?;
            cx.copy_from_slice(&shaped(&a, "constraint jacobian(x, u)[0] (Cx)", &[p, n])?);
            cu.copy_from_slice(&shaped(&b, "constraint jacobian(x, u)[1] (Cu)", &[p, m])?);
            Ok::<(), PyErr>(())
        })
        .map_err(ModelError::new)
    }
}

#[pymethods]
impl PyConstraint {
    #[new]
    #[pyo3(signature = (r#fn, dim, kind="ineq", stage="path", jacobian=None))]
    fn new(
        r#fn: &Bound<'_, PyAny>,
        dim: &Bound<'_, PyAny>,
        kind: &str,
        stage: &str,
        jacobian: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        check_callable(r#fn, "fn")?;
        let jacobian = jacobian.filter(|j| !j.is_none());
        if let Some(j) = jacobian {
            check_callable(j, "jacobian")?;
        }
        let knots = match stage {
            "path" => Knots::Path,
            "terminal" => Knots::Terminal,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "stage: expected 'path' (fn(x, u) at every knot) or 'terminal' (fn(x) at the \
                     end), got {stage:?}"
                )))
            }
        };
        Ok(Self {
            inner: Arc::new(CallableConstraint {
                f: r#fn.clone().unbind(),
                jacobian: jacobian.map(|j| j.clone().unbind()),
                dim: self::dim(dim, "dim")?,
                kind: self::kind(kind)?,
                knots,
            }),
        })
    }
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let (py, c) = (slf.py(), &slf.get().inner);
        let stage = if c.terminal() { "terminal" } else { "path" };
        let args = (
            c.f.clone_ref(py),
            c.dim,
            kind_name(c.kind),
            stage,
            c.jacobian.as_ref().map(|j| j.clone_ref(py)),
        );
        Ok((slf.get_type().into_any(), args.into_pyobject(py)?))
    }
    /// The number of components.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim
    }
    fn __repr__(&self) -> String {
        let c = &self.inner;
        format!(
            "Constraint({}, dim={}, kind={:?})",
            c.name().trim_start_matches("constraint "),
            c.dim,
            kind_name(c.kind)
        )
    }
}

/// A problem's `constraints` (None or a sequence of the classes above) as
/// core constraints, each checked against the dynamics' `n` states and `m`
/// controls; errors name `constraints[i]`.
pub(crate) fn core_constraints(
    obj: &Bound<'_, PyAny>,
    (n, m): (usize, usize),
) -> PyResult<Vec<Arc<dyn Constraint>>> {
    if obj.is_none() {
        return Ok(Vec::new());
    }
    let items = obj.try_iter().map_err(|_| {
        PyTypeError::new_err(format!(
            "constraints: expected a list of constraints from ilqr.constraints, got {}",
            type_name(obj)
        ))
    })?;
    let mut out: Vec<Arc<dyn Constraint>> = Vec::new();
    for (i, item) in items.enumerate() {
        let item = item?;
        let what = format!("constraints[{i}]");
        let mismatch = |got: String| {
            PyValueError::new_err(format!(
                "{what}: {got}, but the dynamics have n = {n}, m = {m}"
            ))
        };
        if let Ok(b) = item.cast::<PyStateBounds>() {
            let b = b.get();
            if b.lower.len() != n {
                return Err(mismatch(format!(
                    "the bounds are for n = {}",
                    b.lower.len()
                )));
            }
            out.push(b.inner.clone());
        } else if let Ok(l) = item.cast::<PyLinearConstraint>() {
            let l = l.get();
            if l.c.1[1] != n {
                return Err(mismatch(format!("C has {} columns", l.c.1[1])));
            }
            if let Some((_, [_, cols])) = l.d {
                if cols != m {
                    return Err(mismatch(format!("D has {cols} columns")));
                }
            }
            out.push(l.inner.clone());
        } else if let Ok(c) = item.cast::<PyConstraint>() {
            out.push(c.get().inner.clone());
        } else if let Ok(h) = item.cast::<PyHandConstraint>() {
            let h = h.get();
            if h.inner.state_dim() != n {
                return Err(mismatch(format!(
                    "the hand constraint is for n = {}",
                    h.inner.state_dim()
                )));
            }
            out.push(h.inner.clone());
        } else {
            return Err(PyTypeError::new_err(format!(
                "{what}: expected StateBounds, LinearConstraint, HandConstraint or Constraint \
                 from ilqr.constraints, got {}",
                type_name(&item)
            )));
        }
    }
    Ok(out)
}

/// The names of the augmented Lagrangian's options among `solve`'s
/// keywords, and what each sets.
const AL_OPTIONS: [&str; 5] = [
    "constraint_tol",
    "penalty_init",
    "penalty_factor",
    "penalty_max",
    "max_outer",
];

/// Splits `solve`'s keyword options into the augmented Lagrangian's (see
/// [`AL_OPTIONS`]) and the rest (the solver's, for the inner solves). The
/// former are an error for a problem without constraints.
pub(crate) fn split_options<'py>(
    extra: Option<&Bound<'py, PyDict>>,
    constrained: bool,
) -> PyResult<(AlOptions, Option<Bound<'py, PyDict>>)> {
    let mut al = AlOptions::default();
    let Some(extra) = extra else {
        return Ok((al, None));
    };
    let rest = extra.copy()?;
    for name in AL_OPTIONS {
        let Some(value) = rest.get_item(name)? else {
            continue;
        };
        if !constrained {
            return Err(PyTypeError::new_err(format!(
                "{name}: an option of constrained solves, but the problem has no constraints"
            )));
        }
        match name {
            "max_outer" => al.max_outer = count(&value, name)?,
            "constraint_tol" => al.constraint_tol = real(&value, name)?,
            "penalty_init" => al.penalty_init = real(&value, name)?,
            "penalty_factor" => al.penalty_factor = real(&value, name)?,
            _ => al.penalty_max = real(&value, name)?,
        }
        rest.del_item(name)?;
    }
    Ok((al, Some(rest)))
}

/// The result keys of a constrained solve: `constraint_violation`,
/// `multipliers` (one array per constraint: (N, p) on the path, (p,) at the
/// end), `penalties` and `outer_iterations`; for an unconstrained solve 0,
/// an empty list and 0.
pub(crate) fn add_result<'py>(
    py: Python<'py>,
    d: &Bound<'py, PyDict>,
    solution: Option<&ConstrainedSolution>,
    constraints: &[Arc<dyn Constraint>],
) -> PyResult<()> {
    let multipliers = PyList::empty(py);
    let (violation, outer) = match solution {
        Some(s) => {
            for (c, l) in constraints.iter().zip(&s.multipliers) {
                let a = PyArray1::from_slice(py, l);
                match c.knots() {
                    Knots::Terminal => multipliers.append(a)?,
                    _ => multipliers.append(a.reshape([l.len() / c.dim().max(1), c.dim()])?)?,
                }
            }
            d.set_item("penalties", PyArray1::from_slice(py, &s.penalties))?;
            (s.violation, s.outer_iterations)
        }
        None => {
            d.set_item("penalties", PyArray1::from_slice(py, &[] as &[f64]))?;
            (0.0, 0)
        }
    };
    d.set_item("constraint_violation", violation)?;
    d.set_item("multipliers", multipliers)?;
    d.set_item("outer_iterations", outer)?;
    Ok(())
}
