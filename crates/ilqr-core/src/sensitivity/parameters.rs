//! The parameters a sensitivity differentiates by: the [`Parameters`] trait
//! (the partial derivatives of one part of the problem, the dynamics or the
//! cost, contracted as (S3)–(S5) need them), exact for [`QuadraticCost`]
//! and [`LinearDynamics`], and by central finite differences of the
//! dynamics for any model built from a parameter vector
//! ([`FiniteDifferences`]).

use super::{Adjoint, Sensitivity, TangentTerms};
use crate::error::{check_finite, check_len, Error};
use crate::linalg;
use crate::problem::{Dynamics, LinearDynamics, QuadraticCost};

/// A named block of parameters and its shape (`[]` for a number); a
/// [`Parameters`]' values are its blocks' values back to back, each
/// row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Block {
    /// Its name (`"Q"`, `"A"`, `"mass"`, …).
    pub name: String,
    /// Its shape.
    pub shape: Vec<usize>,
}

impl Block {
    /// A block of `name` and `shape`.
    ///
    /// ```
    /// use ilqr_core::sensitivity::Block;
    /// assert_eq!(Block::new("Q", &[2, 2]).size(), 4);
    /// assert_eq!(Block::new("mass", &[]).size(), 1);
    /// ```
    pub fn new(name: impl Into<String>, shape: &[usize]) -> Self {
        Self {
            name: name.into(),
            shape: shape.to_vec(),
        }
    }

    /// Its number of values.
    pub fn size(&self) -> usize {
        self.shape.iter().product()
    }
}

/// The number of values of `blocks`.
pub(super) fn count(blocks: &[Block]) -> usize {
    blocks.iter().map(Block::size).sum()
}

/// One part of a problem (its cost or its dynamics) as a function of a
/// parameter vector `p`: its partial derivatives in `p`, contracted as a
/// sensitivity needs them. Implement it for a model with exact partial
/// derivatives; [`FiniteDifferences`] gives them for any model built from
/// `p`.
///
/// With `λ` the costates, `f_k` the dynamics and `l_k`, `φ` the cost at the
/// solution:
/// - [`vjp`](Parameters::vjp) adds to `grad` (one value per parameter) the
///   gradient of (S5): `Σ_k [w_{k+1}ᵀ ∂_p f_k + a_kᵀ ∂_p ∇_z (l_k + λ_{k+1}ᵀ f_k)]
///   + a_Nᵀ ∂_p φ_x + J̄ (Σ_k ∂_p l_k + ∂_p φ)`, with the adjoint's `a`, `w`, `J̄`;
/// - [`jvp`](Parameters::jvp) adds to the terms (S3, S4) of a tangent `dp`:
///   `c_k += ∂_p f_k dp`, `(q_k, r_k) += ∂_p ∇_z (l_k + λ_{k+1}ᵀ f_k) dp`,
///   `q_N += ∂_p φ_x dp`, `cost += (Σ_k ∂_p l_k + ∂_p φ) dp`.
///
/// ```
/// use ilqr_core::sensitivity::{Parameters, Sensitivity};
/// use ilqr_core::{solve, LinearDynamics, Options, Problem, QuadraticCost};
/// let dynamics = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1)?;
/// let cost = QuadraticCost::new(vec![0.0], vec![1.0], vec![1.0], vec![0.0], 1.0)?;
/// let problem = Problem::new(dynamics, cost, vec![3.0], 2)?;
/// let solution = solve(&problem, None, &Options::default())?;
/// let sens = Sensitivity::new(&problem, &solution)?;
/// let names: Vec<_> = problem.cost.blocks().into_iter().map(|b| b.name).collect();
/// assert_eq!(names, ["Q", "R", "Qf", "x_target"]);
/// // dJ*/dR by the adjoint and by a tangent agree
/// let grad = sens.gradient(&problem.cost, &sens.vjp(None, None, 1.0)?)?;
/// let mut terms = sens.tangent_terms();
/// problem.cost.jvp(&sens, &[0.0, 1.0, 0.0, 0.0], &mut terms)?;
/// assert!((sens.jvp(&terms)?.cost - grad[1]).abs() < 1e-12);
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub trait Parameters {
    /// The named blocks of the parameter vector, in order.
    fn blocks(&self) -> Vec<Block>;

    /// Adds this part's share of the gradient (S5) for `adjoint` to `grad`.
    fn vjp(&self, at: &Sensitivity, adjoint: &Adjoint, grad: &mut [f64]) -> Result<(), Error>;

    /// Adds this part's terms (S3, S4) for the tangent `dp` to `terms`.
    fn jvp(&self, at: &Sensitivity, dp: &[f64], terms: &mut TangentTerms) -> Result<(), Error>;
}

