//! Constraints `c(x_k, u_k) = 0` and `g(x_k, u_k) ≤ 0` at chosen knots:
//! the [`Constraint`] trait and the built-in kinds.

use crate::error::{check_finite, Error, ModelResult};
use crate::problem::finite_diff;

/// Whether a constraint is an equality `c = 0` or an inequality `g ≤ 0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConstraintKind {
    /// `c(x, u) = 0`.
    Equality,
    /// `g(x, u) ≤ 0`, componentwise.
    Inequality,
}

/// The knots a constraint holds at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Knots {
    /// Every knot `k = 0 … N − 1` of the path, on `(x_k, u_k)`.
    Path,
    /// The knots `start ≤ k < end` of the path (clipped to the horizon).
    Range(usize, usize),
    /// The final state `x_N` only (the constraint is called with `u` empty).
    Terminal,
}

impl Knots {
    /// Whether the path knot `k` is constrained (never for [`Knots::Terminal`]).
    pub fn holds_at(self, k: usize) -> bool {
        match self {
            Knots::Path => true,
            Knots::Range(start, end) => (start..end).contains(&k),
            Knots::Terminal => false,
        }
    }
}

/// A constraint on the states and controls, `c(x_k, u_k) = 0` or
/// `g(x_k, u_k) ≤ 0` (of [`dim`](Constraint::dim) components) at the
/// [`knots`](Constraint::knots) it names; at the terminal knot it is a
/// function of `x_N` alone and is called with `u` empty. Jacobians are
/// central finite differences unless overridden.
///
/// ```
/// use ilqr_core::constrained::{Constraint, ConstraintKind, Knots};
/// use ilqr_core::ModelResult;
/// /// The first state stays below 1 on the whole path.
/// struct Below;
/// impl Constraint for Below {
///     fn dim(&self) -> usize { 1 }
///     fn kind(&self) -> ConstraintKind { ConstraintKind::Inequality }
///     fn knots(&self) -> Knots { Knots::Path }
///     fn value(&self, x: &[f64], _u: &[f64], _k: usize, g: &mut [f64]) -> ModelResult<()> {
///         g[0] = x[0] - 1.0;
///         Ok(())
///     }
/// }
/// let (mut gx, mut gu) = ([0.0; 2], [0.0; 1]);
/// Below.jacobians(&[0.5, 0.0], &[0.0], 0, &mut gx, &mut gu).unwrap();
/// assert!((gx[0] - 1.0).abs() < 1e-9 && gx[1].abs() < 1e-9 && gu[0].abs() < 1e-9);
/// ```
pub trait Constraint: Send + Sync {
    /// The number of components.
    fn dim(&self) -> usize;
    /// Equality or inequality.
    fn kind(&self) -> ConstraintKind;
    /// Where it holds.
    fn knots(&self) -> Knots;
    /// Writes the components at `(x, u)` of knot `k` into `out` (length
    /// [`dim`](Constraint::dim)).
    fn value(&self, x: &[f64], u: &[f64], k: usize, out: &mut [f64]) -> ModelResult<()>;
    /// Writes `∂c/∂x` (dim × n) into `cx` and `∂c/∂u` (dim × m, empty at the
    /// terminal knot) into `cu`, row-major. Default: central finite
    /// differences of [`value`](Constraint::value).
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        cx: &mut [f64],
        cu: &mut [f64],
    ) -> ModelResult<()> {
        finite_differences(self, x, u, k, cx, cu)
    }
    /// A short description for reports, e.g. `"state bounds"`.
    fn name(&self) -> String {
        "constraint".into()
    }
}

/// The central finite-difference Jacobians of `c`'s values at `(x, u)` of
/// knot `k` (what [`Constraint::jacobians`] does by default; for an
/// implementation that differences some cases and not others).
pub fn finite_differences<C: Constraint + ?Sized>(
    c: &C,
    x: &[f64],
    u: &[f64],
    k: usize,
    cx: &mut [f64],
    cu: &mut [f64],
) -> ModelResult<()> {
    finite_diff::jacobians(c.dim(), x, u, |x, u, out| c.value(x, u, k, out), cx, cu)
}

