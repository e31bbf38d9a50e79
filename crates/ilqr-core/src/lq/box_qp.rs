//! The box-constrained quadratic program of the backward pass,
//! `min ½ δuᵀ H δu + gᵀ δu  s.t.  lo ≤ δu ≤ hi`,
//! solved by projected Newton (Tassa, Mansard & Todorov, ICRA 2014).
//!
//! On return the free (unclamped) components and the Cholesky factor of `H`
//! restricted to them are available, so the backward pass can form the
//! feedback gains of the free rows (the clamped rows are zero).

use crate::linalg;
use crate::problem::bounds::is_blocked;

/// Workspace of [`box_qp`], sized for `m` controls.
#[derive(Debug, Clone)]
pub(crate) struct BoxQp {
    m: usize,
    /// The solution.
    pub x: Vec<f64>,
    grad: Vec<f64>,
    search: Vec<f64>,
    trial: Vec<f64>,
    /// Which components are free at the solution.
    pub free: Vec<bool>,
    /// Indices of the free components, first `n_free` entries.
    pub free_idx: Vec<usize>,
    /// Number of free components.
    pub n_free: usize,
    /// Cholesky factor of `H[free, free]` (`n_free × n_free`, row-major).
    pub chol: Vec<f64>,
    rhs: Vec<f64>,
}

/// Why [`box_qp`] failed: `H` restricted to the free set is not positive
/// definite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct NotPositiveDefinite;

const MAX_ITER: usize = 100;
/// Stop when the free gradient's norm is below this fraction of `‖g‖`
/// (relative, so that scaling the QP scales nothing else).
const MIN_REL_GRAD: f64 = 1e-12;
const MIN_REL_IMPROVE: f64 = 1e-15;
const STEP_DEC: f64 = 0.6;
const MIN_STEP: f64 = 1e-22;
const ARMIJO: f64 = 0.1;

impl BoxQp {
    pub(crate) fn new(m: usize) -> Self {
        Self {
            m,
            x: vec![0.0; m],
            grad: vec![0.0; m],
            search: vec![0.0; m],
            trial: vec![0.0; m],
            free: vec![true; m],
            free_idx: vec![0; m],
            n_free: 0,
            chol: vec![0.0; m * m],
            rhs: vec![0.0; m],
        }
    }

    fn value(&self, h: &[f64], g: &[f64], x: &[f64]) -> f64 {
        let m = self.m;
        let mut v = 0.0;
        for i in 0..m {
            v += x[i] * (g[i] + 0.5 * linalg::dot(&h[i * m..(i + 1) * m], x));
        }
        v
    }

    /// Marks clamped components at `self.x` given `self.grad`; returns true
    /// if the free set changed.
    fn update_free_set(&mut self, lo: &[f64], hi: &[f64]) -> bool {
        let mut changed = false;
        for i in 0..self.m {
            let clamped = is_blocked(self.x[i], lo[i], hi[i], self.grad[i]);
            if self.free[i] == clamped {
                changed = true;
                self.free[i] = !clamped;
            }
        }
        changed
    }

    /// Factorizes `H[free, free]` into `self.chol`.
    fn factor(&mut self, h: &[f64]) -> Result<(), NotPositiveDefinite> {
        let m = self.m;
        let mut nf = 0;
        for i in 0..m {
            if self.free[i] {
                self.free_idx[nf] = i;
                nf += 1;
            }
        }
        self.n_free = nf;
        for a in 0..nf {
            for b in 0..nf {
                self.chol[a * nf + b] = h[self.free_idx[a] * m + self.free_idx[b]];
            }
        }
        linalg::cholesky(&mut self.chol[..nf * nf], nf).map_err(|_| NotPositiveDefinite)
    }

    fn gradient(&mut self, h: &[f64], g: &[f64]) {
        let m = self.m;
        for i in 0..m {
            self.grad[i] = g[i] + linalg::dot(&h[i * m..(i + 1) * m], &self.x);
        }
    }
}

