//! The LQ problem ([`Lq`]) as borrowed slices, its box ([`ControlBox`]),
//! its checks and its cost.

use crate::error::{check_finite, check_len, Error};
use crate::linalg;

/// A time-varying LQ problem (see [`crate::lq`]), as borrowed row-major slices.
/// `None` stands for zeros.
///
/// ```
/// use ilqr_core::lq::{ControlBox, Lq};
/// let (a, b) = ([1.0; 3], [1.0; 3]); // x_{k+1} = x_k + u_k, 3 steps
/// let (lxx, luu) = ([1.0; 4], [1.0; 3]);
/// let lx = [0.0, 0.0, 0.0, -2.0];    // the end pulled toward 2
/// let problem = Lq::new(1, 1, 3, &a, &b, &lxx, &luu)
///     .with_linear(Some(&lx), None)
///     .with_bounds(ControlBox { lower: &[-0.5], upper: &[0.5], offset: None });
/// assert!(problem.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy)]
pub struct Lq<'a> {
    /// State dimension n.
    pub state_dim: usize,
    /// Control dimension m.
    pub control_dim: usize,
    /// Number of steps N.
    pub horizon: usize,
    /// `A_k` (n × n) for k < N: N · n · n values.
    pub a: &'a [f64],
    /// `B_k` (n × m): N · n · m values.
    pub b: &'a [f64],
    /// The affine term `c_k` (n): N · n values, or zeros.
    pub c: Option<&'a [f64]>,
    /// `Q_k` (n × n) for k ≤ N, `Q_N` the terminal weight: (N + 1) · n · n.
    pub lxx: &'a [f64],
    /// `R_k` (m × m): N · m · m values.
    pub luu: &'a [f64],
    /// The cross term `S_k` (m × n): N · m · n values, or zeros.
    pub lux: Option<&'a [f64]>,
    /// `q_k` (n) for k ≤ N: (N + 1) · n values, or zeros.
    pub lx: Option<&'a [f64]>,
    /// `r_k` (m): N · m values, or zeros.
    pub lu: Option<&'a [f64]>,
    /// Box constraints on the controls, if any.
    pub bounds: Option<ControlBox<'a>>,
}

/// The box `lower ≤ offset_k + δu_k ≤ upper` on the controls of an [`Lq`]:
/// `lower` and `upper` hold m values (the same at every knot) or N · m (per
/// knot), ±∞ where a side is free; `offset` the N · m nominal controls the
/// bounds are relative to (zeros if `None`: the box is on `δu` itself).
///
/// ```
/// use ilqr_core::lq::{self, ControlBox, Lq};
/// // x_{k+1} = x_k + u_k from 0 toward 3 in 2 steps (½ 100 (x_2 − 3)², its
/// // constant dropped: q_2 = −300), the controls ū + δu = 0.5 + δu kept in
/// // [−1, 1]: δu ∈ [−1.5, 0.5]
/// let nominal = [0.5, 0.5];
/// let bx = ControlBox { lower: &[-1.0], upper: &[1.0], offset: Some(&nominal) };
/// let q = [0.0, 0.0, -300.0];
/// let p = Lq::new(1, 1, 2, &[1.0; 2], &[1.0; 2], &[0.0, 0.0, 100.0], &[1e-3; 2])
///     .with_linear(Some(&q), None)
///     .with_bounds(bx);
/// let s = lq::solve(&p, &[0.0])?;
/// assert_eq!(s.du, [0.5, 0.5]); // both controls on the upper bound 1
/// # Ok::<(), ilqr_core::Error>(())
/// ```
#[derive(Debug, Clone, Copy)]
pub struct ControlBox<'a> {
    /// Lower bounds (m or N · m).
    pub lower: &'a [f64],
    /// Upper bounds (m or N · m).
    pub upper: &'a [f64],
    /// The controls the bounds are relative to (N · m), or zeros.
    pub offset: Option<&'a [f64]>,
}

impl<'a> ControlBox<'a> {
    /// The bounds `(lower, upper)` of knot `k`'s controls (m values each).
    #[inline]
    pub(crate) fn at(&self, k: usize, m: usize) -> (&'a [f64], &'a [f64]) {
        let side = |v: &'a [f64]| {
            if v.len() == m {
                v
            } else {
                &v[k * m..(k + 1) * m]
            }
        };
        (side(self.lower), side(self.upper))
    }
}

