//! Finite-difference second derivatives for a model whose Jacobians cost
//! little per point but much per call (a vectorized Python or GPU model):
//! the perturbed Jacobians of every knot of a linearisation from one call.

use std::sync::Mutex;

use crate::error::ModelResult;
use crate::problem::dynamics::Hessians;
use crate::problem::finite_diff::{
    contract_differences, contracted_second_derivatives_along, perturbed_points,
};

/// At most this many floats of perturbed Jacobians are held at once
/// (8 MB); longer trajectories are differenced in chunks of knots.
const MAX_FLOATS: usize = 1 << 20;

/// The central differences of
/// [`ContinuousDynamics::second_derivatives`](crate::ContinuousDynamics::second_derivatives)'s
/// default, with the Jacobians at the 2 (n + m) perturbed points of *every*
/// knot from one vectorized call instead of one call per knot.
///
/// The backward pass asks for the second derivatives knot by knot (their
/// weights, `V_x` of the next step, come from the sweep), but the Jacobians
/// they difference do not depend on the weights. A model that
/// [`remember`](Self::remember)s the points of its last
/// `jacobians_along` call and answers `second_derivatives` through
/// [`second_derivatives`](Self::second_derivatives) gets all of them from one
/// call on the first knot asked for (in chunks of at most 2²⁰ floats of
/// Jacobians). A point that is not one of the remembered knots, or a call
/// while another holds the cache, is differenced on its own, as the default
/// does: the numbers are the same either way.
///
/// # Example
///
/// ```
/// use ilqr_core::{BatchedDifferences, Hessians, ModelResult};
///
/// // g(x, u) = (x0 · u0), Jacobians of every point from one call
/// let calls = std::cell::Cell::new(0);
/// let jac_along = |xs: &[f64], us: &[f64], a: &mut [f64], b: &mut [f64]| -> ModelResult<()> {
///     calls.set(calls.get() + 1);
///     for k in 0..us.len() {
///         a[k] = us[k];
///         b[k] = xs[k];
///     }
///     Ok(())
/// };
/// let batch = BatchedDifferences::new(1, 1, 1);
/// batch.remember(&[1.0, 2.0, 3.0], &[0.5, 0.25, 0.125]);
/// let (mut xx, mut ux, mut uu) = ([0.0], [0.0], [0.0]);
/// for (x, u) in [(3.0, 0.125), (2.0, 0.25), (1.0, 0.5)] {
///     let out = Hessians { xx: &mut xx, ux: &mut ux, uu: &mut uu };
///     batch.second_derivatives(&[x], &[u], &[2.0], jac_along, out)?;
///     assert!((ux[0] - 2.0).abs() < 1e-9 && xx[0].abs() < 1e-9);
/// }
/// assert_eq!(calls.get(), 1);
/// # Ok::<(), ilqr_core::ModelError>(())
/// ```
#[derive(Debug)]
pub struct BatchedDifferences {
    n_out: usize,
    n: usize,
    m: usize,
    /// Floats of Jacobians held at once ([`MAX_FLOATS`]; smaller in tests).
    max_floats: usize,
    cache: Mutex<Cache>,
}

/// The remembered knots and the perturbed Jacobians of a chunk of them.
#[derive(Debug, Default)]
struct Cache {
    xs: Vec<f64>,
    us: Vec<f64>,
    /// Knots `first..first + count` have their Jacobians in `a`, `b`.
    first: usize,
    count: usize,
    steps: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    points_x: Vec<f64>,
    points_u: Vec<f64>,
    grad: Vec<f64>,
    /// The knot found last (the backward pass walks down from it).
    hint: usize,
}

impl BatchedDifferences {
    /// For a function with `n_out` outputs of `n` states and `m` controls
    /// (`n_out = n` for a model's dynamics).
    pub fn new(n_out: usize, n: usize, m: usize) -> Self {
        Self {
            n_out,
            n,
            m,
            max_floats: MAX_FLOATS,
            cache: Mutex::new(Cache::default()),
        }
    }

    /// Remembers the knots `xs` (K × n) and `us` (K × m) of a linearisation
    /// and forgets the Jacobians of the previous ones. Slices whose lengths
    /// do not hold the same K knots leave nothing remembered; while another
    /// call holds the cache the old knots stay (their Jacobians are still
    /// theirs: a knot is found by its point, never by its index).
    pub fn remember(&self, xs: &[f64], us: &[f64]) {
        let Ok(mut c) = self.cache.try_lock() else {
            return;
        };
        let knots = xs.len().checked_div(self.n).unwrap_or(0);
        c.count = 0;
        c.xs.clear();
        c.us.clear();
        if knots * self.n == xs.len() && us.len() == knots * self.m {
            c.xs.extend_from_slice(xs);
            c.us.extend_from_slice(us);
        }
    }

