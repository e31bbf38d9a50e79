//! The policy of an LQ solve applied to its linear system: the forward
//! recursion `δu_k = α k_k + K_k δx_k` (clamped into the box),
//! `δx_{k+1} = A_k δx_k + B_k δu_k + c_k` — eq. (19) of the paper, the
//! update its ILQR applies.

use crate::error::{check_finite, check_len, Error};
use crate::linalg;
use crate::lq::problem::Lq;
use crate::lq::solution::Policy;

/// Rolls the policy out on the linear system of `lq` from `δx_0 = dx0`
/// (n), its feedforward scaled by `alpha`, into `dx` ((N + 1) · n) and `du`
/// (N · m). With bounds, each `offset_k + δu_k` is clamped into the box
/// first. Errors name a buffer of the wrong length or a non-finite
/// argument.
///
/// ```
/// use ilqr_core::lq::{self, Lq, Policy, ValueFunction, Workspace};
/// // x_{k+1} = x_k + u_k, cost ½ Σ (x² + u²) + ½ x_N²
/// let big_n = 20;
/// let (ones, weights) = (vec![1.0; big_n], vec![1.0; big_n + 1]);
/// let p = Lq::new(1, 1, big_n, &ones, &ones, &weights, &ones);
/// let (mut ws, mut policy, mut value) =
///     (Workspace::new(1, 1), Policy::new(1, 1, big_n), ValueFunction::new(1, big_n));
/// lq::backward_pass(&p, 0.0, &mut ws, &mut policy, &mut value)?;
/// let (mut dx, mut du) = (vec![0.0; big_n + 1], vec![0.0; big_n]);
/// for x0 in [1.0, -3.0] {
///     lq::rollout(&p, &policy, 1.0, &[x0], &mut dx, &mut du)?;
///     // the rollout's cost is what the value function predicts
///     assert!((p.cost(&dx, &du)? - value.value(0, &[x0])).abs() < 1e-12);
/// }
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub fn rollout(
    lq: &Lq<'_>,
    policy: &Policy,
    alpha: f64,
    dx0: &[f64],
    dx: &mut [f64],
    du: &mut [f64],
) -> Result<(), Error> {
    lq.validate()?;
    let (n, m, big_n) = (lq.state_dim, lq.control_dim, lq.horizon);
    if policy.gains.len() != big_n * m * n || policy.feedforward.len() != big_n * m {
        return Err(Error::Invalid {
            what: "policy",
            reason: format!(
                "is sized for N = {}, but the problem has n = {n}, m = {m}, N = {big_n}",
                policy.horizon()
            ),
        });
    }
    check_len("dx0", dx0, n)?;
    check_finite("dx0", dx0)?;
    check_len("dx", dx, (big_n + 1) * n)?;
    check_len("du", du, big_n * m)?;
    if !alpha.is_finite() {
        return Err(Error::Invalid {
            what: "alpha",
            reason: format!("must be finite, got {alpha}"),
        });
    }
    rollout_into(lq, policy, alpha, dx0, dx, du, None);
    Ok(())
}

/// [`rollout`] on checked data; with bounds and `controls`, also writes the
/// clamped controls `offset_k + δu_k` (N · m) there.
pub(crate) fn rollout_into(
    lq: &Lq<'_>,
    policy: &Policy,
    alpha: f64,
    dx0: &[f64],
    dx: &mut [f64],
    du: &mut [f64],
    mut controls: Option<&mut [f64]>,
) {
    let (n, m, big_n) = (lq.state_dim, lq.control_dim, lq.horizon);
    dx[..n].copy_from_slice(dx0);
    for k in 0..big_n {
        let (head, tail) = dx.split_at_mut((k + 1) * n);
        let x = &head[k * n..];
        let next = &mut tail[..n];
        let u = &mut du[k * m..(k + 1) * m];
        // δu = α k + K δx
        for (v, f) in u.iter_mut().zip(policy.feedforward(k)) {
            *v = alpha * f;
        }
        linalg::add_matvec(u, policy.gain(k), x, m, n);
        if let Some(bx) = &lq.bounds {
            let (lo, hi) = bx.at(k, m);
            match bx.offset {
                Some(offset) => {
                    let o = &offset[k * m..(k + 1) * m];
                    for i in 0..m {
                        let v = (o[i] + u[i]).clamp(lo[i], hi[i]);
                        if let Some(c) = controls.as_deref_mut() {
                            c[k * m + i] = v;
                        }
                        u[i] = v - o[i];
                    }
                }
                None => {
                    for i in 0..m {
                        u[i] = u[i].clamp(lo[i], hi[i]);
                        if let Some(c) = controls.as_deref_mut() {
                            c[k * m + i] = u[i];
                        }
                    }
                }
            }
        }
        // δx ← A δx + B δu + c
        next.fill(0.0);
        linalg::add_matvec(next, &lq.a[k * n * n..(k + 1) * n * n], x, n, n);
        linalg::add_matvec(next, &lq.b[k * n * m..(k + 1) * n * m], u, n, m);
        if let Some(c) = lq.c {
            for (v, c) in next.iter_mut().zip(&c[k * n..(k + 1) * n]) {
                *v += c;
            }
        }
    }
}
