//! The memory every method shares, sized once per problem so that the
//! iteration loop allocates nothing. (A method's own buffers live in its
//! struct, made once per solver.)

use crate::problem::Bounds;
use crate::stages::box_qp::BoxQp;

/// Trajectory buffers, derivatives along the trajectory, gains and the
/// backward pass's temporaries. Matrices are row-major (see
/// [`crate::problem::dynamics`]).
#[derive(Debug, Clone)]
pub(crate) struct Workspace {
    pub n: usize,
    pub m: usize,
    pub horizon: usize,
    /// Nominal states (N + 1) n and controls N m.
    pub xs: Vec<f64>,
    pub us: Vec<f64>,
    /// Candidate trajectory of the forward pass.
    pub xs_new: Vec<f64>,
    pub us_new: Vec<f64>,
    /// Dynamics Jacobians A[k] (n × n) and B[k] (n × m) along the nominal.
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    /// Cost derivatives along the nominal; index N holds the terminal cost's.
    pub lx: Vec<f64>,
    pub lu: Vec<f64>,
    pub lxx: Vec<f64>,
    pub luu: Vec<f64>,
    pub lux: Vec<f64>,
    /// Feedback gains K[k] (m × n) and feedforward k[k] (m).
    pub gains: Vec<f64>,
    pub ff: Vec<f64>,
    /// Gradient of the total cost with respect to the controls (N m).
    pub grad: Vec<f64>,
    /// Backward pass: the value function's expansion `V_x`, `V_xx` at the
    /// next step, the Q-function's blocks, `Q_uu + μI`, and products.
    pub vx: Vec<f64>,
    pub vxx: Vec<f64>,
    pub qx: Vec<f64>,
    pub qu: Vec<f64>,
    pub qxx: Vec<f64>,
    pub quu: Vec<f64>,
    pub quu_reg: Vec<f64>,
    /// The solve's control scale (NaN until its first linearisation):
    /// [`control_cost_scale`](crate::stages::linearize::control_cost_scale).
    pub control_scale: f64,
    pub qux: Vec<f64>,
    /// `V_xx A` (n × n) and `V_xx B` (n × m).
    pub vxx_a: Vec<f64>,
    pub vxx_b: Vec<f64>,
    /// `−[Q_u Q_ux]` (m × (n + 1)), solved in place for `[k K]`.
    pub rhs: Vec<f64>,
    /// An m × n temporary (gain rows, `Q_uu K + Q_ux`).
    pub tmp_mn: Vec<f64>,
    /// An m-vector temporary (`Q_uu k + Q_u`, a control step).
    pub tmp_m: Vec<f64>,
    /// Costates `λ_{k+1}` and `λ_k` of the adjoint recursion.
    pub costate: Vec<f64>,
    pub costate_prev: Vec<f64>,
    /// A state deviation `δx` (forward passes), and an n-vector temporary.
    pub dx: Vec<f64>,
    pub tmp_n: Vec<f64>,
    /// DDP's contracted second derivatives of the dynamics.
    pub fxx: Vec<f64>,
    pub fux: Vec<f64>,
    pub fuu: Vec<f64>,
    pub box_qp: BoxQp,
    /// Control bounds (±∞ where absent) and whether any is finite.
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub bounded: bool,
    /// The box of the control step `δu` at one knot.
    pub du_lo: Vec<f64>,
    pub du_hi: Vec<f64>,
    /// iLQG's noise along the nominal (empty without noise): p channels,
    /// `cᵢ` (N · p · n) and `Cᵢ` (N · p · n · m) of the linearised noise,
    /// `V_xx` of the step after each knot (N · n²) for the expected-cost
    /// merit, and one knot's directions (`h`, `g`) and their control
    /// derivatives.
    pub noise: NoiseBuffers,
}

/// iLQG's buffers ([`Workspace::noise`]).
#[derive(Debug, Clone, Default)]
pub(crate) struct NoiseBuffers {
    pub p: usize,
    pub c: Vec<f64>,
    pub cu: Vec<f64>,
    pub s_next: Vec<f64>,
    pub h: Vec<f64>,
    pub g: Vec<f64>,
    pub hu: Vec<f64>,
    pub gu: Vec<f64>,
    /// `V_xx cᵢ` (n) and `V_xx Cᵢ` (n × m) at one knot.
    pub vc: Vec<f64>,
    /// The gradient of the cost alone (N · m), to which the merit's
    /// gradient adds the noise's.
    pub grad_j: Vec<f64>,
    pub vcu: Vec<f64>,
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
            s_next: z(knots * n * n),
            h: z(p * n),
            g: z(p * m),
            hu: z(p * n * m),
            gu: z(p * m * m),
            vc: z(n),
            vcu: z(n * m),
            grad_j: z(knots * m),
            cost: 0.0,
        }
    }
}

