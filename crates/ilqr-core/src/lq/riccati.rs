//! The backward pass: the Riccati recursion of eq. (13)–(18), generalised
//! to any quadratic expansion (an affine term, a cross term, linear terms)
//! and to bounded controls by a box QP per knot.
//!
//! With `v`, `V` the value function's gradient and Hessian at step k + 1
//! (`v_{k+1}` and `S_{k+1}` of eq. 11), `v' = v + V c` (`v` without an
//! affine term), each knot runs three steps, as Crocoddyl's DDP solvers do
//! (`computeActionValueFunction`, `computePolicy`, `computeValueFunction`):
//!
//! ```text
//! expand:  Q_x  = q + Aᵀ v'        Q_u  = r + Bᵀ v'
//!          Q_xx = Q + Aᵀ V A       Q_uu = R + Bᵀ V B       Q_ux = S + Bᵀ V A
//! (a method's own terms: DDP's second-order dynamics, iLQG's noise)
//! policy:  k = −(Q_uu + μI)⁻¹ Q_u   K = −(Q_uu + μI)⁻¹ Q_ux      (eq. 12–15)
//!          (bounded: k from the box QP, K on its free rows, 0 on the clamped)
//! value:   v_k = Q_x + Kᵀ Q_uu k + Kᵀ Q_u + Q_uxᵀ k                (eq. 17)
//!          V_k = Q_xx + Kᵀ Q_uu K + Kᵀ Q_ux + Q_uxᵀ K               (eq. 16)
//!          w_k = w_{k+1} + vᵀc + ½ cᵀVc + kᵀ Q_u + ½ kᵀ Q_uu k
//! ```
//!
//! For a quadratic cost (eq. 2) and μ = 0 this is exactly the paper's
//! recursion: `K` of eq. (13), and `k = −K_v v_{k+1} − K_u u_k`.

use crate::error::{Error, ModelResult};
use crate::linalg;
use crate::lq::box_qp::box_qp;
use crate::lq::fixed::backward_pass_fixed;
use crate::lq::problem::Lq;
use crate::lq::solution::{ExpectedReduction, Failure, Policy, ValueFunction};
use crate::lq::workspace::{QFunction, Workspace};

/// The value function at the next step, as a method's terms see it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Next<'a> {
    /// `v_{k+1}` (n).
    pub vx: &'a [f64],
    /// `V_{k+1}` (n × n).
    pub vxx: &'a [f64],
}