/// Checks that the parameters of `what`, of `blocks`, fit `v`.
fn check_vector(what: &'static str, blocks: &[Block], v: &[f64]) -> Result<(), Error> {
    check_len(what, v, count(blocks))?;
    check_finite(what, v)
}

/// Checks that the part's dimensions are the sensitivity's.
fn check_dims(what: &'static str, at: &Sensitivity, n: usize, m: usize) -> Result<(), Error> {
    if (n, m) != (at.state_dim(), at.control_dim()) {
        return Err(Error::Invalid {
            what,
            reason: format!(
                "has n = {n}, m = {m}, but the solution n = {}, m = {}",
                at.state_dim(),
                at.control_dim()
            ),
        });
    }
    Ok(())
}

/// `g += s · ½ (a bᵀ + b aᵀ)` for the row-major r × r matrix `g`.
fn add_sym_outer(g: &mut [f64], a: &[f64], b: &[f64], s: f64) {
    let r = a.len();
    for i in 0..r {
        for j in 0..r {
            g[i * r + j] += 0.5 * s * (a[i] * b[j] + b[i] * a[j]);
        }
    }
}

/// `y += s · ½ (W + Wᵀ) v` for the row-major r × r matrix `w`.
fn add_sym_matvec(y: &mut [f64], w: &[f64], v: &[f64], s: f64) {
    let r = v.len();
    for i in 0..r {
        let mut acc = 0.0;
        for j in 0..r {
            acc += 0.5 * (w[i * r + j] + w[j * r + i]) * v[j];
        }
        y[i] += s * acc;
    }
}

/// The parameters of a [`QuadraticCost`], exact: the blocks `Q` (n × n),
/// `R` (m × m), `Qf` (n × n) and `x_target` (n), or with a tracking
/// reference of L steps `x_ref` (L + 1 × n) and `u_ref` (L × m) in place of
/// `x_target`. The weights' gradients are symmetric (the cost reads a
/// weight as symmetric: its gradient is with respect to symmetric
/// changes), and a tangent's weight changes are symmetrised.
impl Parameters for QuadraticCost {
    fn blocks(&self) -> Vec<Block> {
        let (n, m) = (self.state_dim(), self.control_dim());
        let mut blocks = vec![
            Block::new("Q", &[n, n]),
            Block::new("R", &[m, m]),
            Block::new("Qf", &[n, n]),
        ];
        match self.reference_steps() {
            Some(steps) => {
                blocks.push(Block::new("x_ref", &[steps + 1, n]));
                blocks.push(Block::new("u_ref", &[steps, m]));
            }
            None => blocks.push(Block::new("x_target", &[n])),
        }
        blocks
    }

