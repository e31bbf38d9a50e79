//! The per-knot scratch memory of the backward pass.

use crate::lq::box_qp::BoxQp;

/// The Q-function's expansion at one knot:
/// `Q(δx, δu) = ½ [δx; δu]ᵀ [Q_xx Q_uxᵀ; Q_ux Q_uu] [δx; δu] + Q_xᵀ δx + Q_uᵀ δu + const`.
#[derive(Debug, Clone)]
pub(crate) struct QFunction {
    pub qx: Vec<f64>,
    pub qu: Vec<f64>,
    pub qxx: Vec<f64>,
    pub qux: Vec<f64>,
    pub quu: Vec<f64>,
}

/// The scratch memory of [`backward_pass`](super::backward_pass) for n states and m controls
/// (independent of the horizon): one knot's Q-function, products, the
/// regularised `Q_uu` and its factor, the box QP's buffers.
///
/// ```
/// let ws = ilqr_core::lq::Workspace::new(10, 6);
/// # let _ = ws;
/// ```
#[derive(Debug, Clone)]
pub struct Workspace {
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) q: QFunction,
    /// `Q_uu + μI`, factored in place.
    pub(crate) quu_reg: Vec<f64>,
    /// `V_xx A` (n × n) and `V_xx B` (n × m).
    pub(crate) vxx_a: Vec<f64>,
    pub(crate) vxx_b: Vec<f64>,
    /// `v + V c` with an affine term (n).
    pub(crate) v_affine: Vec<f64>,
    /// `−[Q_u Q_ux]` (m × (n + 1)), solved in place for `[k K]`.
    pub(crate) rhs: Vec<f64>,
    /// An m × n temporary (gain rows, `Q_uu K + Q_ux`).
    pub(crate) tmp_mn: Vec<f64>,
    /// An m-vector temporary (`Q_uu k + Q_u`, the box QP's warm start).
    pub(crate) tmp_m: Vec<f64>,
    /// The box of `δu` at one knot.
    pub(crate) du_lo: Vec<f64>,
    pub(crate) du_hi: Vec<f64>,
    pub(crate) box_qp: BoxQp,
}

impl Workspace {
    /// Scratch for `n` states and `m` controls.
    pub fn new(n: usize, m: usize) -> Self {
        let z = |len: usize| vec![0.0; len];
        Self {
            n,
            m,
            q: QFunction {
                qx: z(n),
                qu: z(m),
                qxx: z(n * n),
                qux: z(m * n),
                quu: z(m * m),
            },
            quu_reg: z(m * m),
            vxx_a: z(n * n),
            vxx_b: z(n * m),
            v_affine: z(n),
            rhs: z(m * (n + 1)),
            tmp_mn: z(m * n),
            tmp_m: z(m),
            du_lo: z(m),
            du_hi: z(m),
            box_qp: BoxQp::new(m),
        }
    }

    /// The f64 values of a workspace for `n`, `m` (for memory checks).
    pub(crate) fn floats(n: usize, m: usize) -> usize {
        2 * n * n + 3 * n * m + 3 * m * m + 3 * n + 8 * m + 2 * m * (n + 1)
    }
}
