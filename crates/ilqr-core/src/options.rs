//! Solver options and the choice of method: [`Method`] names each method
//! (its implementation is in `methods/`), [`Options`] holds the settings
//! every method shares.

use crate::error::Error;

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
    /// exactly. With [`Options::noise_samples`] > 0 the objective is instead
    /// the sampled closed-loop cost (the sample-average approximation).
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

/// Options of a solve. Every field has a documented default
/// ([`Options::default`]).
///
/// ```
/// use ilqr_core::{Method, Options};
/// let opts = Options { max_iter: 50, method: Method::Ilqr, ..Options::default() };
/// assert!(opts.validate().is_ok());
/// ```
///
/// # Globalisation of ILQR and DDP
///
/// Far from a minimum the Gauss–Newton model of an iteration may promise
/// more than the nonlinear system gives; four settings decide what ILQR
/// does then, and near a minimum:
///
/// - **Line search** (`alpha_factor`, `alpha_min`, `accept_ratio`): the
///   forward pass tries α = 1, ½, ¼, … and takes the first step whose actual
///   reduction is positive and at least `accept_ratio` of the predicted one.
/// - **Levenberg–Marquardt μ** (`mu_init`, `mu_min`, `mu_max`, `mu_factor`):
///   `μ · s` is added to the diagonal of `Q_uu`, `s` the mean diagonal of the
///   control cost's Hessian `l_uu` along the first trajectory, so μ = 1
///   doubles the cost of control. μ grows by Tassa et al.'s accelerating
///   schedule when `Q_uu + μ s I` is not positive definite or no step is
///   accepted, and shrinks after every accepted step (to 0 below `mu_min`).
///   Being relative, it makes a solve scale-free: multiplying the cost by a
///   constant changes no iteration.
/// - **The first step** (`first_step_ratio`): a fresh solve's first step is
///   taken only if it achieves this fraction of its predicted reduction;
///   otherwise it is repeated with μ = `mu_min`. Where the first Gauss–Newton
///   step is far off (on the muscle arm it achieves 70% of its prediction),
///   that first step decides which local minimum the solve ends in.
/// - **Second-order terms near a minimum** (`second_order_below`): once
///   the projected gradient is below this fraction of its reference, the
///   backward pass adds the dynamics' second derivatives contracted with
///   `V_x` (DDP's expansion), turning Gauss–Newton's linear convergence
///   into Newton's.
///
/// How the defaults were chosen (`cargo run --release --bin table1 --
/// --convergence`: iterations until within 1e-6 of the run's final cost,
/// from the default start and the median over 20 seeded random starts,
/// and the share of the 21 starts ending within 1e-3 of the best cost found
/// on the muscle arm):
///
/// | setting | muscle arm | its final cost | random median | best minimum | torque arm | pendulum |
/// |---|---|---|---|---|---|---|
/// | before issue 11 (μ absolute, no first-step test, Gauss–Newton) | 61 | 3.58128e-6 | 47 | 14/21 | 5 | 13 |
/// | `second_order_below = 1e-5` alone | 50 | 3.58127e-6 | 47 | 14/21 | 5 | 7 |
/// | defaults (and `first_step_ratio = 0.9`) | 28 | 3.51891e-6 | 46 | 16/21 | 5 | 7 |
/// | `mu_init = 1, first_step_ratio = 0` | 27 | 3.51891e-6 | 45 | 20/21 | 5 | 6 |
///
/// The switch to second-order terms shortens the tail on every paper
/// problem, at the price of second derivatives (finite differences of the
/// Jacobians unless the model provides them — on the muscle arm a
/// second-order backward pass took 1.5 ms against 0.07 ms, an iteration
/// about 7× a Gauss–Newton one). Set `second_order_below = 0` for
/// Gauss–Newton throughout. Switching earlier (1e-3) let DDP's indefinite
/// Hessian slow the muscle arm down. The first-step test only ever
/// changed the first iteration (testing the first three steps, or every
/// step at 0.25, measured worse).
///
/// `mu_init = 1, first_step_ratio = 0` (regularising the first iteration
/// whatever it does) is the better setting for musculoskeletal models: on
/// the muscle arm 20 of 21 starts end in the best minimum (with the test
/// left on, `mu_init = 1` alone repeats that first step at μ = 4 and takes
/// 42 iterations). It is not the default because a linear-quadratic problem
/// is then no longer solved exactly in one iteration (it takes two); the
/// first-step test keeps that (the ratio is 1 there).
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Method (default [`Method::Ilqr`]).
    pub method: Method,
    /// Iteration limit (default 200).
    pub max_iter: usize,
    /// Stop when an accepted step changes the cost by less than
    /// `cost_tol · |J|`, or the backward pass predicts less (default 1e-12).
    /// The solve then counts as converged ([`Status::ConvergedCost`]) only
    /// if the projected gradient has also fallen to `cost_grad_tol` of its
    /// reference; otherwise it ends [`Status::Stalled`] (after an actual
    /// step) or goes on (after a prediction).
    ///
    /// [`Status::ConvergedCost`]: crate::Status::ConvergedCost
    /// [`Status::Stalled`]: crate::Status::Stalled
    pub cost_tol: f64,
    /// Stop when the infinity norm of the projected gradient of the total
    /// cost with respect to the control sequence falls below
    /// `grad_tol` times its initial value (default 1e-9).
    pub grad_tol: f64,
    /// The projected gradient, relative to its initial value, below which a
    /// stop by `cost_tol` counts as converged (default 1e-6): the guard
    /// against a cost that stops changing away from a minimum (a stalled
    /// method, a tiny regularised step).
    pub cost_grad_tol: f64,
    /// Initial Levenberg–Marquardt regularisation μ (default 0; at most
    /// `mu_max`). ILQR and DDP add `μ · s` to the diagonal of `Q_uu`, where
    /// `s` is the mean diagonal of the control cost's Hessian `l_uu` along
    /// the solve's first trajectory (1 if that is zero): μ is relative to the
    /// cost of control, so that scaling the cost scales nothing else.
    pub mu_init: f64,
    /// Smallest non-zero μ, relative like `mu_init`; a decrease below it
    /// sets μ to 0 (default 1).
    pub mu_min: f64,
    /// Largest μ, relative like `mu_init`; exceeding it ends the solve
    /// (default 1e10).
    pub mu_max: f64,
    /// Base factor of μ's adaptive schedule (default 2; Tassa et al. 2012).
    pub mu_factor: f64,
    /// ILQR only: once the projected gradient has fallen below this
    /// fraction of its reference, the backward pass adds the dynamics'
    /// second-order terms (DDP's expansion) for the rest of the solve, so
    /// that the last iterations converge like Newton's method instead of
    /// linearly like Gauss–Newton's (default 1e-5; 0 keeps Gauss–Newton
    /// throughout). An iteration whose second-order `Q_uu` is not positive
    /// definite at the current μ (a saddle, a ridge: Newton's model is not
    /// convex there) takes the Gauss–Newton pass instead, with its own
    /// regularisation (since issue 27: the 3-segment arm's hand reach to
    /// (−0.2, 0.4) 738 → 628 iterations, the paper arm's to (−0.2, 0.3)
    /// 106 → 82; the paper's problems unchanged). Costs the dynamics'
    /// second derivatives per iteration from then on (finite differences
    /// of the Jacobians unless the model provides them).
    pub second_order_below: f64,
    /// ILQR only: the first step of a solve (not of a warm start) is taken
    /// only if its actual cost reduction is at least this fraction of the
    /// predicted one; otherwise it is rejected and the iteration repeated
    /// with μ raised to `mu_min` (default 0.9; 0 accepts it as the line
    /// search does). Where μ cannot be raised (it is at `mu_max`) the step
    /// is taken. On a linear-quadratic problem the ratio is 1 and the
    /// first step stays exact.
    pub first_step_ratio: f64,
    /// ILQR (and iLQG) only: after an accepted step μ shrinks by Nielsen's
    /// rule, by the ratio ρ of the step's actual to its predicted
    /// reduction, `μ · max(1/3, 1 − (2ρ − 1)³)` (1, the default), or by
    /// Tassa's accelerating factor as before issue 27 (0; DDP always). On
    /// the convergence suite (`cargo run --release --example convergence`)
    /// it takes the restart at 1.001 × the muscle arm's optimum from 279
    /// iterations to 28 and the 3-segment arm's hand reaches from 1558,
    /// 920, 260, 268 to 738, 161, 195, 159, leaving the paper's problems'
    /// default solves as they were; on DDP it measured worse.
    pub mu_ratio_decrease: f64,
    /// ILQR (and iLQG) only: 1 makes the Gauss–Newton backward pass take the
    /// cost's Gauss–Newton terminal Hessian where it gives one
    /// ([`Cost::terminal_gauss_newton_hessian`]: the hand cost's `w_h JᵀJ`),
    /// 0 (the default) the exact one. Measured on the convergence suite
    /// (BENCHMARKS.md, "Convergence from any start"): 1 takes the 3-segment
    /// arm's four hand reaches from 628, 154, 209, 142 iterations to 135,
    /// 44, 40, 33, two of them to minima 3 % and 17 % above DDP's; but the
    /// paper arm's reach to (−0.2, 0.3) then ends `no_descent` at a
    /// stationary point at 3.66e-5 (a saddle: DDP cannot leave it either)
    /// where the exact Hessian's solve converges in 82 iterations to
    /// 4.25e-6. Blind to the hand term's negative curvature, Gauss–Newton
    /// can be drawn to saddles on far reaches.
    ///
    /// [`Cost::terminal_gauss_newton_hessian`]: crate::Cost::terminal_gauss_newton_hessian
    pub gauss_newton_cost: f64,
    /// Line search: first step 1, multiplied by `alpha_factor` (default 0.5)
    /// down to `alpha_min` (default 1e-4).
    pub alpha_factor: f64,
    /// Smallest step of the line search (default 1e-4).
    pub alpha_min: f64,
    /// A step is accepted when the actual cost reduction is positive and at
    /// least `accept_ratio` times the reduction the backward pass predicts
    /// (default 1e-4; in `[0, 1)`).
    pub accept_ratio: f64,
    /// Wall-clock limit of a solve in seconds (default ∞, none): the solve
    /// stops after the first iteration that ends past it, with
    /// [`Status::TimeLimit`] and the best iterate so far (positive; ∞ for
    /// no limit).
    ///
    /// [`Status::TimeLimit`]: crate::Status::TimeLimit
    pub max_time: f64,
    /// iLQG only: the number of noisy closed-loop trials of its sampled
    /// objective (default 0: the linearised expected cost). With `S > 0`
    /// the objective of the line search and of the acceptance test is the
    /// mean cost of `S` trials of the nonlinear system on fixed draws — the
    /// trials `0 .. S` of [`simulate`](crate::simulate()) with seed
    /// [`NOISE_SAMPLE_SEED`], the bounds clamping
    /// the commanded and the noisy control — under the returned policy
    /// (the nominal with its unregularised gains), the directions those of
    /// the linearised model; [`Solution::expected_cost`] is then the mean
    /// of `S` fresh trials with its standard error
    /// ([`ExpectedCost::Sampled`]), and the status is never a converged one
    /// (the stopping tests are the linearised model's). Start it from a
    /// linearised iLQG solve's controls: from a poor start the linearised
    /// directions rarely lower the sampled cost (BENCHMARKS.md, "iLQG under simulation":
    /// from the linearised solution it beats ILQR's gains on the muscle arm
    /// at every σ measured, 16× at σ = 0.5). A whole number `0 ≤ S < 2³²`.
    ///
    /// [`Solution::expected_cost`]: crate::Solution::expected_cost
    /// [`ExpectedCost::Sampled`]: crate::ExpectedCost::Sampled
    pub noise_samples: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            method: Method::Ilqr,
            max_iter: 200,
            cost_tol: 1e-12,
            grad_tol: 1e-9,
            cost_grad_tol: 1e-6,
            mu_init: 0.0,
            mu_min: 1.0,
            mu_max: 1e10,
            mu_factor: 2.0,
            second_order_below: 1e-5,
            first_step_ratio: 0.9,
            mu_ratio_decrease: 1.0,
            gauss_newton_cost: 0.0,
            alpha_factor: 0.5,
            alpha_min: 1e-4,
            accept_ratio: 1e-4,
            max_time: f64::INFINITY,
            noise_samples: 0,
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
            ("cost_grad_tol", self.cost_grad_tol),
            ("mu_init", self.mu_init),
            ("accept_ratio", self.accept_ratio),
            ("second_order_below", self.second_order_below),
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
        if self.mu_init > self.mu_max {
            return bad(
                "mu_init",
                format!(
                    "must be at most mu_max = {}, got {}",
                    self.mu_max, self.mu_init
                ),
            );
        }
        if self.accept_ratio >= 1.0 {
            return bad(
                "accept_ratio",
                format!(
                    "must be below 1 (a step is accepted when it achieves this fraction of the \
                     predicted reduction), got {}",
                    self.accept_ratio
                ),
            );
        }
        if !(self.first_step_ratio >= 0.0 && self.first_step_ratio < 1.0) {
            return bad(
                "first_step_ratio",
                format!("must be in [0, 1), got {}", self.first_step_ratio),
            );
        }
        if !(self.mu_ratio_decrease == 0.0 || self.mu_ratio_decrease == 1.0) {
            return bad(
                "mu_ratio_decrease",
                format!(
                    "must be 1 (Nielsen's ratio rule) or 0 (Tassa's factor), got {}",
                    self.mu_ratio_decrease
                ),
            );
        }
        if !(self.gauss_newton_cost == 0.0 || self.gauss_newton_cost == 1.0) {
            return bad(
                "gauss_newton_cost",
                format!(
                    "must be 1 (the cost's Gauss-Newton terminal Hessian) or 0 (the exact one), got {}",
                    self.gauss_newton_cost
                ),
            );
        }
        if self.max_time.is_nan() || self.max_time <= 0.0 {
            return bad(
                "max_time",
                format!(
                    "must be positive (seconds; inf for no limit), got {}",
                    self.max_time
                ),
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

/// The seed of iLQG's sampled objective ([`Options::noise_samples`]): its
/// trials are [`simulate`](crate::simulate())'s trials `0 .. S` with this
/// seed (simulate with another seed to check a policy on draws it was not
/// optimised on).
pub const NOISE_SAMPLE_SEED: u64 = 0x1_1C06;

/// The numeric options by name, each with a reader and a writer: the one
/// table [`Options::get`], [`Options::set`] and the bindings use.
type Field = (&'static str, fn(&Options) -> f64, fn(&mut Options, f64));

const FIELDS: [Field; 17] = [
    (
        "max_iter",
        |o| o.max_iter as f64,
        |o, v| o.max_iter = v as usize,
    ),
    ("cost_tol", |o| o.cost_tol, |o, v| o.cost_tol = v),
    ("grad_tol", |o| o.grad_tol, |o, v| o.grad_tol = v),
    (
        "cost_grad_tol",
        |o| o.cost_grad_tol,
        |o, v| o.cost_grad_tol = v,
    ),
    ("mu_init", |o| o.mu_init, |o, v| o.mu_init = v),
    ("mu_min", |o| o.mu_min, |o, v| o.mu_min = v),
    ("mu_max", |o| o.mu_max, |o, v| o.mu_max = v),
    ("mu_factor", |o| o.mu_factor, |o, v| o.mu_factor = v),
    (
        "second_order_below",
        |o| o.second_order_below,
        |o, v| o.second_order_below = v,
    ),
    (
        "first_step_ratio",
        |o| o.first_step_ratio,
        |o, v| o.first_step_ratio = v,
    ),
    (
        "mu_ratio_decrease",
        |o| o.mu_ratio_decrease,
        |o, v| o.mu_ratio_decrease = v,
    ),
    (
        "gauss_newton_cost",
        |o| o.gauss_newton_cost,
        |o, v| o.gauss_newton_cost = v,
    ),
    (
        "alpha_factor",
        |o| o.alpha_factor,
        |o, v| o.alpha_factor = v,
    ),
    ("alpha_min", |o| o.alpha_min, |o, v| o.alpha_min = v),
    (
        "accept_ratio",
        |o| o.accept_ratio,
        |o, v| o.accept_ratio = v,
    ),
    ("max_time", |o| o.max_time, |o, v| o.max_time = v),
    (
        "noise_samples",
        |o| o.noise_samples as f64,
        |o, v| o.noise_samples = v as usize,
    ),
];

impl Options {
    /// The names of the numeric options, in the order of the fields.
    ///
    /// ```
    /// use ilqr_core::Options;
    /// assert!(Options::names().any(|n| n == "mu_init"));
    /// ```
    pub fn names() -> impl Iterator<Item = &'static str> {
        FIELDS.iter().map(|f| f.0)
    }

    /// The value of the numeric option `name` (`max_iter` as a float), or
    /// `None` for an unknown name.
    ///
    /// ```
    /// use ilqr_core::Options;
    /// assert_eq!(Options::default().get("max_iter"), Some(200.0));
    /// assert_eq!(Options::default().get("speed"), None);
    /// ```
    pub fn get(&self, name: &str) -> Option<f64> {
        FIELDS.iter().find(|f| f.0 == name).map(|f| (f.1)(self))
    }

    /// Sets the numeric option `name` to `value`. The name must be one of
    /// [`Options::names`]; `max_iter` takes a whole number `0 ≤ v < 2⁵³`;
    /// the ranges of the others are checked by [`Options::validate`].
    ///
    /// ```
    /// use ilqr_core::Options;
    /// let mut o = Options::default();
    /// o.set("mu_init", 1e-6).unwrap();
    /// o.set("max_iter", 50.0).unwrap();
    /// assert_eq!((o.mu_init, o.max_iter), (1e-6, 50));
    /// assert!(o.set("max_iter", 2.5).is_err());
    /// assert!(o.set("speed", 1.0).is_err());
    /// ```
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), Error> {
        let Some(field) = FIELDS.iter().find(|f| f.0 == name) else {
            return Err(Error::Invalid {
                what: "options",
                reason: format!(
                    "unknown option {name:?}; the options are {}",
                    crate::error::quoted_list(Self::names())
                ),
            });
        };
        if field.0 == "noise_samples"
            && !((0.0..4_294_967_296.0).contains(&value) && value.fract() == 0.0)
        {
            return Err(Error::Invalid {
                what: "noise_samples",
                reason: format!("must be a whole number from 0 to 2^32 - 1, got {value}"),
            });
        }
        if field.0 == "max_iter"
            && !((0.0..9.007_199_254_740_992e15).contains(&value) && value.fract() == 0.0)
        {
            return Err(Error::Invalid {
                what: "max_iter",
                reason: format!("must be a whole number from 0 to 2^53, got {value}"),
            });
        }
        (field.2)(self, value);
        Ok(())
    }
}