    fn vjp(&self, at: &Sensitivity, adjoint: &Adjoint, grad: &mut [f64]) -> Result<(), Error> {
        let (n, m, big_n) = (self.state_dim(), self.control_dim(), at.horizon());
        check_dims("cost", at, n, m)?;
        check_len("grad", grad, count(&self.blocks()))?;
        let (dt, cost_bar) = (self.dt(), adjoint.cost_bar);
        let (g_q, rest) = grad.split_at_mut(n * n);
        let (g_r, rest) = rest.split_at_mut(m * m);
        let (g_qf, g_targets) = rest.split_at_mut(n * n);
        let (mut e, mut d, mut v) = (vec![0.0; n], vec![0.0; m], vec![0.0; n.max(m)]);
        for k in 0..=big_n {
            let (target, row) = state_target(self, k, big_n);
            for i in 0..n {
                e[i] = at.x(k)[i] - target[i];
            }
            let ax = &adjoint.dx[k * n..(k + 1) * n];
            let (w, g_w, scale) = if k < big_n {
                (self.q(), &mut *g_q, dt)
            } else {
                (self.qf(), &mut *g_qf, 1.0)
            };
            // ∂/∂W of aᵀ W e + J̄ ½ eᵀ W e
            add_sym_outer(g_w, ax, &e, scale);
            add_sym_outer(g_w, &e, &e, 0.5 * scale * cost_bar);
            // ∂/∂t: −W (a + J̄ e)
            for i in 0..n {
                v[i] = ax[i] + cost_bar * e[i];
            }
            let g_t = &mut g_targets[row * n..(row + 1) * n];
            add_sym_matvec(g_t, w, &v[..n], -scale);
            if k == big_n {
                break;
            }
            let (u_target, u_row) = control_target(self, k);
            for i in 0..m {
                d[i] = at.u(k)[i] - u_target.map_or(0.0, |t| t[i]);
            }
            let au = &adjoint.du[k * m..(k + 1) * m];
            add_sym_outer(g_r, au, &d, dt);
            add_sym_outer(g_r, &d, &d, 0.5 * dt * cost_bar);
            if let Some(u_row) = u_row {
                for i in 0..m {
                    v[i] = au[i] + cost_bar * d[i];
                }
                let start = big_n_rows(self) * n + u_row * m;
                let g_u = &mut g_targets[start..start + m];
                add_sym_matvec(g_u, self.r(), &v[..m], -dt);
            }
        }
        Ok(())
    }

    fn jvp(&self, at: &Sensitivity, dp: &[f64], terms: &mut TangentTerms) -> Result<(), Error> {
        let (n, m, big_n) = (self.state_dim(), self.control_dim(), at.horizon());
        check_dims("cost", at, n, m)?;
        check_vector("dp", &self.blocks(), dp)?;
        let dt = self.dt();
        let (d_q, rest) = dp.split_at(n * n);
        let (d_r, rest) = rest.split_at(m * m);
        let (d_qf, d_targets) = rest.split_at(n * n);
        let (mut e, mut d, mut v) = (vec![0.0; n], vec![0.0; m], vec![0.0; n.max(m)]);
        for k in 0..=big_n {
            let (target, row) = state_target(self, k, big_n);
            for i in 0..n {
                e[i] = at.x(k)[i] - target[i];
            }
            let (w, d_w, scale) = if k < big_n {
                (self.q(), d_q, dt)
            } else {
                (self.qf(), d_qf, 1.0)
            };
            let d_t = &d_targets[row * n..(row + 1) * n];
            // ∇_x l = s W (x − t): its change s (dW e − W dt)
            let q = &mut terms.q[k * n..(k + 1) * n];
            v[..n].fill(0.0);
            add_sym_matvec(&mut v[..n], d_w, &e, 1.0);
            for i in 0..n {
                q[i] += scale * v[i];
            }
            terms.cost += 0.5 * scale * linalg::dot(&e, &v[..n]);
            v[..n].fill(0.0);
            add_sym_matvec(&mut v[..n], w, d_t, 1.0);
            for i in 0..n {
                q[i] -= scale * v[i];
            }
            terms.cost -= scale * linalg::dot(&e, &v[..n]);
            if k == big_n {
                break;
            }
            let (u_target, u_row) = control_target(self, k);
            for i in 0..m {
                d[i] = at.u(k)[i] - u_target.map_or(0.0, |t| t[i]);
            }
            let r = &mut terms.r[k * m..(k + 1) * m];
            v[..m].fill(0.0);
            add_sym_matvec(&mut v[..m], d_r, &d, 1.0);
            for i in 0..m {
                r[i] += dt * v[i];
            }
            terms.cost += 0.5 * dt * linalg::dot(&d, &v[..m]);
            if let Some(u_row) = u_row {
                let start = big_n_rows(self) * n + u_row * m;
                let d_u = &d_targets[start..start + m];
                v[..m].fill(0.0);
                add_sym_matvec(&mut v[..m], self.r(), d_u, 1.0);
                for i in 0..m {
                    r[i] -= dt * v[i];
                }
                terms.cost -= dt * linalg::dot(&d, &v[..m]);
            }
        }
        Ok(())
    }
}