/// What a method adds to the Q-function of every knot after the LQ data's
/// expansion and before the policy: DDP's second-order dynamics terms,
/// iLQG's noise terms. `()` adds nothing; a pair adds its first part's
/// terms, then its second's; `None` adds nothing.
pub(crate) trait KnotTerms {
    /// Whether any terms are added (else the fixed-size kernels may run).
    fn active(&self) -> bool;
    /// Adds the terms of knot `k`, with the value function `next` of step
    /// k + 1, to `q`.
    fn add(&mut self, k: usize, next: Next<'_>, q: &mut QFunction) -> ModelResult<()>;
}

impl KnotTerms for () {
    #[inline(always)]
    fn active(&self) -> bool {
        false
    }
    #[inline(always)]
    fn add(&mut self, _: usize, _: Next<'_>, _: &mut QFunction) -> ModelResult<()> {
        Ok(())
    }
}

impl<T: KnotTerms> KnotTerms for Option<T> {
    #[inline(always)]
    fn active(&self) -> bool {
        self.as_ref().is_some_and(T::active)
    }
    #[inline(always)]
    fn add(&mut self, k: usize, next: Next<'_>, q: &mut QFunction) -> ModelResult<()> {
        match self {
            Some(t) => t.add(k, next, q),
            None => Ok(()),
        }
    }
}

impl<A: KnotTerms, B: KnotTerms> KnotTerms for (A, B) {
    #[inline(always)]
    fn active(&self) -> bool {
        self.0.active() || self.1.active()
    }
    #[inline(always)]
    fn add(&mut self, k: usize, next: Next<'_>, q: &mut QFunction) -> ModelResult<()> {
        self.0.add(k, next, q)?;
        self.1.add(k, next, q)
    }
}

/// The backward pass over `lq` with regularisation `μ = regularization`
/// added to every `Q_uu`'s diagonal: writes the policy and its value
/// function, returns the predicted reduction. With bounds, each knot's box
/// QP starts from the policy's current feedforward (the last solve's).
///
/// Errors: invalid data or buffers of other sizes name the argument; a
/// knot whose `Q_uu + μI` is not positive definite (the LQ problem has no
/// minimum there; a larger μ may give one) is [`Error::Definiteness`] with
/// the knot in its text.
///
/// ```
/// use ilqr_core::lq::{self, Lq, Policy, ValueFunction, Workspace};
/// // x_{k+1} = x_k + u_k, cost ½ Σ (x² + u²) + ½ x_N²: the scalar Riccati
/// // equation's fixed point P = (1 + √5) / 2 is reached from the end
/// let big_n = 40;
/// let (ones, weights) = (vec![1.0; big_n], vec![1.0; big_n + 1]);
/// let p = Lq::new(1, 1, big_n, &ones, &ones, &weights, &ones);
/// let (mut ws, mut policy, mut value) =
///     (Workspace::new(1, 1), Policy::new(1, 1, big_n), ValueFunction::new(1, big_n));
/// lq::backward_pass(&p, 0.0, &mut ws, &mut policy, &mut value)?;
/// let golden = (1.0 + 5f64.sqrt()) / 2.0;
/// assert!((value.hessian(0)[0] - golden).abs() < 1e-12);
/// assert!((policy.gain(0)[0] + golden / (1.0 + golden)).abs() < 1e-12);
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub fn backward_pass(
    lq: &Lq<'_>,
    regularization: f64,
    ws: &mut Workspace,
    policy: &mut Policy,
    value: &mut ValueFunction,
) -> Result<ExpectedReduction, Error> {
    lq.validate()?;
    if !(regularization.is_finite() && regularization >= 0.0) {
        return Err(Error::Invalid {
            what: "regularization",
            reason: format!("must be finite and non-negative, got {regularization}"),
        });
    }
    check_buffers(lq, ws, policy, value)?;
    backward_pass_with(lq, regularization, ws, policy, value, &mut ()).map_err(|f| match f {
        Failure::NotPositiveDefinite { knot } => Error::Definiteness {
            what: "lq",
            reason: format!(
                "Q_uu = R + Bᵀ V B (+ μ I) at knot {knot} is not positive definite: the problem \
                 has no minimum in the controls there"
            ),
        },
        Failure::NonFinite => Error::Invalid {
            what: "lq",
            reason: "the recursion overflowed (a value function or gain is not finite)".into(),
        },
        Failure::Model(e) => Error::Model(e),
    })
}

/// Checks that the caller's buffers are sized for `lq`.
pub(crate) fn check_buffers(
    lq: &Lq<'_>,
    ws: &Workspace,
    policy: &Policy,
    value: &ValueFunction,
) -> Result<(), Error> {
    let (n, m, big_n) = (lq.state_dim, lq.control_dim, lq.horizon);
    let bad = |what: &'static str, has: String| Error::Invalid {
        what,
        reason: format!("is sized for {has}, but the problem has n = {n}, m = {m}, N = {big_n}"),
    };
    if (ws.n, ws.m) != (n, m) {
        return Err(bad("workspace", format!("n = {}, m = {}", ws.n, ws.m)));
    }
    if policy.gains.len() != big_n * m * n || policy.feedforward.len() != big_n * m {
        return Err(bad("policy", format!("N = {}", policy.horizon())));
    }
    if value.n != n || value.horizon() != big_n {
        return Err(bad(
            "value",
            format!("n = {}, N = {}", value.n, value.horizon()),
        ));
    }
    Ok(())
}

