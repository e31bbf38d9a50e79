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

use crate::counted::Counted;
use crate::error::{outside_domain, ModelResult};
use crate::linalg;
use crate::lq::riccati::{KnotTerms, Next};
use crate::lq::{QFunction, ValueFunction};
use crate::problem::bounds::clamp_controls_onto;
use crate::problem::Noise;
use crate::problem::{Cost, Dynamics};
use crate::workspace::ControlBounds;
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

/// The draws and scratch of the sampled objective (iLQG with
/// `noise_samples > 0`): `count` trials' standard normals, `count · N · p`
/// values, trial `s`'s at step k at `(s · N + k) · p` — those of
/// [`simulate`](crate::simulate())'s trials `0 .. count` from one seed —,
/// each trial's cost, the objective's gains (N · m · n) and one trial's
/// state, control and directions.
#[derive(Debug, Clone, Default)]
pub(crate) struct Samples {
    pub count: usize,
    pub xi: Vec<f64>,
    pub costs: Vec<f64>,
    pub gains: Vec<f64>,
    x: Vec<f64>,
    x_next: Vec<f64>,
    u: Vec<f64>,
    u_noisy: Vec<f64>,
    h: Vec<f64>,
    g: Vec<f64>,
}

impl Samples {
    /// Sizes the buffers for `count` trials of `dims` with `p` channels
    /// (keeping their memory when it suffices) and draws the normals of
    /// [`simulate`](crate::simulate())'s trials `0 .. count` seeded `seed`.
    pub(crate) fn draw(&mut self, count: usize, dims: Dims, p: usize, seed: u64) {
        let Dims {
            n,
            m,
            horizon: knots,
        } = dims;
        let size = |v: &mut Vec<f64>, len: usize| {
            v.clear();
            v.resize(len, 0.0);
        };
        self.count = count;
        size(&mut self.xi, count * knots * p);
        size(&mut self.costs, count);
        size(&mut self.gains, knots * m * n);
        size(&mut self.x, n);
        size(&mut self.x_next, n);
        size(&mut self.u, m);
        size(&mut self.u_noisy, m);
        size(&mut self.h, p * n);
        size(&mut self.g, p * m);
        for s in 0..count {
            let mut normals = crate::random::trial_normals(seed, s as u64);
            for v in &mut self.xi[s * knots * p..(s + 1) * knots * p] {
                *v = normals.next();
            }
        }
    }

    /// The values of the normals' buffer and of the other buffers.
    pub(crate) fn floats(count: usize, dims: Dims, p: usize) -> Option<usize> {
        let Dims { n, m, horizon } = dims;
        count
            .checked_mul(horizon)?
            .checked_mul(p)?
            .checked_add(count)?
            .checked_add(horizon.checked_mul(m)?.checked_mul(n)?)?
            .checked_add((p + 2) * (n + m))
    }
}

/// The sampled objective: the mean cost of the `samples.count` noisy
/// closed-loop trials of the nonlinear system under `u = clamp(ū[k] +
/// K[k] (x − x̄[k]))` around the nominal `xs`, `us` with the gains
/// `samples.gains`, on the fixed draws `samples.xi` — the step of
/// [`simulate`](crate::simulate()) (the noisy control clamped too, the cost
/// charged on the commanded control), so that it equals `simulate`'s mean
/// over the same trials. Each trial's cost goes to `samples.costs`; +∞ if a
/// trial's state or cost is not finite or leaves the model's domain.
pub(crate) fn sampled_cost<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    noise: &dyn Noise,
    dims: Dims,
    bounds: &ControlBounds,
    xs: &[f64],
    us: &[f64],
    samples: &mut Samples,
) -> ModelResult<f64> {
    let Dims {
        n,
        m,
        horizon: knots,
    } = dims;
    let ch = noise.channels();
    let Samples {
        count,
        xi,
        costs,
        gains,
        x,
        x_next,
        u,
        u_noisy,
        h,
        g,
    } = samples;
    let clamp = |u: &mut [f64]| {
        if bounds.bounded {
            clamp_controls_onto(&bounds.lower, &bounds.upper, u);
        }
    };
    let mut total = 0.0;
    'trials: for s in 0..*count {
        x.copy_from_slice(p.x0);
        let mut cost = 0.0;
        costs[s] = f64::INFINITY;
        for k in 0..knots {
            u.copy_from_slice(&us[k * m..(k + 1) * m]);
            let x_bar = &xs[k * n..(k + 1) * n];
            for (i, ui) in u.iter_mut().enumerate() {
                // summed as simulate's law sums it
                *ui += gains[(k * m + i) * n..(k * m + i + 1) * n]
                    .iter()
                    .zip(x.iter().zip(x_bar))
                    .map(|(kij, (xj, xbj))| kij * (xj - xbj))
                    .sum::<f64>();
            }
            clamp(u);
            match outside_domain(p.running(x, u, k))? {
                Some(l) if l.is_finite() => cost += l,
                _ => {
                    total = f64::INFINITY;
                    continue 'trials;
                }
            }
            if outside_domain(noise.directions(x, u, k, h, g))?.is_none() {
                total = f64::INFINITY;
                continue 'trials;
            }
            let xi_k = &xi[(s * knots + k) * ch..(s * knots + k + 1) * ch];
            u_noisy.copy_from_slice(u);
            linalg::add_matvec_t(u_noisy, g, xi_k, ch, m);
            clamp(u_noisy);
            if outside_domain(p.step(x, u_noisy, k, x_next))?.is_none() {
                total = f64::INFINITY;
                continue 'trials;
            }
            linalg::add_matvec_t(x_next, h, xi_k, ch, n);
            if x_next.iter().any(|v| !v.is_finite()) {
                total = f64::INFINITY;
                continue 'trials;
            }
            std::mem::swap(x, x_next);
        }
        match outside_domain(p.terminal(x))? {
            Some(phi) if phi.is_finite() => cost += phi,
            _ => {
                total = f64::INFINITY;
                continue 'trials;
            }
        }
        costs[s] = cost;
        total += cost;
    }
    let mean = total / *count as f64;
    Ok(if mean.is_finite() {
        mean
    } else {
        f64::INFINITY
    })
}

/// The standard error of the mean of `costs` (NaN for fewer than two or a
/// non-finite one).
pub(crate) fn std_error(costs: &[f64]) -> f64 {
    let t = costs.len();
    if t < 2 {
        return f64::NAN;
    }
    let mean = costs.iter().sum::<f64>() / t as f64;
    if !mean.is_finite() {
        return f64::NAN;
    }
    let var = costs.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (t - 1) as f64;
    (var / t as f64).sqrt()
}