/// The number of state target rows of a cost: L + 1 with a reference, 1
/// (`x_target`) without.
fn big_n_rows(cost: &QuadraticCost) -> usize {
    cost.reference_steps().map_or(1, |steps| steps + 1)
}

/// The state target of knot `k` (the terminal one for `k = N`) and its row
/// in the target blocks: `x_ref[min(k, L)]` (`x_ref[L]` at the end), or
/// `x_target`, row 0.
fn state_target(cost: &QuadraticCost, k: usize, big_n: usize) -> (&[f64], usize) {
    let n = cost.state_dim();
    match cost.reference() {
        Some((x_ref, _)) => {
            let steps = x_ref.len() / n - 1;
            let j = if k == big_n { steps } else { k.min(steps) };
            (&x_ref[j * n..(j + 1) * n], j)
        }
        None => (cost.x_target(), 0),
    }
}

/// The control target of knot `k` and its row: `u_ref[min(k, L − 1)]`, or
/// none.
fn control_target(cost: &QuadraticCost, k: usize) -> (Option<&[f64]>, Option<usize>) {
    let m = cost.control_dim();
    match cost.reference() {
        Some((_, u_ref)) => {
            let i = k.min(u_ref.len() / m - 1);
            (Some(&u_ref[i * m..(i + 1) * m]), Some(i))
        }
        None => (None, None),
    }
}

/// The parameters of a [`LinearDynamics`], exact: `A` (n × n, or S × n × n
/// for S stored steps), `B` (n × m or S × n × m) and `c` (n, or S × n for
/// a per-step offset; without an offset, the gradient of a constant one
/// at zero).
impl Parameters for LinearDynamics {
    fn blocks(&self) -> Vec<Block> {
        let (n, m, steps) = (self.state_dim(), self.control_dim(), self.steps());
        let per_step = |shape: &[usize]| -> Vec<usize> {
            if steps == 1 {
                shape.to_vec()
            } else {
                [&[steps][..], shape].concat()
            }
        };
        let c = match self.offset() {
            Some(c) if c.len() != n => vec![steps, n],
            _ => vec![n],
        };
        vec![
            Block::new("A", &per_step(&[n, n])),
            Block::new("B", &per_step(&[n, m])),
            Block::new("c", &c),
        ]
    }

    fn vjp(&self, at: &Sensitivity, adjoint: &Adjoint, grad: &mut [f64]) -> Result<(), Error> {
        let (n, m, big_n) = (self.state_dim(), self.control_dim(), at.horizon());
        check_dims("dynamics", at, n, m)?;
        check_len("grad", grad, count(&self.blocks()))?;
        let steps = self.steps();
        let (g_a, rest) = grad.split_at_mut(steps * n * n);
        let (g_b, g_c) = rest.split_at_mut(steps * n * m);
        let per_step_c = g_c.len() != n;
        for k in 0..big_n {
            let s = self.matrix_index(k);
            let w = &adjoint.costates[(k + 1) * n..(k + 2) * n];
            let lambda = at.costate(k + 1);
            let (ax, au) = (
                &adjoint.dx[k * n..(k + 1) * n],
                &adjoint.du[k * m..(k + 1) * m],
            );
            let (x, u) = (at.x(k), at.u(k));
            let ga = &mut g_a[s * n * n..(s + 1) * n * n];
            let gb = &mut g_b[s * n * m..(s + 1) * n * m];
            for i in 0..n {
                for j in 0..n {
                    ga[i * n + j] += w[i] * x[j] + lambda[i] * ax[j];
                }
                for j in 0..m {
                    gb[i * m + j] += w[i] * u[j] + lambda[i] * au[j];
                }
            }
            let sc = if per_step_c { s } else { 0 };
            for i in 0..n {
                g_c[sc * n + i] += w[i];
            }
        }
        Ok(())
    }