    /// The second derivatives of `w · g(x, u)` by central differences of
    /// the Jacobians, `jac_along(xs, us, A, B)` giving them at many points
    /// at once (as [`ContinuousDynamics::jacobians_along`](crate::ContinuousDynamics::jacobians_along)
    /// does). If `(x, u)` is one of the remembered knots, the Jacobians of
    /// its whole chunk of knots come from one `jac_along` call, made the
    /// first time one of them is asked for.
    pub fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        mut jac_along: impl FnMut(&[f64], &[f64], &mut [f64], &mut [f64]) -> ModelResult<()>,
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        let (n, m, n_out) = (self.n, self.m, self.n_out);
        let cache = if x.len() == n && u.len() == m {
            self.cache.try_lock().ok()
        } else {
            None
        };
        let Some(mut c) = cache else {
            return contracted_second_derivatives_along(n_out, x, u, w, jac_along, out);
        };
        let Some(k) = c.find(x, u, n, m) else {
            return contracted_second_derivatives_along(n_out, x, u, w, jac_along, out);
        };
        let d = n + m;
        if !(c.first..c.first + c.count).contains(&k) {
            c.fill(k, (n_out, n, m), self.max_floats, &mut jac_along)?;
        }
        let c = &mut *c;
        let j = k - c.first;
        let (per_a, per_b) = (2 * d * n_out * n, 2 * d * n_out * m);
        contract_differences(
            n_out,
            (n, m),
            w,
            (
                &c.a[j * per_a..(j + 1) * per_a],
                &c.b[j * per_b..(j + 1) * per_b],
            ),
            &c.steps[j * d..(j + 1) * d],
            &mut c.grad,
            out,
        );
        Ok(())
    }
}

impl Cache {
    /// The remembered knot at `(x, u)`, looked for first just below and at
    /// the last one found.
    fn find(&mut self, x: &[f64], u: &[f64], n: usize, m: usize) -> Option<usize> {
        let knots = self.xs.len().checked_div(n).unwrap_or(0);
        let is = |k: usize| self.xs[k * n..(k + 1) * n] == *x && self.us[k * m..(k + 1) * m] == *u;
        let guesses = [self.hint.wrapping_sub(1), self.hint];
        let k = guesses
            .into_iter()
            .filter(|&k| k < knots)
            .chain((0..knots).rev())
            .find(|&k| is(k))?;
        self.hint = k;
        Some(k)
    }

    /// The perturbed Jacobians of the chunk of knots that ends at `k`.
    fn fill(
        &mut self,
        k: usize,
        (n_out, n, m): (usize, usize, usize),
        max_floats: usize,
        jac_along: &mut impl FnMut(&[f64], &[f64], &mut [f64], &mut [f64]) -> ModelResult<()>,
    ) -> ModelResult<()> {
        let d = n + m;
        let per_knot = 2 * d * n_out * d;
        let count = (max_floats / per_knot.max(1)).clamp(1, k + 1);
        let first = k + 1 - count;
        self.count = 0;
        self.steps.resize(count * d, 0.0);
        self.points_x.resize(count * 2 * d * n, 0.0);
        self.points_u.resize(count * 2 * d * m, 0.0);
        self.a.resize(count * 2 * d * n_out * n, 0.0);
        self.b.resize(count * 2 * d * n_out * m, 0.0);
        self.grad.resize(2 * d, 0.0);
        for j in 0..count {
            let knot = first + j;
            perturbed_points(
                &self.xs[knot * n..(knot + 1) * n],
                &self.us[knot * m..(knot + 1) * m],
                d,
                &mut self.points_x[j * 2 * d * n..(j + 1) * 2 * d * n],
                &mut self.points_u[j * 2 * d * m..(j + 1) * 2 * d * m],
                &mut self.steps[j * d..(j + 1) * d],
            );
        }
        jac_along(&self.points_x, &self.points_u, &mut self.a, &mut self.b)?;
        self.first = first;
        self.count = count;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    const N: usize = 3;
    const M: usize = 2;

    /// Jacobians of g(x, u) = (sin(x0) u0, x1 x2 + u1², exp(x0 u1)) at many points.
    fn jac_along(
        calls: &Cell<usize>,
    ) -> impl Fn(&[f64], &[f64], &mut [f64], &mut [f64]) -> ModelResult<()> + '_ {
        move |xs, us, a, b| {
            calls.set(calls.get() + 1);
            for p in 0..xs.len() / N {
                let (x, u) = (&xs[p * N..(p + 1) * N], &us[p * M..(p + 1) * M]);
                let e = (x[0] * u[1]).exp();
                let ja = [
                    [x[0].cos() * u[0], 0.0, 0.0],
                    [0.0, x[2], x[1]],
                    [u[1] * e, 0.0, 0.0],
                ];
                let jb = [[x[0].sin(), 0.0], [0.0, 2.0 * u[1]], [0.0, x[0] * e]];
                for i in 0..N {
                    a[p * N * N + i * N..p * N * N + (i + 1) * N].copy_from_slice(&ja[i]);
                    b[p * N * M + i * M..p * N * M + (i + 1) * M].copy_from_slice(&jb[i]);
                }
            }
            Ok(())
        }
    }