impl Workspace {
    /// The f64 values of a workspace and of the result of a solve
    /// (trajectories, gains), `None` if the count overflows.
    pub(crate) fn floats(n: usize, m: usize, horizon: usize, p: usize) -> Option<usize> {
        let noise = p
            .checked_mul(n)?
            .checked_mul(m + 1)?
            .checked_add(n * n + m)?;
        let per_knot = (2 * n * n + 4 * n * m + m * m + 4 * n + 8 * m)
            .checked_add(4 * n)?
            .checked_add(noise)?;
        crate::memory::mul_add(horizon.checked_add(1)?, per_knot, 16 * (n + m) * (n + m))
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
            n,
            m,
            horizon,
            xs: z((knots + 1) * n),
            us: z(knots * m),
            xs_new: z((knots + 1) * n),
            us_new: z(knots * m),
            a: z(knots * n * n),
            b: z(knots * n * m),
            lx: z((knots + 1) * n),
            lu: z(knots * m),
            lxx: z((knots + 1) * n * n),
            luu: z(knots * m * m),
            lux: z(knots * m * n),
            gains: z(knots * m * n),
            ff: z(knots * m),
            grad: z(knots * m),
            vx: z(n),
            vxx: z(n * n),
            qx: z(n),
            qu: z(m),
            qxx: z(n * n),
            quu: z(m * m),
            quu_reg: z(m * m),
            control_scale: f64::NAN,
            qux: z(m * n),
            vxx_a: z(n * n),
            vxx_b: z(n * m),
            rhs: z(m * (n + 1)),
            tmp_mn: z(m * n),
            tmp_m: z(m),
            costate: z(n),
            costate_prev: z(n),
            dx: z(n),
            tmp_n: z(n),
            fxx: z(n * n),
            fux: z(m * n),
            fuu: z(m * m),
            box_qp: BoxQp::new(m),
            lower,
            upper,
            bounded,
            du_lo: z(m),
            du_hi: z(m),
            noise: NoiseBuffers::new(n, m, knots, p),
        }
    }

    /// Resizes the per-knot buffers for `horizon` steps (the per-knot
    /// contents are not kept). Within the largest horizon the workspace has
    /// had, nothing is allocated: a shrinking-horizon controller solves
    /// ever shorter problems in the memory of the first.
    pub(crate) fn set_horizon(&mut self, horizon: usize) {
        let (n, m, knots) = (self.n, self.m, horizon);
        let size = |v: &mut Vec<f64>, len: usize| v.resize(len, 0.0);
        for v in [&mut self.xs, &mut self.xs_new, &mut self.lx] {
            size(v, (knots + 1) * n);
        }
        for v in [
            &mut self.us,
            &mut self.us_new,
            &mut self.lu,
            &mut self.ff,
            &mut self.grad,
        ] {
            size(v, knots * m);
        }
        size(&mut self.a, knots * n * n);
        size(&mut self.b, knots * n * m);
        size(&mut self.lxx, (knots + 1) * n * n);
        size(&mut self.luu, knots * m * m);
        size(&mut self.lux, knots * m * n);
        size(&mut self.gains, knots * m * n);
        let nb = &mut self.noise;
        if nb.p > 0 {
            let p = nb.p;
            size(&mut nb.c, knots * p * n);
            size(&mut nb.cu, knots * p * n * m);
            size(&mut nb.s_next, knots * n * n);
            size(&mut nb.grad_j, knots * m);
        }
        self.horizon = horizon;
    }

    /// Whether every derivative along the nominal is finite.
    pub(crate) fn derivatives_finite(&self) -> bool {
        [
            &self.a, &self.b, &self.lx, &self.lu, &self.lxx, &self.luu, &self.lux,
        ]
        .iter()
        .all(|v| crate::linalg::all_finite(v))
    }

    /// Zeroes the gains and feedforward unless all are finite, so that a
    /// solve never returns a NaN feedback law.
    pub(crate) fn clear_non_finite_gains(&mut self) {
        let finite = crate::linalg::all_finite;
        if !finite(&self.gains) || !finite(&self.ff) {
            self.gains.fill(0.0);
            self.ff.fill(0.0);
        }
    }
}