/// [`backward_pass`] on data the crate has checked, with a method's
/// `terms` added to every knot's Q-function.
pub(crate) fn backward_pass_with<T: KnotTerms>(
    lq: &Lq<'_>,
    mu: f64,
    ws: &mut Workspace,
    policy: &mut Policy,
    value: &mut ValueFunction,
    terms: &mut T,
) -> Result<ExpectedReduction, Failure> {
    let (n, m, knots) = (lq.state_dim, lq.control_dim, lq.horizon);
    let plain = lq.bounds.is_none() && lq.c.is_none() && !terms.active();
    if let (true, Some(lux), Some(lx), Some(lu)) = (plain, lq.lux, lq.lx, lq.lu) {
        // fixed-size fast paths for the smallest systems (pendulum, arm)
        match (n, m) {
            (2, 1) => return backward_pass_fixed::<2, 1>(lq, lux, lx, lu, mu, policy, value),
            (4, 2) => return backward_pass_fixed::<4, 2>(lq, lux, lx, lu, mu, policy, value),
            _ => {}
        }
    }
    terminal(lq, value);
    let mut expected = ExpectedReduction::default();
    for k in (0..knots).rev() {
        let (cur, next) = split(value, k);
        let affine = expand(lq, k, next, ws);
        terms
            .add(k, next.into(), &mut ws.q)
            .map_err(Failure::Model)?;
        // a NaN in Q_uu would read as indefinite; elsewhere it reaches the
        // value function or the gains, checked once after the sweep
        if !linalg::all_finite(&ws.q.quu) {
            return Err(Failure::NonFinite);
        }
        linalg::symmetrize(&mut ws.q.quu, m);
        compute_policy(lq, k, mu, ws, policy)?;
        update_value(k, ws, policy, cur, next.constant + affine, &mut expected);
    }
    let finite = linalg::all_finite;
    if !(finite(value.gradient(0))
        && finite(value.hessian(0))
        && finite(&policy.gains)
        && finite(&policy.feedforward))
    {
        return Err(Failure::NonFinite);
    }
    Ok(expected)
}

/// `V_N = Q_N`, `v_N = q_N`, `w_N = 0`.
#[inline(always)]
fn terminal(lq: &Lq<'_>, value: &mut ValueFunction) {
    let (n, big_n) = (lq.state_dim, lq.horizon);
    let s = value.slot(big_n);
    value.hessians[s * n * n..(s + 1) * n * n].copy_from_slice(&lq.lxx[big_n * n * n..]);
    let vx = &mut value.gradients[s * n..(s + 1) * n];
    match lq.lx {
        Some(lx) => vx.copy_from_slice(&lx[big_n * n..]),
        None => vx.fill(0.0),
    }
    value.constants[s] = 0.0;
}

/// The value function at knot k (to write) and at k + 1 (to read).
struct Current<'a> {
    vx: &'a mut [f64],
    vxx: &'a mut [f64],
    constant: &'a mut f64,
}

/// [`Next`] with the constant `w_{k+1}`.
#[derive(Clone, Copy)]
struct NextValue<'a> {
    vx: &'a [f64],
    vxx: &'a [f64],
    constant: f64,
}

impl<'a> From<NextValue<'a>> for Next<'a> {
    fn from(v: NextValue<'a>) -> Self {
        Next {
            vx: v.vx,
            vxx: v.vxx,
        }
    }
}

#[inline(always)]
fn split(value: &mut ValueFunction, k: usize) -> (Current<'_>, NextValue<'_>) {
    let (n, cur, next) = (value.n, value.slot(k), value.slot(k + 1));
    let (vxx, vxx_next) = two_slots(&mut value.hessians, n * n, cur, next);
    let (vx, vx_next) = two_slots(&mut value.gradients, n, cur, next);
    let (w, w_next) = two_slots(&mut value.constants, 1, cur, next);
    (
        Current {
            vx,
            vxx,
            constant: &mut w[0],
        },
        NextValue {
            vx: vx_next,
            vxx: vxx_next,
            constant: w_next[0],
        },
    )
}