/// Solves the box QP from the warm start `x0`, leaving the solution,
/// the free set and its factor in `w`.
pub(crate) fn box_qp(
    w: &mut BoxQp,
    h: &[f64],
    g: &[f64],
    lo: &[f64],
    hi: &[f64],
    x0: &[f64],
) -> Result<(), NotPositiveDefinite> {
    let m = w.m;
    for i in 0..m {
        w.x[i] = x0[i].clamp(lo[i], hi[i]);
        w.free[i] = true;
    }
    let mut value = w.value(h, g, &w.x);
    let min_grad = MIN_REL_GRAD * linalg::dot(g, g).sqrt();
    let mut factored = false;
    for iter in 0..MAX_ITER {
        w.gradient(h, g);
        let changed = w.update_free_set(lo, hi);
        if changed || !factored {
            w.factor(h)?;
            factored = true;
        }
        let nf = w.n_free;
        if nf == 0 {
            break;
        }
        let gnorm = (0..nf)
            .map(|a| w.grad[w.free_idx[a]].powi(2))
            .sum::<f64>()
            .sqrt();
        if gnorm <= min_grad {
            break;
        }
        // Newton step on the free set with the clamped components held:
        // x_f ← −H_ff⁻¹ (g_f + H_fc x_c)
        for a in 0..nf {
            let i = w.free_idx[a];
            let mut s = g[i];
            for j in 0..m {
                if !w.free[j] {
                    s += h[i * m + j] * w.x[j];
                }
            }
            w.rhs[a] = -s;
        }
        linalg::cholesky_solve(&w.chol[..nf * nf], nf, &mut w.rhs[..nf]);
        w.search.fill(0.0);
        for a in 0..nf {
            let i = w.free_idx[a];
            w.search[i] = w.rhs[a] - w.x[i];
        }
        let sdotg = linalg::dot(&w.search, &w.grad);
        if sdotg >= 0.0 {
            break;
        }
        // projected Armijo line search: sufficient decrease against the
        // first-order change along the projected displacement (a component
        // that the projection stops at a bound contributes only the
        // distance it moved)
        let mut step = 1.0;
        let mut accepted = false;
        while step >= MIN_STEP {
            let mut slope = 0.0;
            for i in 0..m {
                w.trial[i] = (w.x[i] + step * w.search[i]).clamp(lo[i], hi[i]);
                slope += w.grad[i] * (w.trial[i] - w.x[i]);
            }
            let vt = w.value(h, g, &w.trial);
            if slope < 0.0 && vt - value <= ARMIJO * slope {
                let improve = value - vt;
                std::mem::swap(&mut w.x, &mut w.trial);
                value = vt;
                accepted = true;
                if iter > 0 && improve < MIN_REL_IMPROVE * value.abs() {
                    step = 0.0;
                }
                break;
            }
            step *= STEP_DEC;
        }
        if !accepted || step == 0.0 {
            break;
        }
    }
    // make the free set and factor consistent with the final point
    w.gradient(h, g);
    if w.update_free_set(lo, hi) {
        w.factor(h)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_small_box_qp_with_kkt_conditions() {
        // H spd, unconstrained minimiser (-1, 2) violates x0 <= 0.5 ... check KKT
        let h = [2.0, 0.5, 0.5, 1.0];
        let g = [1.0, -2.0];
        let lo = [-0.5, -1.0];
        let hi = [0.5, 1.0];
        let mut w = BoxQp::new(2);
        box_qp(&mut w, &h, &g, &lo, &hi, &[0.0, 0.0]).unwrap();
        let x = w.x.clone();
        let grad = [
            g[0] + h[0] * x[0] + h[1] * x[1],
            g[1] + h[2] * x[0] + h[3] * x[1],
        ];
        for i in 0..2 {
            assert!(x[i] >= lo[i] && x[i] <= hi[i]);
            if x[i] > lo[i] && x[i] < hi[i] {
                assert!(grad[i].abs() < 1e-12, "free gradient {grad:?} at {x:?}");
            } else if x[i] == lo[i] {
                assert!(grad[i] >= 0.0);
            } else {
                assert!(grad[i] <= 0.0);
            }
        }
        // x1 hits its upper bound 1; x0 then solves 2 x0 + 0.5 + 1 = 0
        assert_eq!(x[1], 1.0);
        assert_eq!(x[0], -0.5);
        assert_eq!(w.n_free, 0);
    }

    #[test]
    fn reports_indefinite_hessian() {
        let h = [1.0, 2.0, 2.0, 1.0];
        let mut w = BoxQp::new(2);
        let inf = f64::INFINITY;
        assert_eq!(
            box_qp(
                &mut w,
                &h,
                &[1.0, 1.0],
                &[-inf, -inf],
                &[inf, inf],
                &[0.0, 0.0]
            ),
            Err(NotPositiveDefinite)
        );
    }
}
