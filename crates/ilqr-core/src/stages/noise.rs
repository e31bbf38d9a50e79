//! iLQG's noise along the nominal (Todorov & Li 2005): the linearised
//! noise `cᵢ`, `Cᵢ` at every knot, the expected-cost merit its line search
//! measures, and that merit's gradient.
//!
//! Around the nominal (x̄, ū), with `S_{k+1}` the value function's Hessian
//! after step k from the last backward pass, the merit of controls `u` is
//!
//! ```text
//! M(u) = J(x(u), u) + Σ_k ½ Σᵢ cᵢ(u_k)ᵀ S_{k+1} cᵢ(u_k),   cᵢ(u) = hᵢ(x̄_k, u) + B_k gᵢ(x̄_k, u)
//! ```
//!
//! — the expected cost of the noisy closed loop, the noise held at the
//! nominal's states and Jacobians. Its Gauss–Newton model is the backward
//! pass with `Q_u += Σᵢ Cᵢᵀ S cᵢ` and `Q_uu += Σᵢ Cᵢᵀ S Cᵢ`
//! ([`super::backward_pass`]); its gradient is J's plus `Σᵢ Cᵢᵀ S cᵢ` per
//! knot.

use crate::error::ModelResult;
use crate::linalg;
use crate::problem::Noise;
use crate::workspace::Workspace;

/// Fills `cᵢ = hᵢ + B gᵢ` and `Cᵢ = ∂hᵢ/∂u + B ∂gᵢ/∂u` at every knot of
/// the nominal in `ws`, from the noise's directions and the Jacobians `B`
/// of the last linearisation.
pub(crate) fn linearize_noise(noise: &dyn Noise, ws: &mut Workspace) -> ModelResult<()> {
    let (n, m, knots) = (ws.n, ws.m, ws.horizon);
    let nb = &mut ws.noise;
    let p = nb.p;
    for k in 0..knots {
        let x = &ws.xs[k * n..(k + 1) * n];
        let u = &ws.us[k * m..(k + 1) * m];
        let b = &ws.b[k * n * m..(k + 1) * n * m];
        noise.directions(x, u, k, &mut nb.h, &mut nb.g)?;
        noise.directions_du(x, u, k, &mut nb.hu, &mut nb.gu)?;
        for i in 0..p {
            let c = &mut nb.c[(k * p + i) * n..(k * p + i + 1) * n];
            c.copy_from_slice(&nb.h[i * n..(i + 1) * n]);
            linalg::add_matvec(c, b, &nb.g[i * m..(i + 1) * m], n, m);
            linalg::matmul(&mut nb.vcu, b, &nb.gu[i * m * m..(i + 1) * m * m], n, m, m);
            let cu = &mut nb.cu[(k * p + i) * n * m..(k * p + i + 1) * n * m];
            for ((w, h), bg) in cu.iter_mut().zip(&nb.hu[i * n * m..]).zip(&nb.vcu) {
                *w = h + bg;
            }
        }
    }
    Ok(())
}

/// The noise's share of the merit of the controls `us` (N · m) around the
/// nominal in `ws`: `Σ_k ½ Σᵢ cᵢ(u_k)ᵀ S_{k+1} cᵢ(u_k)` (module docs).
pub(crate) fn noise_merit(
    noise: &dyn Noise,
    ws: &mut Workspace,
    candidate: bool,
) -> ModelResult<f64> {
    let (n, m, knots) = (ws.n, ws.m, ws.horizon);
    let us = if candidate { &ws.us_new } else { &ws.us };
    let nb = &mut ws.noise;
    let p = nb.p;
    let mut total = 0.0;
    for k in 0..knots {
        let x = &ws.xs[k * n..(k + 1) * n];
        let u = &us[k * m..(k + 1) * m];
        let b = &ws.b[k * n * m..(k + 1) * n * m];
        let s = &nb.s_next[k * n * n..(k + 1) * n * n];
        noise.directions(x, u, k, &mut nb.h, &mut nb.g)?;
        for i in 0..p {
            let c = &mut nb.vc;
            c.copy_from_slice(&nb.h[i * n..(i + 1) * n]);
            linalg::add_matvec(c, b, &nb.g[i * m..(i + 1) * m], n, m);
            ws.tmp_n.fill(0.0);
            linalg::add_matvec(&mut ws.tmp_n, s, c, n, n);
            total += 0.5 * linalg::dot(c, &ws.tmp_n);
        }
    }
    Ok(total)
}

/// The merit's gradient at the nominal: `∇J` (`grad_j`, from the adjoint
/// recursion) plus `Σᵢ Cᵢᵀ S_{k+1} cᵢ` at every knot, written to
/// `ws.grad`.
pub(crate) fn noise_gradient(ws: &mut Workspace, grad_j: &[f64]) {
    let (n, m, knots) = (ws.n, ws.m, ws.horizon);
    ws.grad.copy_from_slice(grad_j);
    let nb = &mut ws.noise;
    let p = nb.p;
    for k in 0..knots {
        let s = &nb.s_next[k * n * n..(k + 1) * n * n];
        let g = &mut ws.grad[k * m..(k + 1) * m];
        for i in 0..p {
            let c = &nb.c[(k * p + i) * n..(k * p + i + 1) * n];
            nb.vc.fill(0.0);
            linalg::add_matvec(&mut nb.vc, s, c, n, n);
            linalg::add_matvec_t(
                g,
                &nb.cu[(k * p + i) * n * m..(k * p + i + 1) * n * m],
                &nb.vc,
                n,
                m,
            );
        }
    }
}
