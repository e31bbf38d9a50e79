//! The methods: what each does in the two calls of an iteration of the
//! [driver](crate::driver) — `direction` and `step` — plus its `start` and
//! `finish`. Everything else (the loop, stopping rule, counting, records,
//! timers, observer, workspace) they share.
//!
//! Adding a method: write its file here implementing [`Algorithm`], add a
//! variant to [`Method`] with its name, and a line to [`build`]. Tests,
//! benchmarks, `table1` and the Python bindings read [`Method::ALL`].

use crate::driver::{Context, Direction, End, Step};
use crate::error::Error;
use crate::problem::{Cost, Dynamics};
use crate::stages::backward_pass::Expansion;
use crate::workspace::Workspace;

mod cgd;
mod ilqr;
mod ilqr_paper;
mod ode;

/// The optimisation method.
///
/// ```
/// use ilqr_core::Method;
/// assert_eq!(Method::default(), Method::Ilqr);
/// for method in Method::ALL {
///     assert_eq!(method.name().parse::<Method>().unwrap(), method);
/// }
/// assert!("newton".parse::<Method>().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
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
    /// Iterative LQG (Todorov & Li 2005): ILQR planning for the problem's
    /// [noise](crate::problem::noise) — the backward pass adds the
    /// linearised noise's terms (`Q_u += Σᵢ Cᵢᵀ S cᵢ`, `Q_uu += Σᵢ Cᵢᵀ S
    /// Cᵢ`), and the line search and the stopping rule measure the
    /// expected cost of the noisy closed loop (the cost plus `½ Σᵢ cᵢᵀ S
    /// cᵢ` per step), reported as [`Solution::expected_cost`]. With
    /// signal-dependent noise this is an extra, state-dependent control
    /// penalty, and the gains differ from ILQR's; without noise it is ILQR
    /// exactly.
    ///
    /// [`Solution::expected_cost`]: crate::Solution::expected_cost
    Ilqg,
}

impl Method {
    /// Every method, in the order of the paper's Table 1 (ODE, CGD, DDP,
    /// ILQR), then the paper's literal ILQR, then iLQG.
    pub const ALL: [Method; 6] = [
        Method::Ode,
        Method::Cgd,
        Method::Ddp,
        Method::Ilqr,
        Method::IlqrPaper,
        Method::Ilqg,
    ];

    /// The deterministic methods the paper compares (Table 1) and its
    /// literal ILQR: [`Method::ALL`] without iLQG.
    pub const DETERMINISTIC: [Method; 5] = [
        Method::Ode,
        Method::Cgd,
        Method::Ddp,
        Method::Ilqr,
        Method::IlqrPaper,
    ];

    /// The method's name as used in logs and the Python API.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ilqr => "ilqr",
            Method::IlqrPaper => "ilqr-paper",
            Method::Ddp => "ddp",
            Method::Cgd => "cgd",
            Method::Ode => "ode",
            Method::Ilqg => "ilqg",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = Error;
    /// Parses a [`Method::name`] (case-insensitive, `_` for `-`; `"paper"`
    /// for [`Method::IlqrPaper`]).
    fn from_str(s: &str) -> Result<Self, Error> {
        let key = s.to_ascii_lowercase().replace('_', "-");
        if key == "paper" {
            return Ok(Method::IlqrPaper);
        }
        Method::ALL
            .into_iter()
            .find(|m| m.name() == key)
            .ok_or_else(|| Error::Invalid {
                what: "method",
                reason: format!(
                    "unknown method {s:?}; expected one of {}",
                    crate::error::quoted_list(Method::ALL.iter().map(|m| m.name()))
                ),
            })
    }
}

/// One method: its part of every iteration. The [driver](crate::driver)
/// calls `start` once, then `direction` and `step` until its stopping rule
/// ends the loop, then `finish`.
pub(crate) trait Algorithm<D: Dynamics, C: Cost> {
    /// Prepares to iterate from the nominal trajectory in `cx.ws` (rolled
    /// out, of cost `cost`); keeps the regularisation of the previous solve
    /// if asked. Returns the cost of the iterate it starts from.
    fn start(
        &mut self,
        cx: &mut Context<'_, '_, D, C>,
        cost: f64,
        keep_regularization: bool,
    ) -> Result<f64, Error>;

    /// The search direction at the current iterate (of cost `cost`),
    /// computing the derivatives first if they are stale.
    fn direction(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64) -> Result<Direction, Error>;

    /// A step along the last direction from the current iterate (of cost
    /// `cost`), moving to the new iterate if one is accepted.
    fn step(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64) -> Result<Step, Error>;

    /// Leaves the iterate to return in `cx.ws` with its derivatives and
    /// feedback gains; returns its cost and gradient norm (`end` as the loop
    /// left them).
    fn finish(&mut self, cx: &mut Context<'_, '_, D, C>, end: End) -> Result<End, Error>;
}

/// A boxed method, sized for the problem of `ws`.
pub(crate) type Boxed<D, C> = Box<dyn Algorithm<D, C> + Send>;

/// Makes `method`'s state for the problem of `ws`, after checking that it
/// fits in memory.
pub(crate) fn build<D: Dynamics, C: Cost>(
    method: Method,
    ws: &Workspace,
) -> Result<Boxed<D, C>, Error> {
    let (n, m, knots) = (ws.n, ws.m, ws.horizon);
    // f64 values of the method's own buffers, per knot
    let per_knot = match method {
        Method::Ilqr | Method::Ddp | Method::Ilqg => 0,
        Method::IlqrPaper => n + m,
        Method::Cgd => n + 5 * m,
        Method::Ode => 18 * n * n + 12 * n + 2 * n * n + 5 * n * m + m,
    };
    crate::memory::check(crate::memory::mul_add(knots + 1, per_knot, 0), knots, n, m)?;
    Ok(match method {
        Method::Ilqr => Box::new(ilqr::Ilqr::new(Expansion::GaussNewton, false)),
        Method::Ddp => Box::new(ilqr::Ilqr::new(Expansion::SecondOrder, false)),
        Method::Ilqg => Box::new(ilqr::Ilqr::new(Expansion::GaussNewton, true)),
        Method::IlqrPaper => Box::new(ilqr_paper::IlqrPaper::new(ws)),
        Method::Cgd => Box::new(cgd::Cgd::new(ws)),
        Method::Ode => Box::new(ode::Ode::new(ws)),
    })
}