/// Slot `cur` (to write) and slot `next` (to read) of `len` values each.
#[inline(always)]
fn two_slots(v: &mut [f64], len: usize, cur: usize, next: usize) -> (&mut [f64], &[f64]) {
    if cur < next {
        let (a, b) = v.split_at_mut(next * len);
        (&mut a[cur * len..(cur + 1) * len], &b[..len])
    } else {
        let (a, b) = v.split_at_mut(cur * len);
        (&mut b[..len], &a[next * len..(next + 1) * len])
    }
}

/// The Q-function of knot `k` from the LQ data and the value function of
/// step k + 1 (module docs: expand); returns the constant `vᵀc + ½ cᵀVc`
/// of the affine term (0 without one).
#[inline(always)]
fn expand(lq: &Lq<'_>, k: usize, next: NextValue<'_>, ws: &mut Workspace) -> f64 {
    let (n, m) = (lq.state_dim, lq.control_dim);
    let a = &lq.a[k * n * n..(k + 1) * n * n];
    let b = &lq.b[k * n * m..(k + 1) * n * m];
    let (vx, affine) = match lq.c {
        None => (next.vx, 0.0),
        Some(c) => {
            let c = &c[k * n..(k + 1) * n];
            ws.v_affine.copy_from_slice(next.vx);
            linalg::add_matvec(&mut ws.v_affine, next.vxx, c, n, n);
            // vᵀc + ½ cᵀVc = ½ cᵀ (v + V c) + ½ cᵀ v
            let w = 0.5 * (linalg::dot(c, &ws.v_affine) + linalg::dot(c, next.vx));
            (&ws.v_affine[..], w)
        }
    };
    let q = &mut ws.q;
    // Q_x, Q_u
    match lq.lx {
        Some(lx) => q.qx.copy_from_slice(&lx[k * n..(k + 1) * n]),
        None => q.qx.fill(0.0),
    }
    linalg::add_matvec_t(&mut q.qx, a, vx, n, n);
    match lq.lu {
        Some(lu) => q.qu.copy_from_slice(&lu[k * m..(k + 1) * m]),
        None => q.qu.fill(0.0),
    }
    linalg::add_matvec_t(&mut q.qu, b, vx, n, m);
    // Q_xx, Q_ux, Q_uu
    linalg::matmul(&mut ws.vxx_a, next.vxx, a, n, n, n);
    linalg::matmul(&mut ws.vxx_b, next.vxx, b, n, n, m);
    q.qxx.copy_from_slice(&lq.lxx[k * n * n..(k + 1) * n * n]);
    linalg::add_matmul_tn(&mut q.qxx, a, &ws.vxx_a, n, n, n);
    match lq.lux {
        Some(lux) => q.qux.copy_from_slice(&lux[k * m * n..(k + 1) * m * n]),
        None => q.qux.fill(0.0),
    }
    linalg::add_matmul_tn(&mut q.qux, b, &ws.vxx_a, n, m, n);
    q.quu.copy_from_slice(&lq.luu[k * m * m..(k + 1) * m * m]);
    linalg::add_matmul_tn(&mut q.quu, b, &ws.vxx_b, n, m, m);
    affine
}