    fn jvp(&self, at: &Sensitivity, dp: &[f64], terms: &mut TangentTerms) -> Result<(), Error> {
        let (n, m, big_n) = (self.state_dim(), self.control_dim(), at.horizon());
        check_dims("dynamics", at, n, m)?;
        check_vector("dp", &self.blocks(), dp)?;
        let steps = self.steps();
        let (d_a, rest) = dp.split_at(steps * n * n);
        let (d_b, d_c) = rest.split_at(steps * n * m);
        let per_step_c = d_c.len() != n;
        for k in 0..big_n {
            let s = self.matrix_index(k);
            let (da, db) = (
                &d_a[s * n * n..(s + 1) * n * n],
                &d_b[s * n * m..(s + 1) * n * m],
            );
            let sc = if per_step_c { s } else { 0 };
            let c = &mut terms.c[k * n..(k + 1) * n];
            for (c, dc) in c.iter_mut().zip(&d_c[sc * n..(sc + 1) * n]) {
                *c += dc;
            }
            linalg::add_matvec(c, da, at.x(k), n, n);
            linalg::add_matvec(c, db, at.u(k), n, m);
            let lambda = at.costate(k + 1);
            linalg::add_matvec_t(&mut terms.q[k * n..(k + 1) * n], da, lambda, n, n);
            linalg::add_matvec_t(&mut terms.r[k * m..(k + 1) * m], db, lambda, n, m);
        }
        Ok(())
    }
}

/// The parameters of dynamics built from a parameter vector `p` by
/// `build` (a model's parameter table, say), with partial derivatives by
/// central differences: `build(p ± h e_j)` with `h = ε^(1/3) max(1, |p_j|)`
/// (or `ε^(1/3)` times the scales of [`FiniteDifferences::with_scales`]),
/// each evaluated at every knot (`step` and `jacobians`). A VJP builds 2 P
/// models and evaluates each at the N knots; a JVP 2, `build(p ± t dp)`
/// with the step `t` that moves no `p_j` by more than its own `h`.
///
/// `build(params)` must be the problem's dynamics.
///
/// ```
/// use ilqr_core::sensitivity::{Block, FiniteDifferences, Parameters, Sensitivity};
/// use ilqr_core::{solve, LinearDynamics, Options, Problem, QuadraticCost};
/// // x_{k+1} = a x_k + u_k as a function of p = [a]
/// let build = |p: &[f64]| LinearDynamics::new(vec![p[0]], vec![1.0], 1, 1);
/// let cost = QuadraticCost::new(vec![1.0], vec![1.0], vec![1.0], vec![0.0], 1.0)?;
/// let problem = Problem::new(build(&[0.9])?, cost, vec![1.0], 5)?;
/// let sens = Sensitivity::new(&problem, &solve(&problem, None, &Options::default())?)?;
/// let by_differences = FiniteDifferences::new(vec![Block::new("a", &[])], vec![0.9], build)?;
/// let adjoint = sens.vjp(None, None, 1.0)?;
/// let exact = sens.gradient(&problem.dynamics, &adjoint)?; // A, B, c
/// let approx = sens.gradient(&by_differences, &adjoint)?;
/// assert!((approx[0] - exact[0]).abs() < 1e-8 * exact[0].abs());
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub struct FiniteDifferences<F> {
    blocks: Vec<Block>,
    params: Vec<f64>,
    /// Each parameter's scale: its step is `ε^(1/3)` times it.
    scales: Vec<f64>,
    build: F,
}

impl<F> std::fmt::Debug for FiniteDifferences<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FiniteDifferences")
            .field("blocks", &self.blocks)
            .field("params", &self.params)
            .field("scales", &self.scales)
            .finish()
    }
}

