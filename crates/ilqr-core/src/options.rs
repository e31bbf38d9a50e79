//! Solver options and the choice of method.

use crate::error::Error;

/// The optimisation method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Method {
    /// Iterative LQR (the default): the Gauss–Newton backward pass — the
    /// Riccati recursion of eq. (13)–(18) generalised to any cost through its
    /// quadratic expansion — with Levenberg–Marquardt regularisation, a
    /// box-QP for bounded controls, and a line-searched forward pass on the
    /// nonlinear system.
    #[default]
    Ilqr,
    /// ILQR exactly as written in section 2 of the paper: `δu` from eq. (12)
    /// applied to the linearised system (19), then the new nominal trajectory
    /// by open-loop rollout of `u + δu` (clipped to the bounds). No
    /// regularisation, no line search: kept for fidelity to Table 1; it may
    /// diverge, and then its status says so. With active bounds the clipped
    /// update can stall short of the constrained optimum (its cost then stops
    /// changing); use [`Method::Ilqr`] for bounded problems.
    IlqrPaper,
    /// Differential dynamic programming (Jacobson & Mayne 1970): the ILQR
    /// backward pass plus the second-order dynamics terms `V_x · f_xx`,
    /// `V_x · f_ux`, `V_x · f_uu`.
    Ddp,
    /// Nonlinear conjugate gradient (Polak–Ribière+, strong Wolfe line
    /// search) on the control sequence, with the gradient from the adjoint
    /// recursion of the Maximum Principle; bounds by projection.
    Cgd,
    /// The Maximum Principle as a two-point boundary-value problem in
    /// states and costates, the controls eliminated by pointwise
    /// minimisation of the Hamiltonian, solved by a damped Newton method.
    Ode,
}

impl Method {
    /// The method's name as used in logs and the Python API.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ilqr => "ilqr",
            Method::IlqrPaper => "ilqr-paper",
            Method::Ddp => "ddp",
            Method::Cgd => "cgd",
            Method::Ode => "ode",
        }
    }
}

impl std::str::FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        match s.to_ascii_lowercase().as_str() {
            "ilqr" => Ok(Method::Ilqr),
            "ilqr-paper" | "ilqr_paper" | "paper" => Ok(Method::IlqrPaper),
            "ddp" => Ok(Method::Ddp),
            "cgd" => Ok(Method::Cgd),
            "ode" => Ok(Method::Ode),
            other => Err(Error::Invalid {
                what: "method",
                reason: format!(
                    "unknown method {other:?}; expected one of \"ilqr\", \"ilqr-paper\", \"ddp\", \"cgd\", \"ode\""
                ),
            }),
        }
    }
}

/// Options of a solve. Every field has a documented default
/// ([`Options::default`]).
///
/// ```
/// use ilqr_core::{Method, Options};
/// let opts = Options { max_iter: 50, method: Method::Ilqr, ..Options::default() };
/// assert!(opts.validate().is_ok());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Method (default [`Method::Ilqr`]).
    pub method: Method,
    /// Iteration limit (default 200).
    pub max_iter: usize,
    /// Stop when an accepted step changes the cost by less than
    /// `cost_tol · |J|`, or the backward pass predicts less (default 1e-12).
    pub cost_tol: f64,
    /// Stop when the infinity norm of the projected gradient of the total
    /// cost with respect to the control sequence falls below
    /// `grad_tol` times its initial value (default 1e-9).
    pub grad_tol: f64,
    /// Initial Levenberg–Marquardt regularisation μ added to `Q_uu`
    /// (default 0).
    pub mu_init: f64,
    /// Smallest non-zero μ; a decrease below it sets μ to 0 (default 1e-6).
    pub mu_min: f64,
    /// Largest μ; exceeding it ends the solve (default 1e10).
    pub mu_max: f64,
    /// Base factor of μ's adaptive schedule (default 2; Tassa et al. 2012).
    pub mu_factor: f64,
    /// Line search: first step 1, multiplied by `alpha_factor` (default 0.5)
    /// down to `alpha_min` (default 1e-4).
    pub alpha_factor: f64,
    /// Smallest step of the line search (default 1e-4).
    pub alpha_min: f64,
    /// A step is accepted when the actual cost reduction is positive and at
    /// least `accept_ratio` times the reduction the backward pass predicts
    /// (default 1e-4).
    pub accept_ratio: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            method: Method::Ilqr,
            max_iter: 200,
            cost_tol: 1e-12,
            grad_tol: 1e-9,
            mu_init: 0.0,
            mu_min: 1e-6,
            mu_max: 1e10,
            mu_factor: 2.0,
            alpha_factor: 0.5,
            alpha_min: 1e-4,
            accept_ratio: 1e-4,
        }
    }
}

impl Options {
    /// Checks every option's range.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |what: &'static str, reason: String| Err(Error::Invalid { what, reason });
        let nonneg = [
            ("cost_tol", self.cost_tol),
            ("grad_tol", self.grad_tol),
            ("mu_init", self.mu_init),
            ("accept_ratio", self.accept_ratio),
        ];
        for (what, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return bad(what, format!("must be finite and non-negative, got {v}"));
            }
        }
        if !(self.mu_min.is_finite() && self.mu_min > 0.0) {
            return bad("mu_min", format!("must be positive, got {}", self.mu_min));
        }
        if self.mu_max.is_nan() || self.mu_max < self.mu_min {
            return bad(
                "mu_max",
                format!("must be at least mu_min, got {}", self.mu_max),
            );
        }
        if !(self.mu_factor.is_finite() && self.mu_factor > 1.0) {
            return bad(
                "mu_factor",
                format!("must be greater than 1, got {}", self.mu_factor),
            );
        }
        if !(self.alpha_factor > 0.0 && self.alpha_factor < 1.0) {
            return bad(
                "alpha_factor",
                format!("must be in (0, 1), got {}", self.alpha_factor),
            );
        }
        if !(self.alpha_min > 0.0 && self.alpha_min <= 1.0) {
            return bad(
                "alpha_min",
                format!("must be in (0, 1], got {}", self.alpha_min),
            );
        }
        Ok(())
    }
}