/// Bounds `lower ≤ x ≤ upper` on the states (joint ranges, activations in
/// [0, 1]) at the chosen knots: an inequality with one component per finite
/// side (`lower_i − x_i ≤ 0`, then `x_i − upper_i ≤ 0`), exact Jacobians.
///
/// ```
/// use ilqr_core::constrained::{Constraint, Knots, StateBounds};
/// let b = StateBounds::new(vec![0.0, f64::NEG_INFINITY], vec![1.0, 2.0], Knots::Path).unwrap();
/// assert_eq!(b.dim(), 3); // x0 >= 0, x0 <= 1, x1 <= 2
/// let mut g = [0.0; 3];
/// b.value(&[1.5, 0.0], &[], 0, &mut g).unwrap();
/// assert_eq!(g, [-1.5, 0.5, -2.0]);
/// ```
#[derive(Debug, Clone)]
pub struct StateBounds {
    /// `(index, sign, bound)`: the component `sign · (x_index − bound) ≤ 0`.
    sides: Vec<(usize, f64, f64)>,
    knots: Knots,
}

impl StateBounds {
    /// Bounds of length n each (±∞ for an open side); `lower > upper` or NaN
    /// is an error naming the component.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>, knots: Knots) -> Result<Self, Error> {
        crate::error::check_len("state bounds upper", &upper, lower.len())?;
        let mut sides = Vec::new();
        for (i, (&lo, &hi)) in lower.iter().zip(&upper).enumerate() {
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err(Error::Invalid {
                    what: "state bounds",
                    reason: format!("component {i}: lower = {lo} must be <= upper = {hi}"),
                });
            }
            if lo.is_finite() {
                sides.push((i, -1.0, lo));
            }
            if hi.is_finite() {
                sides.push((i, 1.0, hi));
            }
        }
        Ok(Self { sides, knots })
    }
}

impl Constraint for StateBounds {
    fn dim(&self) -> usize {
        self.sides.len()
    }
    fn kind(&self) -> ConstraintKind {
        ConstraintKind::Inequality
    }
    fn knots(&self) -> Knots {
        self.knots
    }
    fn value(&self, x: &[f64], _u: &[f64], _k: usize, out: &mut [f64]) -> ModelResult<()> {
        for (o, &(i, sign, bound)) in out.iter_mut().zip(&self.sides) {
            *o = sign * (x[i] - bound);
        }
        Ok(())
    }
    fn jacobians(
        &self,
        x: &[f64],
        _u: &[f64],
        _k: usize,
        cx: &mut [f64],
        cu: &mut [f64],
    ) -> ModelResult<()> {
        let n = x.len();
        cx.fill(0.0);
        cu.fill(0.0);
        for (r, &(i, sign, _)) in self.sides.iter().enumerate() {
            cx[r * n + i] = sign;
        }
        Ok(())
    }
    fn name(&self) -> String {
        "state bounds".into()
    }
}

/// A linear constraint `C x + D u + e = 0` (or `≤ 0`) at the chosen knots,
/// `C` (p × n) and `D` (p × m) row-major (`D` empty at the terminal knot or
/// for a constraint on the states only). With `C` the identity rows of
/// some components and `e = −target`, it is a terminal state equality.
///
/// ```
/// use ilqr_core::constrained::{Constraint, ConstraintKind, Knots, Linear};
/// // the final state equals (1, 0)
/// let end = Linear::terminal_state(&[1.0, 0.0], None).unwrap();
/// assert_eq!((end.dim(), end.kind(), end.knots()), (2, ConstraintKind::Equality, Knots::Terminal));
/// let mut c = [0.0; 2];
/// end.value(&[0.5, 0.25], &[], 0, &mut c).unwrap();
/// assert_eq!(c, [-0.5, 0.25]);
/// ```
#[derive(Debug, Clone)]
pub struct Linear {
    c: Vec<f64>,
    d: Vec<f64>,
    e: Vec<f64>,
    n: usize,
    kind: ConstraintKind,
    knots: Knots,
}

