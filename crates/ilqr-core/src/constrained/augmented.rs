//! The augmented-Lagrangian cost: the problem's cost plus, for every
//! constraint at its knots, the penalty of its multipliers λ and penalty
//! weight ρ (Powell–Hestenes–Rockafellar):
//!
//! - equality `c = 0`: `λᵀ c + ρ/2 |c|²`;
//! - inequality `g ≤ 0`: `Σᵢ (max(0, λᵢ + ρ gᵢ)² − λᵢ²) / (2ρ)`,
//!
//! whose gradient is `Jᵀ μ` with `μ = λ + ρ c` (equality) or `μ = max(0,
//! λ + ρ g)` (inequality), and whose Gauss–Newton Hessian is `ρ Jᵀ J` over
//! the active components (all for an equality, `λᵢ + ρ gᵢ > 0` for an
//! inequality). `μ` is the multiplier update of the outer loop.

use std::sync::Arc;

use crate::error::ModelResult;
use crate::problem::{Cost, Hessians};
use crate::scratch::with_scratch;

use super::constraint::{Constraint, ConstraintKind, Knots};

/// The multipliers and penalty weights of every constraint: for a path
/// constraint of dimension p, `lambda` holds N · p values (knot after knot;
/// zeros at knots it does not hold at), for a terminal one p.
#[derive(Debug, Clone)]
pub(crate) struct Multipliers {
    pub lambda: Vec<Vec<f64>>,
    pub rho: Vec<f64>,
}

impl Multipliers {
    pub fn new(constraints: &[Arc<dyn Constraint>], horizon: usize, rho: f64) -> Self {
        let lambda = constraints
            .iter()
            .map(|c| match c.knots() {
                Knots::Terminal => vec![0.0; c.dim()],
                _ => vec![0.0; horizon * c.dim()],
            })
            .collect();
        Self {
            lambda,
            rho: vec![rho; constraints.len()],
        }
    }

    /// The multipliers of constraint `j` at knot `k` (the terminal one's
    /// for a terminal constraint).
    pub fn at(&self, j: usize, k: usize, dim: usize) -> &[f64] {
        let l = &self.lambda[j];
        if l.len() == dim {
            l
        } else {
            &l[k * dim..(k + 1) * dim]
        }
    }
}

/// `μ` of one component: the multiplier the penalty's gradient weights the
/// constraint's gradient with, and whether the component is active.
pub(crate) fn weight(kind: ConstraintKind, value: f64, lambda: f64, rho: f64) -> (f64, bool) {
    match kind {
        ConstraintKind::Equality => (lambda + rho * value, true),
        ConstraintKind::Inequality => {
            let mu = lambda + rho * value;
            if mu > 0.0 {
                (mu, true)
            } else {
                (0.0, false)
            }
        }
    }
}

/// The penalty of the values `v` with multipliers `lambda` and weight `rho`.
fn penalty(kind: ConstraintKind, v: &[f64], lambda: &[f64], rho: f64) -> f64 {
    v.iter()
        .zip(lambda)
        .map(|(&v, &l)| match kind {
            ConstraintKind::Equality => l * v + 0.5 * rho * v * v,
            ConstraintKind::Inequality => {
                let mu = (l + rho * v).max(0.0);
                (mu * mu - l * l) / (2.0 * rho)
            }
        })
        .sum()
}

/// The problem's cost with the penalties of `constraints` added.
pub(crate) struct Augmented<'a, C> {
    pub cost: &'a C,
    pub constraints: &'a [Arc<dyn Constraint>],
    pub multipliers: &'a Multipliers,
}

impl<C: Cost> Augmented<'_, C> {
    /// The constraints that hold at knot `k` (`None`: the terminal knot).
    fn active(&self, k: Option<usize>) -> impl Iterator<Item = (usize, &Arc<dyn Constraint>)> {
        self.constraints
            .iter()
            .enumerate()
            .filter(move |(_, c)| match k {
                Some(k) => c.knots().holds_at(k),
                None => c.knots() == Knots::Terminal,
            })
    }

    /// The sum of the penalties at `(x, u)` of knot `k`.
    fn penalties(&self, x: &[f64], u: &[f64], k: Option<usize>) -> ModelResult<f64> {
        let mut total = 0.0;
        for (j, c) in self.active(k) {
            let p = c.dim();
            let knot = k.unwrap_or(0);
            total += with_scratch(p, |v| -> ModelResult<f64> {
                c.value(x, u, knot, v)?;
                let l = self.multipliers.at(j, knot, p);
                Ok(penalty(c.kind(), v, l, self.multipliers.rho[j]))
            })?;
        }
        Ok(total)
    }

    /// Adds the penalties' gradients and Gauss–Newton Hessians at `(x, u)`
    /// of knot `k` to `lx`, `lu` and `hess` (`u`, `lu` and the control
    /// blocks empty at the terminal knot).
    fn add_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: Option<usize>,
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        let (n, m) = (x.len(), u.len());
        let knot = k.unwrap_or(0);
        for (j, c) in self.active(k) {
            let p = c.dim();
            let rho = self.multipliers.rho[j];
            with_scratch(p + p * n + p * m, |s| -> ModelResult<()> {
                let (v, s) = s.split_at_mut(p);
                let (cx, cu) = s.split_at_mut(p * n);
                c.value(x, u, knot, v)?;
                c.jacobians(x, u, knot, cx, cu)?;
                let l = self.multipliers.at(j, knot, p);
                for r in 0..p {
                    let (mu, active) = weight(c.kind(), v[r], l[r], rho);
                    let (gx, gu) = (&cx[r * n..(r + 1) * n], &cu[r * m..(r + 1) * m]);
                    for (a, &g) in lx.iter_mut().zip(gx) {
                        *a += mu * g;
                    }
                    for (a, &g) in lu.iter_mut().zip(gu) {
                        *a += mu * g;
                    }
                    if !active {
                        continue;
                    }
                    for i in 0..n {
                        for jj in 0..n {
                            hess.xx[i * n + jj] += rho * gx[i] * gx[jj];
                        }
                    }
                    for i in 0..m {
                        for jj in 0..n {
                            hess.ux[i * n + jj] += rho * gu[i] * gx[jj];
                        }
                        for jj in 0..m {
                            hess.uu[i * m + jj] += rho * gu[i] * gu[jj];
                        }
                    }
                }
                Ok(())
            })?;
        }
        Ok(())
    }
}

impl<C: Cost> Cost for Augmented<'_, C> {
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        Ok(self.cost.running(x, u, k)? + self.penalties(x, u, Some(k))?)
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        Ok(self.cost.terminal(x)? + self.penalties(x, &[], None)?)
    }
    fn running_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        let Hessians { xx, ux, uu } = hess;
        let own = Hessians {
            xx: &mut *xx,
            ux: &mut *ux,
            uu: &mut *uu,
        };
        self.cost.running_derivatives(x, u, k, lx, lu, own)?;
        self.add_derivatives(x, u, Some(k), lx, lu, Hessians { xx, ux, uu })
    }
    fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
        self.cost.terminal_derivatives(x, vx, vxx)?;
        let hess = Hessians {
            xx: vxx,
            ux: &mut [],
            uu: &mut [],
        };
        self.add_derivatives(x, &[], None, vx, &mut [], hess)
    }
    fn steps(&self) -> Option<usize> {
        self.cost.steps()
    }
}