impl<'a> Lq<'a> {
    /// The problem of the dynamics `a`, `b` and the weights `lxx` (Q_k,
    /// k ≤ N) and `luu` (R_k), without affine, cross or linear terms and
    /// without bounds (add them with the `with_*` methods).
    ///
    /// ```
    /// use ilqr_core::lq::Lq;
    /// let p = Lq::new(1, 1, 2, &[1.0; 2], &[1.0; 2], &[1.0; 3], &[1.0; 2]);
    /// assert_eq!((p.state_dim, p.control_dim, p.horizon), (1, 1, 2));
    /// assert!(p.c.is_none() && p.bounds.is_none());
    /// ```
    pub fn new(
        state_dim: usize,
        control_dim: usize,
        horizon: usize,
        a: &'a [f64],
        b: &'a [f64],
        lxx: &'a [f64],
        luu: &'a [f64],
    ) -> Self {
        Self {
            state_dim,
            control_dim,
            horizon,
            a,
            b,
            c: None,
            lxx,
            luu,
            lux: None,
            lx: None,
            lu: None,
            bounds: None,
        }
    }

    /// The same problem with the affine term `c_k` of the dynamics.
    ///
    /// ```
    /// use ilqr_core::lq::Lq;
    /// let c = [0.5; 2];
    /// let p = Lq::new(1, 1, 2, &[1.0; 2], &[1.0; 2], &[1.0; 3], &[1.0; 2]).with_affine(&c);
    /// assert_eq!(p.c, Some(&c[..]));
    /// ```
    pub fn with_affine(mut self, c: &'a [f64]) -> Self {
        self.c = Some(c);
        self
    }

    /// The same problem with the cross term `S_k` (m × n per knot).
    ///
    /// ```
    /// use ilqr_core::lq::Lq;
    /// let s = [0.1; 2];
    /// let p = Lq::new(1, 1, 2, &[1.0; 2], &[1.0; 2], &[1.0; 3], &[1.0; 2]).with_cross(&s);
    /// assert!(p.validate().is_ok());
    /// ```
    pub fn with_cross(mut self, lux: &'a [f64]) -> Self {
        self.lux = Some(lux);
        self
    }

    /// The same problem with the linear terms `q_k` (k ≤ N) and `r_k`
    /// (`None`: zeros).
    ///
    /// ```
    /// use ilqr_core::lq::Lq;
    /// let q = [0.0, 0.0, -1.0];
    /// let p = Lq::new(1, 1, 2, &[1.0; 2], &[1.0; 2], &[1.0; 3], &[1.0; 2])
    ///     .with_linear(Some(&q), None);
    /// assert!(p.lu.is_none() && p.validate().is_ok());
    /// ```
    pub fn with_linear(mut self, lx: Option<&'a [f64]>, lu: Option<&'a [f64]>) -> Self {
        self.lx = lx;
        self.lu = lu;
        self
    }

    /// The same problem with box constraints on the controls.
    ///
    /// ```
    /// use ilqr_core::lq::{ControlBox, Lq};
    /// let p = Lq::new(1, 1, 2, &[1.0; 2], &[1.0; 2], &[1.0; 3], &[1.0; 2])
    ///     .with_bounds(ControlBox { lower: &[2.0], upper: &[1.0], offset: None });
    /// assert!(p.validate().is_err()); // lower > upper
    /// ```
    pub fn with_bounds(mut self, bounds: ControlBox<'a>) -> Self {
        self.bounds = Some(bounds);
        self
    }

