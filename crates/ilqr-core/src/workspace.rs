//! The memory every method shares, sized once per problem so that the
//! iteration loop allocates nothing, in typed parts — the trajectory, its
//! linearisation, the policy and value function of the LQ subproblem, the
//! adjoint gradient, the Riccati scratch, the control bounds, DDP's second
//! derivatives and iLQG's noise — so that each stage's signature shows
//! which parts it reads and writes (Clarabel's solver blocks, Crocoddyl's
//! model-data / solver-data split). A method's own buffers live in its
//! struct, made once per solver.
//!
//! Matrices are row-major (see [`crate::problem::dynamics`]).

use crate::lq::{self, ControlBox, Lq, Policy, ValueFunction};
use crate::problem::Bounds;
use crate::solution::{NonFiniteAt, NonFiniteSource};

/// The sizes of a problem: n states, m controls, N steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Dims {
    pub n: usize,
    pub m: usize,
    pub horizon: usize,
}

/// The nominal trajectory (the current iterate) and a candidate one (a
/// forward pass's trial): states (N + 1) · n, controls N · m each.
#[derive(Debug, Clone)]
pub(crate) struct Trajectory {
    pub xs: Vec<f64>,
    pub us: Vec<f64>,
    pub xs_new: Vec<f64>,
    pub us_new: Vec<f64>,
}

impl Trajectory {
    /// Makes the candidate the nominal (and the old nominal the candidate).
    pub(crate) fn accept(&mut self) {
        std::mem::swap(&mut self.xs, &mut self.xs_new);
        std::mem::swap(&mut self.us, &mut self.us_new);
    }
}

/// The linearisation along the nominal (eq. 3): dynamics Jacobians and the
/// cost's quadratic expansion, index N of the cost's holding the terminal
/// cost's — the data of the LQ subproblem.
#[derive(Debug, Clone)]
pub(crate) struct Linearization {
    /// `A[k]` (n × n) and `B[k]` (n × m).
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub lx: Vec<f64>,
    pub lu: Vec<f64>,
    pub lxx: Vec<f64>,
    pub luu: Vec<f64>,
    pub lux: Vec<f64>,
    /// The cost's Gauss–Newton terminal Hessian (n × n), if it has one
    /// ([`Cost::terminal_gauss_newton_hessian`]): the Gauss–Newton backward
    /// pass uses it in place of the exact one in `lxx`.
    ///
    /// [`Cost::terminal_gauss_newton_hessian`]: crate::Cost::terminal_gauss_newton_hessian
    pub terminal_gauss_newton: Vec<f64>,
    /// Whether `terminal_gauss_newton` holds one (finite) for the nominal.
    pub has_terminal_gauss_newton: bool,
    /// Whether the solve asked for it (`Options::gauss_newton_cost`).
    pub gauss_newton_wanted: bool,
    /// The solve's control scale (NaN until its first linearisation):
    /// [`control_cost_scale`](crate::stages::linearize::control_cost_scale).
    pub control_scale: f64,
}

impl Linearization {
    /// Whether every derivative is finite.
    pub(crate) fn finite(&self) -> bool {
        [
            &self.a, &self.b, &self.lx, &self.lu, &self.lxx, &self.luu, &self.lux,
        ]
        .iter()
        .all(|v| crate::linalg::all_finite(v))
    }

    /// The first knot (in time) with a non-finite derivative, and whose:
    /// the dynamics' Jacobians before the cost's derivatives at a knot.
    pub(crate) fn first_non_finite(&self, dims: Dims) -> Option<NonFiniteAt> {
        let Dims { n, m, horizon } = dims;
        let bad = |v: &[f64], per: usize, k: usize| {
            !crate::linalg::all_finite(&v[k * per..(k + 1) * per])
        };
        (0..=horizon).find_map(|k| {
            let source = if k == horizon {
                let terminal = bad(&self.lx, n, k) || bad(&self.lxx, n * n, k);
                terminal.then_some(NonFiniteSource::TerminalCostDerivatives)?
            } else if bad(&self.a, n * n, k) || bad(&self.b, n * m, k) {
                NonFiniteSource::Jacobian
            } else if [
                bad(&self.lx, n, k),
                bad(&self.lu, m, k),
                bad(&self.lxx, n * n, k),
                bad(&self.luu, m * m, k),
                bad(&self.lux, m * n, k),
            ]
            .contains(&true)
            {
                NonFiniteSource::RunningCostDerivatives
            } else {
                return None;
            };
            Some(NonFiniteAt { source, knot: k })
        })
    }