/// The policy of knot `k` (module docs: policy) from its Q-function:
/// `[k K] = −(Q_uu + μI)⁻¹ [Q_u Q_ux]` in one Cholesky solve, or with
/// bounds `k` from the box QP (warm-started from the policy's current `k`)
/// and `K` on its free rows.
#[inline(always)]
fn compute_policy(
    lq: &Lq<'_>,
    k: usize,
    mu: f64,
    ws: &mut Workspace,
    policy: &mut Policy,
) -> Result<(), Failure> {
    let (n, m) = (lq.state_dim, lq.control_dim);
    let not_pd = Failure::NotPositiveDefinite { knot: k };
    ws.quu_reg.copy_from_slice(&ws.q.quu);
    for i in 0..m {
        ws.quu_reg[i * m + i] += mu;
    }
    let ff = &mut policy.feedforward[k * m..(k + 1) * m];
    let gain = &mut policy.gains[k * m * n..(k + 1) * m * n];
    let q = &ws.q;
    if let Some(bx) = &lq.bounds {
        let (lo, hi) = bx.at(k, m);
        match bx.offset {
            Some(offset) => {
                let u = &offset[k * m..(k + 1) * m];
                for i in 0..m {
                    ws.du_lo[i] = lo[i] - u[i];
                    ws.du_hi[i] = hi[i] - u[i];
                }
            }
            None => {
                ws.du_lo.copy_from_slice(lo);
                ws.du_hi.copy_from_slice(hi);
            }
        }
        // warm start from the previous feedforward
        ws.tmp_m.copy_from_slice(ff);
        box_qp(
            &mut ws.box_qp,
            &ws.quu_reg,
            &q.qu,
            &ws.du_lo,
            &ws.du_hi,
            &ws.tmp_m,
        )
        .map_err(|_| not_pd)?;
        ff.copy_from_slice(&ws.box_qp.x);
        // K: free rows −H_ff⁻¹ Q_ux,f; clamped rows 0
        gain.fill(0.0);
        let qp = &ws.box_qp;
        let nf = qp.n_free;
        for r in 0..nf {
            let i = qp.free_idx[r];
            for (w, q) in ws.tmp_mn[r * n..(r + 1) * n]
                .iter_mut()
                .zip(&q.qux[i * n..(i + 1) * n])
            {
                *w = -q;
            }
        }
        linalg::cholesky_solve_rows(&qp.chol[..nf * nf], nf, &mut ws.tmp_mn[..nf * n], n);
        for r in 0..nf {
            let i = qp.free_idx[r];
            gain[i * n..(i + 1) * n].copy_from_slice(&ws.tmp_mn[r * n..(r + 1) * n]);
        }
    } else {
        linalg::cholesky(&mut ws.quu_reg, m).map_err(|_| not_pd)?;
        let w = n + 1;
        for i in 0..m {
            let row = &mut ws.rhs[i * w..(i + 1) * w];
            row[0] = -q.qu[i];
            for (r, q) in row[1..].iter_mut().zip(&q.qux[i * n..(i + 1) * n]) {
                *r = -q;
            }
        }
        linalg::cholesky_solve_rows(&ws.quu_reg, m, &mut ws.rhs, w);
        for i in 0..m {
            ff[i] = ws.rhs[i * w];
            gain[i * n..(i + 1) * n].copy_from_slice(&ws.rhs[i * w + 1..(i + 1) * w]);
        }
    }
    Ok(())
}

