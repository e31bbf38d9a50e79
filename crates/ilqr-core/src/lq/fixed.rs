//! The unconstrained backward pass ([`super::riccati`], without affine
//! term, bounds or a method's terms) with nalgebra's fixed-size matrices,
//! for the small systems where dynamically sized loops are dominated by
//! overhead: measured 6.5× faster at (n, m) = (2, 1) and 2.5× at (4, 2)
//! over a 100-knot sweep (`benches/backward_kernels.rs`, BENCHMARKS.md),
//! while at (10, 6) and up the dynamic path is as fast or faster.

use nalgebra::{SMatrix, SVector};

use crate::lq::problem::Lq;
use crate::lq::solution::{ExpectedReduction, Failure, Policy, ValueFunction};

/// Runs the backward pass for `NX` states and `NU` controls, regularising
/// `Q_uu` by `mu`; same results as the dynamic path up to rounding.
pub(super) fn backward_pass_fixed<const NX: usize, const NU: usize>(
    lq: &Lq<'_>,
    lux: &[f64],
    lx: &[f64],
    lu: &[f64],
    mu: f64,
    policy: &mut Policy,
    value: &mut ValueFunction,
) -> Result<ExpectedReduction, Failure> {
    let knots = lq.horizon;
    let (nn, nm, mm) = (NX * NX, NX * NU, NU * NU);
    let mut vx = SVector::<f64, NX>::from_column_slice(&lx[knots * NX..(knots + 1) * NX]);
    let mut vxx = SMatrix::<f64, NX, NX>::from_row_slice(&lq.lxx[knots * nn..(knots + 1) * nn]);
    let s = value.slot(knots);
    value.hessians[s * nn..(s + 1) * nn].copy_from_slice(&lq.lxx[knots * nn..(knots + 1) * nn]);
    value.gradients[s * NX..(s + 1) * NX].copy_from_slice(vx.as_slice());
    value.constants[s] = 0.0;
    let mut expected = ExpectedReduction::default();
    // w_k; V_k, v_k, w_k are stored where the value function keeps them
    // (every knot, or the two newest: then only the last two are written)
    let mut w = 0.0;
    let every_knot = value.keeps_every_knot();
    for k in (0..knots).rev() {
        let a = SMatrix::<f64, NX, NX>::from_row_slice(&lq.a[k * nn..(k + 1) * nn]);
        let b = SMatrix::<f64, NX, NU>::from_row_slice(&lq.b[k * nm..(k + 1) * nm]);
        let lx = SVector::<f64, NX>::from_column_slice(&lx[k * NX..(k + 1) * NX]);
        let lu = SVector::<f64, NU>::from_column_slice(&lu[k * NU..(k + 1) * NU]);
        let lxx = SMatrix::<f64, NX, NX>::from_row_slice(&lq.lxx[k * nn..(k + 1) * nn]);
        let luu = SMatrix::<f64, NU, NU>::from_row_slice(&lq.luu[k * mm..(k + 1) * mm]);
        let lux = SMatrix::<f64, NU, NX>::from_row_slice(&lux[k * nm..(k + 1) * nm]);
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
            return Err(Failure::NonFinite);
        }
        let chol = reg
            .cholesky()
            .ok_or(Failure::NotPositiveDefinite { knot: k })?;
        // k = −Q_uu⁻¹ Q_u, K = −Q_uu⁻¹ Q_ux (eq. 12–15)
        let kf = -chol.solve(&qu);
        let gain = -chol.solve(&qux);
        let dv1 = kf.dot(&qu);
        let dv2 = 0.5 * kf.dot(&(quu * kf));
        expected.dv1 += dv1;
        expected.dv2 += dv2;
        w = w + dv1 + dv2;
        // value function (eq. 16–17)
        vx = qx + gain.transpose() * (quu * kf + qu) + qux.transpose() * kf;
        let v = qxx + gain.transpose() * (quu * gain + qux) + qux.transpose() * gain;
        vxx = (v + v.transpose()) * 0.5;
        // symmetric: its column-major slice is its row-major one
        if every_knot || k < 2 {
            let s = value.slot(k);
            value.hessians[s * nn..(s + 1) * nn].copy_from_slice(vxx.as_slice());
            value.gradients[s * NX..(s + 1) * NX].copy_from_slice(vx.as_slice());
            value.constants[s] = w;
        }
        policy.feedforward[k * NU..(k + 1) * NU].copy_from_slice(kf.as_slice());
        let out = &mut policy.gains[k * nm..(k + 1) * nm];
        for i in 0..NU {
            for j in 0..NX {
                out[i * NX + j] = gain[(i, j)];
            }
        }
    }
    let finite = crate::linalg::all_finite;
    if !(finite(vx.as_slice())
        && finite(vxx.as_slice())
        && finite(&policy.gains)
        && finite(&policy.feedforward))
    {
        return Err(Failure::NonFinite);
    }
    Ok(expected)
}