    /// Checks every length, that every value is finite (bounds may be
    /// infinite, not NaN) and that no lower bound exceeds its upper one;
    /// errors name the field (`lq.a`, `lq.bounds.lower`, …).
    pub fn validate(&self) -> Result<(), Error> {
        let (n, m, big_n) = (self.state_dim, self.control_dim, self.horizon);
        if big_n == 0 {
            return Err(Error::ZeroHorizon);
        }
        if n == 0 || m == 0 {
            return Err(Error::Invalid {
                what: "lq",
                reason: format!(
                    "state and control dimensions must be at least 1, got n = {n}, m = {m}"
                ),
            });
        }
        let sized = |what: &'static str, v: &[f64], knots: usize, per: usize| {
            let len = knots.checked_mul(per).ok_or_else(|| Error::Invalid {
                what,
                reason: "its length overflows".into(),
            })?;
            check_len(what, v, len)?;
            check_finite(what, v)
        };
        sized("lq.a", self.a, big_n, n * n)?;
        sized("lq.b", self.b, big_n, n * m)?;
        sized("lq.lxx", self.lxx, big_n + 1, n * n)?;
        sized("lq.luu", self.luu, big_n, m * m)?;
        if let Some(c) = self.c {
            sized("lq.c", c, big_n, n)?;
        }
        if let Some(s) = self.lux {
            sized("lq.lux", s, big_n, m * n)?;
        }
        if let Some(q) = self.lx {
            sized("lq.lx", q, big_n + 1, n)?;
        }
        if let Some(r) = self.lu {
            sized("lq.lu", r, big_n, m)?;
        }
        if let Some(bx) = &self.bounds {
            for (what, v) in [("lq.bounds.lower", bx.lower), ("lq.bounds.upper", bx.upper)] {
                if v.len() != m && Some(v.len()) != big_n.checked_mul(m) {
                    return Err(Error::Invalid {
                        what,
                        reason: format!(
                            "expected m = {m} values (every knot) or N · m = {} (per knot), got {}",
                            big_n * m,
                            v.len()
                        ),
                    });
                }
                if let Some(i) = v.iter().position(|x| x.is_nan()) {
                    return Err(Error::NonFinite {
                        what,
                        index: i,
                        value: v[i],
                    });
                }
            }
            for k in 0..big_n {
                let (lo, hi) = bx.at(k, m);
                for i in 0..m {
                    if lo[i] > hi[i] {
                        return Err(Error::BoundsInverted {
                            index: k * m + i,
                            lower: lo[i],
                            upper: hi[i],
                        });
                    }
                }
            }
            if let Some(o) = bx.offset {
                sized("lq.bounds.offset", o, big_n, m)?;
            }
        }
        Ok(())
    }

    /// The cost `J` (see [`crate::lq`]) of the deviations `dx` ((N + 1) · n) and
    /// `du` (N · m); the constraints are not checked.
    ///
    /// ```
    /// use ilqr_core::lq::Lq;
    /// let p = Lq::new(1, 1, 1, &[1.0], &[1.0], &[0.0, 1.0], &[1.0]);
    /// // ½ u² + ½ x_1², x_1 = 1 + u
    /// assert_eq!(p.cost(&[1.0, 0.5], &[-0.5]).unwrap(), 0.125 + 0.125);
    /// ```
    pub fn cost(&self, dx: &[f64], du: &[f64]) -> Result<f64, Error> {
        let (n, m, big_n) = (self.state_dim, self.control_dim, self.horizon);
        check_len("dx", dx, (big_n + 1) * n)?;
        check_len("du", du, big_n * m)?;
        let quad = |w: &[f64], v: &[f64], r: usize| {
            (0..r)
                .map(|i| v[i] * linalg::dot(&w[i * r..(i + 1) * r], v))
                .sum::<f64>()
        };
        let mut j = 0.0;
        for k in 0..=big_n {
            let x = &dx[k * n..(k + 1) * n];
            j += 0.5 * quad(&self.lxx[k * n * n..(k + 1) * n * n], x, n);
            if let Some(q) = self.lx {
                j += linalg::dot(&q[k * n..(k + 1) * n], x);
            }
            if k == big_n {
                break;
            }
            let u = &du[k * m..(k + 1) * m];
            j += 0.5 * quad(&self.luu[k * m * m..(k + 1) * m * m], u, m);
            if let Some(s) = self.lux {
                let s = &s[k * m * n..(k + 1) * m * n];
                j += (0..m)
                    .map(|i| u[i] * linalg::dot(&s[i * n..(i + 1) * n], x))
                    .sum::<f64>();
            }
            if let Some(r) = self.lu {
                j += linalg::dot(&r[k * m..(k + 1) * m], u);
            }
        }
        Ok(j)
    }
}