impl Linear {
    /// `C x + D u + e` (`C` p × n, `D` p × m or empty, `e` p) of `kind` at
    /// `knots`; shapes and finiteness are checked, naming the argument.
    pub fn new(
        c: Vec<f64>,
        d: Vec<f64>,
        e: Vec<f64>,
        n: usize,
        kind: ConstraintKind,
        knots: Knots,
    ) -> Result<Self, Error> {
        let p = e.len();
        crate::error::check_len("linear constraint C", &c, p * n)?;
        if !d.is_empty() && (p == 0 || !d.len().is_multiple_of(p)) {
            return Err(Error::Invalid {
                what: "linear constraint D",
                reason: format!("{} values do not make {p} rows", d.len()),
            });
        }
        if knots == Knots::Terminal && !d.is_empty() {
            return Err(Error::Invalid {
                what: "linear constraint D",
                reason: "a terminal constraint is on the final state only (D must be empty)".into(),
            });
        }
        for (what, v) in [
            ("linear constraint C", &c),
            ("linear constraint D", &d),
            ("linear constraint e", &e),
        ] {
            check_finite(what, v)?;
        }
        Ok(Self {
            c,
            d,
            e,
            n,
            kind,
            knots,
        })
    }

    /// The terminal equality `x_N[i] = target[i]` for the components
    /// `indices` (all if `None`), `target` of length n.
    pub fn terminal_state(target: &[f64], indices: Option<&[usize]>) -> Result<Self, Error> {
        let n = target.len();
        let all: Vec<usize> = (0..n).collect();
        let indices = indices.unwrap_or(&all);
        let mut c = vec![0.0; indices.len() * n];
        let mut e = Vec::with_capacity(indices.len());
        for (r, &i) in indices.iter().enumerate() {
            if i >= n {
                return Err(Error::Invalid {
                    what: "terminal state indices",
                    reason: format!("index {i} is out of range for n = {n}"),
                });
            }
            c[r * n + i] = 1.0;
            e.push(-target[i]);
        }
        Self::new(
            c,
            Vec::new(),
            e,
            n,
            ConstraintKind::Equality,
            Knots::Terminal,
        )
    }
}

impl Constraint for Linear {
    fn dim(&self) -> usize {
        self.e.len()
    }
    fn kind(&self) -> ConstraintKind {
        self.kind
    }
    fn knots(&self) -> Knots {
        self.knots
    }
    fn value(&self, x: &[f64], u: &[f64], _k: usize, out: &mut [f64]) -> ModelResult<()> {
        let (n, m) = (self.n, u.len());
        if x.len() != n || (!self.d.is_empty() && self.d.len() != self.e.len() * m) {
            return Err(crate::ModelError::msg(format!(
                "linear constraint: C has {n} columns and D {} values, for n = {} and m = {m}",
                self.d.len(),
                x.len()
            )));
        }
        for (r, o) in out.iter_mut().enumerate() {
            let mut v = self.e[r];
            v += (0..n).map(|j| self.c[r * n + j] * x[j]).sum::<f64>();
            if !self.d.is_empty() {
                v += (0..m).map(|j| self.d[r * m + j] * u[j]).sum::<f64>();
            }
            *o = v;
        }
        Ok(())
    }
    fn jacobians(
        &self,
        _x: &[f64],
        u: &[f64],
        _k: usize,
        cx: &mut [f64],
        cu: &mut [f64],
    ) -> ModelResult<()> {
        cx.copy_from_slice(&self.c);
        if self.d.is_empty() || u.is_empty() {
            cu.fill(0.0);
        } else {
            cu.copy_from_slice(&self.d);
        }
        Ok(())
    }
    fn name(&self) -> String {
        match (self.kind, self.knots) {
            (ConstraintKind::Equality, Knots::Terminal) => "terminal equality".into(),
            _ => "linear constraint".into(),
        }
    }
}