impl<F, D> FiniteDifferences<F>
where
    F: Fn(&[f64]) -> Result<D, Error>,
    D: Dynamics,
{
    /// The parameters `params` (finite, as many as `blocks` hold) of the
    /// dynamics `build(params)`.
    pub fn new(blocks: Vec<Block>, params: Vec<f64>, build: F) -> Result<Self, Error> {
        check_vector("params", &blocks, &params)?;
        let scales = params.iter().map(|p| p.abs().max(1.0)).collect();
        Ok(Self {
            blocks,
            params,
            scales,
            build,
        })
    }

    /// The same with the parameters' scales `scales` (one per parameter,
    /// positive and finite) in place of `max(1, |p_j|)`: parameter j's step
    /// is `ε^(1/3) scales[j]`. For parameters much smaller than 1 (a
    /// moment of inertia of 0.003 kg m², a moment arm of 2 cm), whose
    /// default step is a large part of their value, their sizes.
    ///
    /// ```
    /// use ilqr_core::sensitivity::{Block, FiniteDifferences};
    /// use ilqr_core::LinearDynamics;
    /// let build = |p: &[f64]| LinearDynamics::new(vec![1.0], vec![p[0]], 1, 1);
    /// let params = FiniteDifferences::new(vec![Block::new("b", &[])], vec![0.003], build)?;
    /// let params = params.with_scales(vec![0.003])?;
    /// assert_eq!(params.scales(), [0.003]);
    /// # Ok::<(), ilqr_core::Error>(())
    /// ```
    pub fn with_scales(mut self, scales: Vec<f64>) -> Result<Self, Error> {
        check_len("scales", &scales, self.params.len())?;
        if let Some(i) = scales.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Error::Invalid {
                what: "scales",
                reason: format!("must be positive and finite, got {} at {i}", scales[i]),
            });
        }
        self.scales = scales;
        Ok(self)
    }

    /// The parameters' scales (their steps are `ε^(1/3)` times these).
    pub fn scales(&self) -> &[f64] {
        &self.scales
    }

    /// The parameter values.
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// The same dynamics as a function of the blocks `names` only, the
    /// others held at their values: a VJP then builds 2 models per value of
    /// those blocks rather than of all (a fit of one model parameter need
    /// not difference a hundred). An unknown name is an error listing the
    /// blocks.
    ///
    /// ```
    /// use ilqr_core::sensitivity::{Block, FiniteDifferences, Parameters};
    /// use ilqr_core::LinearDynamics;
    /// let blocks = vec![Block::new("a", &[]), Block::new("b", &[])];
    /// let build = |p: &[f64]| LinearDynamics::new(vec![p[0]], vec![p[1]], 1, 1);
    /// let params = FiniteDifferences::new(blocks, vec![0.9, 1.0], build)?;
    /// let b = params.only(&["b"])?;
    /// assert_eq!(b.blocks(), [Block::new("b", &[])]);
    /// assert_eq!(b.params(), [1.0]);
    /// # Ok::<(), ilqr_core::Error>(())
    /// ```
    // the builder's type is an opaque closure: no alias can name it
    #[allow(clippy::type_complexity)]
    pub fn only(
        self,
        names: &[&str],
    ) -> Result<FiniteDifferences<impl Fn(&[f64]) -> Result<D, Error>>, Error> {
        let mut starts = Vec::with_capacity(self.blocks.len());
        let mut at = 0;
        for block in &self.blocks {
            starts.push(at);
            at += block.size();
        }
        if let Some(name) = names
            .iter()
            .find(|name| !self.blocks.iter().any(|b| b.name == **name))
        {
            return Err(Error::Invalid {
                what: "names",
                reason: format!(
                    "{name:?} is not a parameter block; the blocks are {}",
                    self.blocks
                        .iter()
                        .map(|b| format!("{:?}", b.name))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }
        // the kept blocks' ranges in the full vector, in the blocks' order
        let kept: Vec<(Block, std::ops::Range<usize>)> = self
            .blocks
            .iter()
            .zip(&starts)
            .filter(|(b, _)| names.contains(&b.name.as_str()))
            .map(|(b, &s)| (b.clone(), s..s + b.size()))
            .collect();
        let values = kept
            .iter()
            .flat_map(|(_, r)| self.params[r.clone()].iter().copied())
            .collect();
        let scales = kept
            .iter()
            .flat_map(|(_, r)| self.scales[r.clone()].iter().copied())
            .collect();
        let blocks = kept.iter().map(|(b, _)| b.clone()).collect();
        let ranges: Vec<_> = kept.into_iter().map(|(_, r)| r).collect();
        let (full, build) = (self.params, self.build);
        let only = FiniteDifferences::new(blocks, values, move |p: &[f64]| {
            let mut all = full.clone();
            let mut at = 0;
            for r in &ranges {
                all[r.clone()].copy_from_slice(&p[at..at + r.len()]);
                at += r.len();
            }
            build(&all)
        })?;
        only.with_scales(scales)
    }

    /// `Σ_k [wᵀ f_k + λ_{k+1}ᵀ (A_k a_x + B_k a_u)]` for the dynamics at
    /// `p`, or with no adjoint `(c, q, r) += s (f_k, A_kᵀ λ, B_kᵀ λ)`.
    fn contract(
        &self,
        p: &[f64],
        at: &Sensitivity,
        adjoint: Option<&Adjoint>,
        scale: f64,
        terms: Option<&mut TangentTerms>,
    ) -> Result<f64, Error> {
        let model = (self.build)(p)?;
        let (n, m, big_n) = (at.state_dim(), at.control_dim(), at.horizon());
        check_dims("dynamics", at, model.state_dim(), model.control_dim())?;
        let (mut f, mut a, mut b) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * m]);
        let (mut dir, mut q, mut r) = (vec![0.0; n], vec![0.0; n], vec![0.0; m]);
        let mut total = 0.0;
        let mut terms = terms;
        for k in 0..big_n {
            let (x, u) = (at.x(k), at.u(k));
            model.step(x, u, k, &mut f)?;
            model.jacobians(x, u, k, &mut a, &mut b)?;
            let lambda = at.costate(k + 1);
            if let Some(adj) = adjoint {
                let w = &adj.costates[(k + 1) * n..(k + 2) * n];
                total += linalg::dot(w, &f);
                dir.fill(0.0);
                linalg::add_matvec(&mut dir, &a, &adj.dx[k * n..(k + 1) * n], n, n);
                linalg::add_matvec(&mut dir, &b, &adj.du[k * m..(k + 1) * m], n, m);
                total += linalg::dot(lambda, &dir);
            }
            if let Some(t) = terms.as_deref_mut() {
                for (c, f) in t.c[k * n..(k + 1) * n].iter_mut().zip(&f) {
                    *c += scale * f;
                }
                q.fill(0.0);
                r.fill(0.0);
                linalg::add_matvec_t(&mut q, &a, lambda, n, n);
                linalg::add_matvec_t(&mut r, &b, lambda, n, m);
                for (t, q) in t.q[k * n..(k + 1) * n].iter_mut().zip(&q) {
                    *t += scale * q;
                }
                for (t, r) in t.r[k * m..(k + 1) * m].iter_mut().zip(&r) {
                    *t += scale * r;
                }
            }
        }
        Ok(total)
    }
}

