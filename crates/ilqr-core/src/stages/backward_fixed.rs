//! The unconstrained Gauss–Newton backward pass (eq. 13–18, as in
//! [`super::backward_pass`]) with nalgebra's fixed-size matrices, for the
//! small systems where dynamically sized loops are dominated by overhead:
//! measured 6.5× faster at (n, m) = (2, 1) and 2.5× at (4, 2) over a
//! 100-knot sweep (`benches/backward_kernels.rs`, BENCHMARKS.md), while at
//! (10, 6) and up the dynamic path is as fast or faster.

use nalgebra::{SMatrix, SVector};

use crate::stages::backward_pass::{BackwardFailure, Expected};
use crate::workspace::Workspace;

/// Runs the backward pass for `NX` states and `NU` controls, regularising
/// `Q_uu` by `mu`; same results as the dynamic path up to rounding.
pub(crate) fn backward_pass_fixed<const NX: usize, const NU: usize>(
    ws: &mut Workspace,
    mu: f64,
) -> Result<Expected, BackwardFailure> {
    let knots = ws.horizon;
    let (nn, nm, mm) = (NX * NX, NX * NU, NU * NU);
    let mut vx = SVector::<f64, NX>::from_column_slice(&ws.lx[knots * NX..(knots + 1) * NX]);
    let mut vxx = SMatrix::<f64, NX, NX>::from_row_slice(&ws.lxx[knots * nn..(knots + 1) * nn]);
    let mut exp = Expected { dv1: 0.0, dv2: 0.0 };
    for k in (0..knots).rev() {
        let a = SMatrix::<f64, NX, NX>::from_row_slice(&ws.a[k * nn..(k + 1) * nn]);
        let b = SMatrix::<f64, NX, NU>::from_row_slice(&ws.b[k * nm..(k + 1) * nm]);
        let lx = SVector::<f64, NX>::from_column_slice(&ws.lx[k * NX..(k + 1) * NX]);
        let lu = SVector::<f64, NU>::from_column_slice(&ws.lu[k * NU..(k + 1) * NU]);
        let lxx = SMatrix::<f64, NX, NX>::from_row_slice(&ws.lxx[k * nn..(k + 1) * nn]);
        let luu = SMatrix::<f64, NU, NU>::from_row_slice(&ws.luu[k * mm..(k + 1) * mm]);
        let lux = SMatrix::<f64, NU, NX>::from_row_slice(&ws.lux[k * nm..(k + 1) * nm]);
        // Q-function expansion
        let qx = lx + a.transpose() * vx;
        let qu = lu + b.transpose() * vx;
        let va = vxx * a;
        let qxx = lxx + a.transpose() * va;
        let qux = lux + b.transpose() * va;
        let quu = luu + b.transpose() * (vxx * b);
        let quu = (quu + quu.transpose()) * 0.5;
        let mut reg = quu;
        for i in 0..NU {
            reg[(i, i)] += mu;
        }
        if !crate::linalg::all_finite(reg.as_slice()) {
            return Err(BackwardFailure::NonFinite);
        }
        let chol = reg.cholesky().ok_or(BackwardFailure::NotPositiveDefinite)?;
        // k = −Q_uu⁻¹ Q_u, K = −Q_uu⁻¹ Q_ux (eq. 12–15)
        let kf = -chol.solve(&qu);
        let gain = -chol.solve(&qux);
        exp.dv1 += kf.dot(&qu);
        exp.dv2 += 0.5 * kf.dot(&(quu * kf));
        // value function (eq. 16–17)
        vx = qx + gain.transpose() * (quu * kf + qu) + qux.transpose() * kf;
        let v = qxx + gain.transpose() * (quu * gain + qux) + qux.transpose() * gain;
        vxx = (v + v.transpose()) * 0.5;
        ws.ff[k * NU..(k + 1) * NU].copy_from_slice(kf.as_slice());
        let out = &mut ws.gains[k * nm..(k + 1) * nm];
        for i in 0..NU {
            for j in 0..NX {
                out[i * NX + j] = gain[(i, j)];
            }
        }
    }
    let finite = crate::linalg::all_finite;
    if !(finite(vx.as_slice()) && finite(vxx.as_slice()) && finite(&ws.gains) && finite(&ws.ff)) {
        return Err(BackwardFailure::NonFinite);
    }
    Ok(exp)
}