    /// The LQ subproblem of this linearisation, with `bounds` on the
    /// controls if given.
    pub(crate) fn lq<'a>(&'a self, dims: Dims, bounds: Option<ControlBox<'a>>) -> Lq<'a> {
        Lq {
            state_dim: dims.n,
            control_dim: dims.m,
            horizon: dims.horizon,
            a: &self.a,
            b: &self.b,
            c: None,
            lxx: &self.lxx,
            luu: &self.luu,
            lux: Some(&self.lux),
            lx: Some(&self.lx),
            lu: Some(&self.lu),
            bounds,
        }
    }
}

/// The gradient of the total cost with respect to the controls (N · m) and
/// the costates `λ_{k+1}`, `λ_k` of the adjoint recursion.
#[derive(Debug, Clone)]
pub(crate) struct Adjoint {
    pub grad: Vec<f64>,
    pub costate: Vec<f64>,
    pub costate_prev: Vec<f64>,
}

/// The control bounds (±∞ where absent) and whether any is finite.
#[derive(Debug, Clone)]
pub(crate) struct ControlBounds {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub bounded: bool,
}

impl ControlBounds {
    /// The box of the LQ subproblem around the nominal controls `us`, if
    /// any bound is finite.
    pub(crate) fn around<'a>(&'a self, us: &'a [f64]) -> Option<ControlBox<'a>> {
        self.bounded.then_some(ControlBox {
            lower: &self.lower,
            upper: &self.upper,
            offset: Some(us),
        })
    }
}

/// DDP's second derivatives of the dynamics at one knot, contracted with
/// `V_x` (`V_x · f_xx`, `V_x · f_ux`, `V_x · f_uu`).
#[derive(Debug, Clone)]
pub(crate) struct SecondOrder {
    pub fxx: Vec<f64>,
    pub fux: Vec<f64>,
    pub fuu: Vec<f64>,
}

/// iLQG's noise along the nominal (empty without noise): p channels, `cᵢ`
/// (N · p · n) and `Cᵢ` (N · p · n · m) of the linearised noise, one
/// knot's directions (`h`, `g`) and their control derivatives, and
/// products.
#[derive(Debug, Clone, Default)]
pub(crate) struct NoiseBuffers {
    pub p: usize,
    pub c: Vec<f64>,
    pub cu: Vec<f64>,
    pub h: Vec<f64>,
    pub g: Vec<f64>,
    pub hu: Vec<f64>,
    pub gu: Vec<f64>,
    /// `V_xx cᵢ` (n) and `V_xx Cᵢ` (n × m) at one knot.
    pub vc: Vec<f64>,
    pub vcu: Vec<f64>,
    /// An n-vector temporary of the merit.
    pub tmp_n: Vec<f64>,
    /// The gradient of the cost alone (N · m), to which the merit's
    /// gradient adds the noise's.
    pub grad_j: Vec<f64>,
    /// `½ Σ_k Σᵢ cᵢᵀ V_xx cᵢ` of the last backward pass: the noise's share
    /// of the expected cost.
    pub cost: f64,
}

impl NoiseBuffers {
    fn new(n: usize, m: usize, knots: usize, p: usize) -> Self {
        if p == 0 {
            return Self::default();
        }
        let z = |len: usize| vec![0.0; len];
        Self {
            p,
            c: z(knots * p * n),
            cu: z(knots * p * n * m),
            h: z(p * n),
            g: z(p * m),
            hu: z(p * n * m),
            gu: z(p * m * m),
            vc: z(n),
            vcu: z(n * m),
            tmp_n: z(n),
            grad_j: z(knots * m),
            cost: 0.0,
        }
    }
}

/// Every part, sized for one problem (module docs).
#[derive(Debug, Clone)]
pub(crate) struct Workspace {
    pub dims: Dims,
    pub traj: Trajectory,
    pub lin: Linearization,
    /// The gains `K[k]` (m × n) and feedforward `k[k]` (m) of the last
    /// backward pass.
    pub policy: Policy,
    /// Its value function `V_k`, `v_k` (k ≤ N).
    pub value: ValueFunction,
    pub adjoint: Adjoint,
    /// The backward pass's per-knot scratch.
    pub riccati: lq::Workspace,
    pub bounds: ControlBounds,
    pub second: SecondOrder,
    pub noise: NoiseBuffers,
    /// A state deviation `δx` of the closed-loop forward pass (n).
    pub dx: Vec<f64>,
    /// The policy's gains and feedforward kept while a check of the
    /// second-order condition borrows the backward pass (empty until the
    /// first such check: it runs only at a zero gradient).
    pub kept_policy: Vec<f64>,
}