/// The value function of knot `k` under its policy (module docs: value),
/// and the knot's share of the predicted reduction; `w` is
/// `w_{k+1} + vᵀc + ½ cᵀVc`.
#[inline(always)]
fn update_value(
    k: usize,
    ws: &mut Workspace,
    policy: &Policy,
    cur: Current<'_>,
    w: f64,
    expected: &mut ExpectedReduction,
) {
    let (n, m) = (ws.n, ws.m);
    let ff = policy.feedforward(k);
    let gain = policy.gain(k);
    let q = &ws.q;
    // tmp_m = Q_uu k
    ws.tmp_m.fill(0.0);
    linalg::add_matvec(&mut ws.tmp_m, &q.quu, ff, m, m);
    let dv1 = linalg::dot(ff, &q.qu);
    let dv2 = 0.5 * linalg::dot(ff, &ws.tmp_m);
    expected.dv1 += dv1;
    expected.dv2 += dv2;
    *cur.constant = w + dv1 + dv2;
    // v = Q_x + Kᵀ (Q_uu k + Q_u) + Q_uxᵀ k
    for i in 0..m {
        ws.tmp_m[i] += q.qu[i];
    }
    cur.vx.copy_from_slice(&q.qx);
    linalg::add_matvec_t(cur.vx, gain, &ws.tmp_m, m, n);
    linalg::add_matvec_t(cur.vx, &q.qux, ff, m, n);
    // V = Q_xx + Kᵀ (Q_uu K + Q_ux) + Q_uxᵀ K
    linalg::matmul(&mut ws.tmp_mn, &q.quu, gain, m, m, n);
    for (w, q) in ws.tmp_mn.iter_mut().zip(&q.qux) {
        *w += q;
    }
    cur.vxx.copy_from_slice(&q.qxx);
    linalg::add_matmul_tn(cur.vxx, gain, &ws.tmp_mn, m, n, n);
    linalg::add_matmul_tn(cur.vxx, &q.qux, gain, m, n, n);
    linalg::symmetrize(cur.vxx, n);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lq::ControlBox;

    /// Deterministic values in (−1, 1).
    fn values(seed: u64, len: usize) -> Vec<f64> {
        let mut z = seed;
        (0..len)
            .map(|_| {
                z = z
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((z >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
            })
            .collect()
    }

    /// `n` × `n` weights `M Mᵀ + I` for each of `knots` knots.
    fn weights(seed: u64, n: usize, knots: usize) -> Vec<f64> {
        let m = values(seed, knots * n * n);
        let mut w = vec![0.0; knots * n * n];
        for k in 0..knots {
            let mk = &m[k * n * n..(k + 1) * n * n];
            for i in 0..n {
                for j in 0..n {
                    let d: f64 = (0..n).map(|l| mk[i * n + l] * mk[j * n + l]).sum();
                    w[k * n * n + i * n + j] = d + if i == j { 1.0 } else { 0.0 };
                }
            }
        }
        w
    }

    /// The two-slot value function gives the policy, the predicted
    /// reduction and `V_0`, `V_1` of the every-knot one, bit for bit: on
    /// the fixed-size paths (2, 1) and (4, 2) and the dynamic one, with an
    /// affine term and bounds.
    #[test]
    fn two_slots_give_the_every_knot_pass() {
        for &(n, m, big_n, extras) in &[(2, 1, 7, false), (4, 2, 5, false), (3, 2, 6, true)] {
            let a = values(1, big_n * n * n);
            let b = values(2, big_n * n * m);
            let c = values(3, big_n * n);
            let (lxx, luu) = (weights(4, n, big_n + 1), weights(5, m, big_n));
            let (lux, lx, lu) = (
                values(6, big_n * m * n),
                values(7, (big_n + 1) * n),
                values(8, big_n * m),
            );
            let (lo, hi) = (vec![-0.05; m], vec![0.05; m]);
            let mut lq = Lq::new(n, m, big_n, &a, &b, &lxx, &luu)
                .with_cross(&lux)
                .with_linear(Some(&lx), Some(&lu));
            if extras {
                lq = lq.with_affine(&c).with_bounds(ControlBox {
                    lower: &lo,
                    upper: &hi,
                    offset: None,
                });
            }
            let pass = |mut value: ValueFunction| {
                let (mut ws, mut policy) = (Workspace::new(n, m), Policy::new(n, m, big_n));
                let e = backward_pass_with(&lq, 0.0, &mut ws, &mut policy, &mut value, &mut ())
                    .map_err(|_| "backward pass failed")
                    .unwrap();
                (e, policy, value)
            };
            let (e_all, p_all, v_all) = pass(ValueFunction::new(n, big_n));
            let (e_two, p_two, v_two) = pass(ValueFunction::latest(n, big_n));
            assert_eq!((e_all.dv1, e_all.dv2), (e_two.dv1, e_two.dv2));
            assert_eq!(p_all, p_two);
            for k in 0..2 {
                assert_eq!(v_all.hessian(k), v_two.hessian(k));
                assert_eq!(v_all.gradient(k), v_two.gradient(k));
                assert_eq!(v_all.constant(k), v_two.constant(k));
            }
            assert_eq!(v_two.hessians.len(), 2 * n * n);
        }
    }
}