    fn knots(count: usize, shift: f64) -> (Vec<f64>, Vec<f64>) {
        let xs = (0..count * N)
            .map(|i| (0.37 * i as f64 + shift).sin())
            .collect();
        let us = (0..count * M).map(|i| (0.61 * i as f64).cos()).collect();
        (xs, us)
    }

    type Blocks = [Vec<f64>; 3];

    fn run(f: impl FnOnce(Hessians<'_>) -> ModelResult<()>) -> Blocks {
        let mut h = [vec![0.0; N * N], vec![0.0; M * N], vec![0.0; M * M]];
        let [xx, ux, uu] = &mut h;
        f(Hessians { xx, ux, uu }).unwrap();
        h
    }

    fn direct(x: &[f64], u: &[f64], w: &[f64]) -> Blocks {
        let calls = Cell::new(0);
        run(|out| contracted_second_derivatives_along(N, x, u, w, jac_along(&calls), out))
    }

    /// Every knot in the backward pass's order, then in another order, and
    /// a point that is not a knot: the same numbers as the per-point
    /// differences, with one call per chunk of knots.
    #[test]
    fn batched_differences_equal_the_per_point_ones_with_a_call_per_chunk() {
        let count = 7;
        let (xs, us) = knots(count, 0.0);
        let w = [0.7, -1.3, 0.4];
        for (chunk, calls_down) in [(count, 1), (2, 4), (1, 7)] {
            let mut batch = BatchedDifferences::new(N, N, M);
            batch.max_floats = chunk * 2 * (N + M) * N * (N + M);
            batch.remember(&xs, &us);
            let calls = Cell::new(0);
            let at = |k: usize| {
                let (x, u) = (&xs[k * N..(k + 1) * N], &us[k * M..(k + 1) * M]);
                let got = run(|out| batch.second_derivatives(x, u, &w, jac_along(&calls), out));
                assert_eq!(got, direct(x, u, &w), "knot {k}, chunk {chunk}");
            };
            (0..count).rev().for_each(at);
            assert_eq!(calls.get(), calls_down, "chunk {chunk}");
            // a second sweep reuses the Jacobians only if they fit one chunk
            (0..count).rev().for_each(at);
            let again = if chunk == count { 0 } else { calls_down };
            assert_eq!(calls.get(), calls_down + again, "chunk {chunk}, again");
            for k in [3, 0, 6, 4] {
                at(k);
            }
            let before = calls.get();
            let (x, u) = ([0.1, 0.2, 0.3], [0.4, 0.5]);
            let got = run(|out| batch.second_derivatives(&x, &u, &w, jac_along(&calls), out));
            assert_eq!(got, direct(&x, &u, &w));
            assert_eq!(calls.get(), before + 1);
        }
    }

    /// New knots replace the old ones and their Jacobians; an error of the
    /// model reaches the caller and the next call tries again.
    #[test]
    fn remembering_forgets_the_old_jacobians_and_errors_propagate() {
        let batch = BatchedDifferences::new(N, N, M);
        let w = [1.0, 2.0, -0.5];
        let (xs, us) = knots(5, 0.0);
        batch.remember(&xs, &us);
        let calls = Cell::new(0);
        let (x, u) = (&xs[4 * N..], &us[4 * M..]);
        run(|out| batch.second_derivatives(x, u, &w, jac_along(&calls), out));
        // the same last knot, the others moved
        let (mut xs2, us2) = knots(5, 1.0);
        xs2[4 * N..].copy_from_slice(x);
        batch.remember(&xs2, &us2);
        for k in (0..5).rev() {
            let (x, u) = (&xs2[k * N..(k + 1) * N], &us2[k * M..(k + 1) * M]);
            let got = run(|out| batch.second_derivatives(x, u, &w, jac_along(&calls), out));
            assert_eq!(got, direct(x, u, &w), "knot {k}");
        }
        assert_eq!(calls.get(), 2);
        let failing = |_: &[f64], _: &[f64], _: &mut [f64], _: &mut [f64]| {
            Err(crate::ModelError::msg("boom"))
        };
        batch.remember(&xs, &us);
        let mut h = [vec![0.0; N * N], vec![0.0; M * N], vec![0.0; M * M]];
        let [xx, ux, uu] = &mut h;
        let err = batch.second_derivatives(x, u, &w, failing, Hessians { xx, ux, uu });
        assert!(err.is_err());
        let got = run(|out| batch.second_derivatives(x, u, &w, jac_along(&calls), out));
        assert_eq!(got, direct(x, u, &w));
        assert_eq!(calls.get(), 3);
    }
}