impl Workspace {
    /// The f64 values of a workspace and of the result of a solve
    /// (trajectories, gains), `None` if the count overflows.
    pub(crate) fn floats(n: usize, m: usize, horizon: usize, p: usize) -> Option<usize> {
        let noise = p.checked_mul(n)?.checked_mul(m + 1)?.checked_add(m)?;
        // the trajectory (nominal, candidate and the result's), the
        // linearisation, the policy (and the result's), the value function
        // and the gradient
        let per_knot = (3 * n * n + 4 * n * m + m * m + 5 * n + 8 * m + 1).checked_add(noise)?;
        let fixed = lq::Workspace::floats(n, m) + 16 * (n + m) * (n + m);
        crate::memory::mul_add(horizon.checked_add(1)?, per_knot, fixed)
    }

    /// A workspace for `horizon` steps of `n` states and `m` controls (and
    /// `p` noise channels, 0 without noise), after checking that it (and
    /// the result of a solve) fits in memory.
    pub(crate) fn new(
        n: usize,
        m: usize,
        horizon: usize,
        bounds: Option<&Bounds>,
        p: usize,
    ) -> Result<Self, crate::Error> {
        crate::memory::check(Self::floats(n, m, horizon, p), horizon, n, m)?;
        Ok(Self::sized(n, m, horizon, bounds, p))
    }

    fn sized(n: usize, m: usize, horizon: usize, bounds: Option<&Bounds>, p: usize) -> Self {
        let z = |len: usize| vec![0.0; len];
        let (lower, upper) = match bounds {
            Some(b) => (b.lower().to_vec(), b.upper().to_vec()),
            None => (vec![f64::NEG_INFINITY; m], vec![f64::INFINITY; m]),
        };
        let bounded = lower.iter().chain(&upper).any(|v| v.is_finite());
        let knots = horizon;
        Self {
            dims: Dims { n, m, horizon },
            traj: Trajectory {
                xs: z((knots + 1) * n),
                us: z(knots * m),
                xs_new: z((knots + 1) * n),
                us_new: z(knots * m),
            },
            lin: Linearization {
                a: z(knots * n * n),
                b: z(knots * n * m),
                lx: z((knots + 1) * n),
                lu: z(knots * m),
                lxx: z((knots + 1) * n * n),
                luu: z(knots * m * m),
                lux: z(knots * m * n),
                terminal_gauss_newton: z(n * n),
                has_terminal_gauss_newton: false,
                gauss_newton_wanted: false,
                control_scale: f64::NAN,
            },
            policy: Policy::new(n, m, knots),
            // every knot's only where iLQG's merit reads S_{k+1} = V_{k+1}
            value: if p > 0 {
                ValueFunction::new(n, knots)
            } else {
                ValueFunction::latest(n, knots)
            },
            adjoint: Adjoint {
                grad: z(knots * m),
                costate: z(n),
                costate_prev: z(n),
            },
            riccati: lq::Workspace::new(n, m),
            bounds: ControlBounds {
                lower,
                upper,
                bounded,
            },
            second: SecondOrder {
                fxx: z(n * n),
                fux: z(m * n),
                fuu: z(m * m),
            },
            noise: NoiseBuffers::new(n, m, knots, p),
            dx: z(n),
            kept_policy: Vec::new(),
        }
    }

    /// Resizes the per-knot buffers for `horizon` steps (the per-knot
    /// contents are not kept). Within the largest horizon the workspace has
    /// had, nothing is allocated: a shrinking-horizon controller solves
    /// ever shorter problems in the memory of the first.
    pub(crate) fn set_horizon(&mut self, horizon: usize) {
        let Dims { n, m, .. } = self.dims;
        let knots = horizon;
        let size = |v: &mut Vec<f64>, len: usize| v.resize(len, 0.0);
        let (t, l) = (&mut self.traj, &mut self.lin);
        for v in [&mut t.xs, &mut t.xs_new, &mut l.lx] {
            size(v, (knots + 1) * n);
        }
        for v in [&mut t.us, &mut t.us_new, &mut l.lu, &mut self.adjoint.grad] {
            size(v, knots * m);
        }
        size(&mut l.a, knots * n * n);
        size(&mut l.b, knots * n * m);
        size(&mut l.lxx, (knots + 1) * n * n);
        size(&mut l.luu, knots * m * m);
        size(&mut l.lux, knots * m * n);
        self.policy.set_horizon(knots);
        self.value.set_horizon(knots);
        let nb = &mut self.noise;
        if nb.p > 0 {
            let p = nb.p;
            size(&mut nb.c, knots * p * n);
            size(&mut nb.cu, knots * p * n * m);
            size(&mut nb.grad_j, knots * m);
        }
        self.dims.horizon = horizon;
    }
}