/// The cube root of ε, the central-difference step relative to a value.
fn step_scale() -> f64 {
    f64::EPSILON.cbrt()
}

impl<F, D> Parameters for FiniteDifferences<F>
where
    F: Fn(&[f64]) -> Result<D, Error>,
    D: Dynamics,
{
    fn blocks(&self) -> Vec<Block> {
        self.blocks.clone()
    }

    fn vjp(&self, at: &Sensitivity, adjoint: &Adjoint, grad: &mut [f64]) -> Result<(), Error> {
        check_len("grad", grad, self.params.len())?;
        let mut p = self.params.clone();
        for j in 0..p.len() {
            let h = step_scale() * self.scales[j];
            p[j] = self.params[j] + h;
            let plus = self.contract(&p, at, Some(adjoint), 0.0, None)?;
            p[j] = self.params[j] - h;
            let minus = self.contract(&p, at, Some(adjoint), 0.0, None)?;
            p[j] = self.params[j];
            grad[j] += (plus - minus) / (2.0 * h);
        }
        Ok(())
    }

    fn jvp(&self, at: &Sensitivity, dp: &[f64], terms: &mut TangentTerms) -> Result<(), Error> {
        check_vector("dp", &self.blocks, dp)?;
        // the step along dp moves no parameter by more than the VJP's step
        // for it, ε^(1/3) times its scale: a tangent of a small parameter
        // is not differenced at the scale of the largest
        let norm = dp
            .iter()
            .zip(&self.scales)
            .fold(0.0f64, |s, (d, scale)| s.max(d.abs() / scale));
        if norm == 0.0 {
            return Ok(());
        }
        let h = step_scale() / norm;
        let shifted = |s: f64| -> Vec<f64> {
            self.params
                .iter()
                .zip(dp)
                .map(|(p, d)| p + s * h * d)
                .collect()
        };
        self.contract(&shifted(1.0), at, None, 0.5 / h, Some(terms))?;
        self.contract(&shifted(-1.0), at, None, -0.5 / h, Some(terms))?;
        Ok(())
    }
}
