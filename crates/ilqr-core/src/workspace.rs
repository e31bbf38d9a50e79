//! All memory a solve needs, sized once per problem so that the iteration
//! loop allocates nothing.

use crate::box_qp::BoxQp;
use crate::problem::Bounds;

/// Trajectory buffers, derivatives along the trajectory, gains and the
/// backward pass's temporaries. Matrices are row-major (see
/// [`crate::dynamics`]).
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
    /// Best trajectory seen (for methods without monotone descent).
    pub xs_best: Vec<f64>,
    pub us_best: Vec<f64>,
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
    /// Gradient of the total cost with respect to the controls.
    pub grad: Vec<f64>,
    /// Backward-pass temporaries.
    pub vx: Vec<f64>,
    pub vxx: Vec<f64>,
    pub qx: Vec<f64>,
    pub qu: Vec<f64>,
    pub qxx: Vec<f64>,
    pub quu: Vec<f64>,
    pub quu_reg: Vec<f64>,
    pub qux: Vec<f64>,
    pub va: Vec<f64>,
    pub vb: Vec<f64>,
    pub wmn: Vec<f64>,
    pub tm: Vec<f64>,
    pub lam: Vec<f64>,
    pub lam2: Vec<f64>,
    pub dx: Vec<f64>,
    pub fxx: Vec<f64>,
    pub fux: Vec<f64>,
    pub fuu: Vec<f64>,
    pub box_qp: BoxQp,
    /// Control bounds (±∞ where absent) and whether any is finite.
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub bounded: bool,
    pub du_lo: Vec<f64>,
    pub du_hi: Vec<f64>,
    /// Gradient-method buffers (N m): search direction, gradient at the
    /// current iterate, previous projected gradient, blocked components.
    pub dir: Vec<f64>,
    pub grad_cur: Vec<f64>,
    pub grad_old: Vec<f64>,
    pub blocked: Vec<bool>,
}

impl Workspace {
    pub(crate) fn new(n: usize, m: usize, horizon: usize, bounds: Option<&Bounds>) -> Self {
        let z = |len: usize| vec![0.0; len];
        let big_n = horizon;
        let (lower, upper) = match bounds {
            Some(b) => (b.lower().to_vec(), b.upper().to_vec()),
            None => (vec![f64::NEG_INFINITY; m], vec![f64::INFINITY; m]),
        };
        let bounded = lower.iter().chain(&upper).any(|v| v.is_finite());
        Self {
            n,
            m,
            horizon,
            xs: z((big_n + 1) * n),
            us: z(big_n * m),
            xs_new: z((big_n + 1) * n),
            us_new: z(big_n * m),
            xs_best: z((big_n + 1) * n),
            us_best: z(big_n * m),
            a: z(big_n * n * n),
            b: z(big_n * n * m),
            lx: z((big_n + 1) * n),
            lu: z(big_n * m),
            lxx: z((big_n + 1) * n * n),
            luu: z(big_n * m * m),
            lux: z(big_n * m * n),
            gains: z(big_n * m * n),
            ff: z(big_n * m),
            grad: z(big_n * m),
            vx: z(n),
            vxx: z(n * n),
            qx: z(n),
            qu: z(m),
            qxx: z(n * n),
            quu: z(m * m),
            quu_reg: z(m * m),
            qux: z(m * n),
            va: z(n * n),
            vb: z(n * m),
            wmn: z(m * n),
            tm: z(m),
            lam: z(n),
            lam2: z(n),
            dx: z(n),
            fxx: z(n * n),
            fux: z(m * n),
            fuu: z(m * m),
            box_qp: BoxQp::new(m),
            lower,
            upper,
            bounded,
            du_lo: z(m),
            du_hi: z(m),
            dir: z(big_n * m),
            grad_cur: z(big_n * m),
            grad_old: z(big_n * m),
            blocked: vec![false; big_n * m],
        }
    }
}

/// Clamps one control, or a flat sequence of them, into `[lower, upper]`
/// (the bounds of one control). A free function so that callers can clamp a
/// workspace buffer while borrowing the workspace's bounds.
pub(crate) fn clamp_controls(lower: &[f64], upper: &[f64], us: &mut [f64]) {
    for u in us.chunks_mut(lower.len()) {
        for ((v, lo), hi) in u.iter_mut().zip(lower).zip(upper) {
            *v = v.clamp(*lo, *hi);
        }
    }
}
