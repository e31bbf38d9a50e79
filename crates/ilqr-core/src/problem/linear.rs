//! Linear (time-invariant or time-varying) discrete dynamics
//! `x[k+1] = A[k] x[k] + B[k] u[k] + c[k]`, with exact derivatives.

use crate::error::{check_finite, Error, ModelResult};
use crate::linalg;
use crate::problem::dynamics::{Dynamics, Hessians};

/// `x[k+1] = A[k] x[k] + B[k] u[k] + c[k]`.
///
/// Matrices are row-major: `a` holds one n × n matrix (time-invariant) or
/// `N` of them back to back (time-varying); likewise `b` (n × m each) and
/// the optional offset `c` (n each). With a [`QuadraticCost`](crate::QuadraticCost)
/// this is an LQR or tracking problem, solved exactly in one ILQR iteration.
///
/// ```
/// use ilqr_core::{Dynamics, LinearDynamics};
/// // double integrator, dt = 0.1
/// let sys = LinearDynamics::new(vec![1.0, 0.1, 0.0, 1.0], vec![0.0, 0.1], 2, 1).unwrap();
/// let mut next = [0.0; 2];
/// sys.step(&[1.0, 1.0], &[1.0], 0, &mut next).unwrap();
/// assert!((next[0] - 1.1).abs() < 1e-15 && (next[1] - 1.1).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct LinearDynamics {
    n: usize,
    m: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Option<Vec<f64>>,
    steps: usize,
}

impl LinearDynamics {
    /// Time-invariant (`a.len() == n²`, `b.len() == n·m`) or time-varying
    /// (`a.len() == N·n²`, `b.len() == N·n·m`, the same N) dynamics.
    pub fn new(a: Vec<f64>, b: Vec<f64>, n: usize, m: usize) -> Result<Self, Error> {
        if n == 0 || m == 0 {
            return Err(Error::Invalid {
                what: "LinearDynamics",
                reason: format!(
                    "state and control dimensions must be positive, got n = {n}, m = {m}"
                ),
            });
        }
        check_finite("A", &a)?;
        check_finite("B", &b)?;
        if a.is_empty() || !a.len().is_multiple_of(n * n) {
            return Err(Error::Invalid {
                what: "A",
                reason: format!("length {} is not a multiple of n² = {}", a.len(), n * n),
            });
        }
        let steps = a.len() / (n * n);
        if b.len() != steps * n * m {
            return Err(Error::Dimension {
                what: "B",
                expected: steps * n * m,
                got: b.len(),
            });
        }
        Ok(Self {
            n,
            m,
            a,
            b,
            c: None,
            steps,
        })
    }

    /// Adds an offset `c` (n, or N·n for time-varying dynamics).
    pub fn with_offset(mut self, c: Vec<f64>) -> Result<Self, Error> {
        check_finite("c", &c)?;
        if c.len() != self.n && c.len() != self.steps * self.n {
            return Err(Error::Dimension {
                what: "c",
                expected: self.steps * self.n,
                got: c.len(),
            });
        }
        self.c = Some(c);
        Ok(self)
    }

    /// Number of stored steps (1 if time-invariant); a time-varying system
    /// holds its last matrices beyond them.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The matrices `A[k]` (one n × n matrix, or [`steps`](Self::steps) of
    /// them back to back), row-major.
    ///
    /// ```
    /// use ilqr_core::LinearDynamics;
    /// let sys = LinearDynamics::new(vec![1.0, 0.1, 0.0, 1.0], vec![0.0, 0.1], 2, 1).unwrap();
    /// assert_eq!((sys.a(), sys.b(), sys.offset()), (&[1.0, 0.1, 0.0, 1.0][..], &[0.0, 0.1][..], None));
    /// ```
    pub fn a(&self) -> &[f64] {
        &self.a
    }

    /// The matrices `B[k]` (n × m each), row-major.
    pub fn b(&self) -> &[f64] {
        &self.b
    }

    /// The offset `c` (n, or [`steps`](Self::steps) · n), if any.
    pub fn offset(&self) -> Option<&[f64]> {
        self.c.as_deref()
    }

    /// The index of the matrices that step `k` uses: `min(k, steps − 1)`.
    pub(crate) fn matrix_index(&self, k: usize) -> usize {
        k.min(self.steps - 1)
    }

    fn at(&self, k: usize) -> (&[f64], &[f64]) {
        let (n, m) = (self.n, self.m);
        let k = k.min(self.steps - 1);
        (
            &self.a[k * n * n..(k + 1) * n * n],
            &self.b[k * n * m..(k + 1) * n * m],
        )
    }
}

impl Dynamics for LinearDynamics {
    fn state_dim(&self) -> usize {
        self.n
    }
    fn control_dim(&self) -> usize {
        self.m
    }
    fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        let (n, m) = (self.n, self.m);
        let (a, b) = self.at(k);
        match &self.c {
            Some(c) => {
                let kc = if c.len() == n {
                    0
                } else {
                    k.min(self.steps - 1)
                };
                x_next.copy_from_slice(&c[kc * n..(kc + 1) * n]);
            }
            None => x_next.fill(0.0),
        }
        linalg::add_matvec(x_next, a, x, n, n);
        linalg::add_matvec(x_next, b, u, n, m);
        Ok(())
    }
    fn jacobians(
        &self,
        _x: &[f64],
        _u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        let (ak, bk) = self.at(k);
        a.copy_from_slice(ak);
        b.copy_from_slice(bk);
        Ok(())
    }
    fn second_derivatives(
        &self,
        _x: &[f64],
        _u: &[f64],
        _k: usize,
        _w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        out.xx.fill(0.0);
        out.ux.fill(0.0);
        out.uu.fill(0.0);
        Ok(())
    }
}
