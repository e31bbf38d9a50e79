//! iLQG's noise along the nominal (Todorov & Li 2005): the linearised
//! noise `cᵢ`, `Cᵢ` at every knot, its terms in the backward pass, the
//! expected-cost merit its line search measures, and that merit's
//! gradient.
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
//! ([`NoiseTerms`]); its gradient is J's plus `Σᵢ Cᵢᵀ S cᵢ` per knot.

use crate::error::ModelResult;
use crate::linalg;
use crate::lq::riccati::{KnotTerms, Next};
use crate::lq::{QFunction, ValueFunction};
use crate::problem::Noise;
use crate::workspace::{Dims, Linearization, NoiseBuffers, Trajectory};

/// Fills `cᵢ = hᵢ + B gᵢ` and `Cᵢ = ∂hᵢ/∂u + B ∂gᵢ/∂u` at every knot of
/// the nominal `traj`, from the noise's directions and the Jacobians `B`
/// of the linearisation `lin`.
pub(crate) fn linearize_noise(
    noise: &dyn Noise,
    dims: Dims,
    traj: &Trajectory,
    lin: &Linearization,
    nb: &mut NoiseBuffers,
) -> ModelResult<()> {
    let Dims {
        n,
        m,
        horizon: knots,
    } = dims;
    let p = nb.p;
    for k in 0..knots {
        let x = &traj.xs[k * n..(k + 1) * n];
        let u = &traj.us[k * m..(k + 1) * m];
        let b = &lin.b[k * n * m..(k + 1) * n * m];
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

/// iLQG's terms of the Q-function at one knot, with `S = V_xx` of the
/// next step: `Q_u += Σᵢ Cᵢᵀ S cᵢ`, `Q_uu += Σᵢ Cᵢᵀ S Cᵢ`; their expected
/// cost `½ Σᵢ cᵢᵀ S cᵢ` is summed into `nb.cost`.
pub(crate) struct NoiseTerms<'a> {
    dims: Dims,
    nb: &'a mut NoiseBuffers,
}

impl<'a> NoiseTerms<'a> {
    /// The terms of the linearised noise in `nb`, its cost reset to 0.
    pub(crate) fn new(dims: Dims, nb: &'a mut NoiseBuffers) -> Self {
        nb.cost = 0.0;
        Self { dims, nb }
    }
}

impl KnotTerms for NoiseTerms<'_> {
    #[inline(always)]
    fn active(&self) -> bool {
        true
    }

    #[inline(always)]
    fn add(&mut self, k: usize, next: Next<'_>, q: &mut QFunction) -> ModelResult<()> {
        let Dims { n, m, .. } = self.dims;
        let nb = &mut *self.nb;
        let p = nb.p;
        for i in 0..p {
            let c = &nb.c[(k * p + i) * n..(k * p + i + 1) * n];
            let cu = &nb.cu[(k * p + i) * n * m..(k * p + i + 1) * n * m];
            nb.vc.fill(0.0);
            linalg::add_matvec(&mut nb.vc, next.vxx, c, n, n);
            nb.cost += 0.5 * linalg::dot(c, &nb.vc);
            linalg::add_matvec_t(&mut q.qu, cu, &nb.vc, n, m);
            linalg::matmul(&mut nb.vcu, next.vxx, cu, n, n, m);
            linalg::add_matmul_tn(&mut q.quu, cu, &nb.vcu, n, m, m);
        }
        Ok(())
    }
}

/// The noise's share of the merit of the controls `us` (N · m, the nominal
/// `traj.us` or the candidate `traj.us_new`) around the nominal:
/// `Σ_k ½ Σᵢ cᵢ(u_k)ᵀ S_{k+1} cᵢ(u_k)` (module docs), `S` from `value`.
pub(crate) fn noise_merit(
    noise: &dyn Noise,
    dims: Dims,
    xs: &[f64],
    us: &[f64],
    lin: &Linearization,
    value: &ValueFunction,
    nb: &mut NoiseBuffers,
) -> ModelResult<f64> {
    let Dims {
        n,
        m,
        horizon: knots,
    } = dims;
    let p = nb.p;
    let mut total = 0.0;
    for k in 0..knots {
        let x = &xs[k * n..(k + 1) * n];
        let u = &us[k * m..(k + 1) * m];
        let b = &lin.b[k * n * m..(k + 1) * n * m];
        let s = value.hessian(k + 1);
        noise.directions(x, u, k, &mut nb.h, &mut nb.g)?;
        for i in 0..p {
            let c = &mut nb.vc;
            c.copy_from_slice(&nb.h[i * n..(i + 1) * n]);
            linalg::add_matvec(c, b, &nb.g[i * m..(i + 1) * m], n, m);
            nb.tmp_n.fill(0.0);
            linalg::add_matvec(&mut nb.tmp_n, s, c, n, n);
            total += 0.5 * linalg::dot(c, &nb.tmp_n);
        }
    }
    Ok(total)
}

/// The merit's gradient at the nominal: `∇J` (`nb.grad_j`, from the
/// adjoint recursion) plus `Σᵢ Cᵢᵀ S_{k+1} cᵢ` at every knot, written to
/// `grad`.
pub(crate) fn noise_gradient(
    dims: Dims,
    value: &ValueFunction,
    nb: &mut NoiseBuffers,
    grad: &mut [f64],
) {
    let Dims {
        n,
        m,
        horizon: knots,
    } = dims;
    grad.copy_from_slice(&nb.grad_j);
    let p = nb.p;
    for k in 0..knots {
        let s = value.hessian(k + 1);
        let g = &mut grad[k * m..(k + 1) * m];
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
