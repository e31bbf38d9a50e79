//! Sensitivities with respect to the models' parameters, as the parameters
//! of [`ilqr_core::sensitivity`]:
//! - a parameter table — the fields of
//!   [`PendulumParams::FIELDS`](crate::PendulumParams::FIELDS),
//!   [`ArmParams::FIELDS`](crate::ArmParams::FIELDS),
//!   [`MuscleParams::FIELDS`](crate::MuscleParams::FIELDS), … — by central
//!   differences of the dynamics rebuilt from perturbed tables
//!   ([`table_parameters`], [`muscle_arm_parameters`]);
//! - a chain model from data ([`Model`], a model file's) by central
//!   differences of the model rebuilt from perturbed values, its blocks
//!   named as the model file names its fields ([`chain_parameters`]);
//! - the hand-position cost of a reach ([`HandCost`]), exact (its
//!   [`Parameters`] implementation).

// Index loops mirror the sums over segments, muscles and joints they implement.
#![allow(clippy::needless_range_loop)]

use ilqr_core::sensitivity::{
    Adjoint, Block, FiniteDifferences, Parameters, Sensitivity, TangentTerms,
};
use ilqr_core::{Dynamics, Error, ModelError};

use crate::chain::{ChainParams, PlanarChain};
use crate::model_file::Model;
use crate::muscle::MomentArm;
use crate::muscle_chain::{Arm, Curves, MuscleChain, MuscleChainParams};
use crate::params::Param;
use crate::reach::HandCost;
use crate::{ArmParams, MuscleParams, TensionParams};

/// The parameters `fields` of the table `params`, of the dynamics that
/// `build` makes from a table: one [`Block`] per field (its name and
/// shape), the values read from `params`; a perturbed vector is written
/// into a copy of `params` and built. `build(params)` must be the
/// problem's dynamics.
///
/// ```
/// use biomech_models::sensitivity::table_parameters;
/// use biomech_models::{Integrator, Pendulum, PendulumParams, PendulumSwingUp};
/// use ilqr_core::sensitivity::{Parameters, Sensitivity};
/// use ilqr_core::{solve, ModelError, Options};
/// let setup = PendulumSwingUp { x0: [1.0, 0.0], horizon: 50, r: 1e-2, ..Default::default() };
/// let problem = setup.problem()?;
/// let solution = solve(&problem, None, &Options::default())?;
/// let sens = Sensitivity::new(&problem, &solution)?;
/// let params = table_parameters(&PendulumParams::FIELDS, &setup.params, |p| {
///     let model = Pendulum::new(*p).map_err(ModelError::from)?;
///     Integrator::Euler.discretize(model, setup.dt, 1)
/// })?;
/// let names: Vec<_> = params.blocks().into_iter().map(|b| b.name).collect();
/// assert_eq!(names, ["mass", "length", "gravity", "friction"]);
/// // the gradient of the optimal cost with respect to each of them
/// let grad = sens.gradient(&params, &sens.vjp(None, None, 1.0)?)?;
/// assert_eq!(grad.len(), 4);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
// the builder's type is an opaque closure: no alias can name it on stable Rust
#[allow(clippy::type_complexity)]
pub fn table_parameters<P, D, B>(
    fields: &[Param<P>],
    params: &P,
    build: B,
) -> Result<FiniteDifferences<impl Fn(&[f64]) -> Result<D, Error>>, Error>
where
    P: Clone,
    D: Dynamics,
    B: Fn(&P) -> Result<D, Error>,
{
    let blocks = fields
        .iter()
        .map(|f| Block::new(f.name(), f.shape()))
        .collect();
    let values = fields.iter().flat_map(|f| f.get(params)).collect();
    let fields = fields.to_vec();
    let base = params.clone();
    FiniteDifferences::new(blocks, values, move |p: &[f64]| {
        let mut table = base.clone();
        let mut at = 0;
        for f in &fields {
            let size = f.size();
            f.set(&mut table, &p[at..at + size])
                .map_err(ModelError::from)?;
            at += size;
        }
        build(&table)
    })
}

/// The muscle arm's parameters: the fields of [`ArmParams::FIELDS`],
/// [`MuscleParams::FIELDS`] and [`TensionParams::FIELDS`] (the names a
/// `MuscleArm` takes, e.g. `mass`, `moment_arms`, `t_act`, `vmax`), as
/// [`table_parameters`] makes those of one table, of the dynamics `build`
/// makes from the arm's and the muscles' tables.
///
/// ```
/// use biomech_models::sensitivity::muscle_arm_parameters;
/// use biomech_models::{ArmParams, Integrator, MuscleArm, MuscleParams};
/// use ilqr_core::sensitivity::Parameters;
/// use ilqr_core::ModelError;
/// let params = muscle_arm_parameters(&ArmParams::default(), &MuscleParams::default(), |a, m| {
///     let model = MuscleArm::new(*a, *m).map_err(ModelError::from)?;
///     Integrator::Euler.discretize(model, 0.01, 2)
/// })?;
/// let names: Vec<_> = params.blocks().into_iter().map(|b| b.name).collect();
/// assert!(names.iter().any(|n| n == "moment_arms") && names.iter().any(|n| n == "vmax"));
/// # Ok::<(), ilqr_core::Error>(())
/// ```
// the builder's type is an opaque closure: no alias can name it on stable Rust
#[allow(clippy::type_complexity)]
pub fn muscle_arm_parameters<D, B>(
    arm: &ArmParams,
    muscles: &MuscleParams,
    build: B,
) -> Result<FiniteDifferences<impl Fn(&[f64]) -> Result<D, Error>>, Error>
where
    D: Dynamics,
    B: Fn(&ArmParams, &MuscleParams) -> Result<D, Error>,
{
    let mut blocks = Vec::new();
    let mut values = Vec::new();
    for f in &ArmParams::FIELDS {
        blocks.push(Block::new(f.name(), f.shape()));
        values.extend(f.get(arm));
    }
    for f in &MuscleParams::FIELDS {
        blocks.push(Block::new(f.name(), f.shape()));
        values.extend(f.get(muscles));
    }
    for f in &TensionParams::FIELDS {
        blocks.push(Block::new(f.name(), f.shape()));
        values.extend(f.get(&muscles.tension));
    }
    let (arm, muscles) = (*arm, *muscles);
    FiniteDifferences::new(blocks, values, move |p: &[f64]| {
        let (mut a, mut m) = (arm, muscles);
        let mut at = 0;
        let mut take = |size: usize| {
            at += size;
            &p[at - size..at]
        };
        for f in &ArmParams::FIELDS {
            f.set(&mut a, take(f.size())).map_err(ModelError::from)?;
        }
        for f in &MuscleParams::FIELDS {
            f.set(&mut m, take(f.size())).map_err(ModelError::from)?;
        }
        for f in &TensionParams::FIELDS {
            f.set(&mut m.tension, take(f.size()))
                .map_err(ModelError::from)?;
        }
        build(&a, &m)
    })
}

/// The number of a [`HandCost`]'s parameters before its lengths: `target`
/// (2), `hand_weight`, `terminal_velocity_weight` and `r`.
const HAND_SCALARS: usize = 5;
/// The index of `r` among a [`HandCost`]'s parameters.
const HAND_R: usize = 4;

/// The parameters of a [`HandCost`], exact: the blocks `target` (2, the
/// hand target p*), `hand_weight` (w_h), `terminal_velocity_weight` (w_v),
/// `r` (the control weight) and `lengths` (k, the segment lengths through
/// which the cost reads the hand position `p(θ)`).
///
/// The lengths are the cost's own copy: a reach's dynamics read the same
/// segments' lengths (the block `length` of [`chain_parameters`]), so a
/// segment's physical length moves both, and its total derivative is the
/// sum of the two gradients, `dynamics.length + cost.lengths`.
///
/// ```
/// use biomech_models::reach::{ChainReach, Target};
/// use ilqr_core::sensitivity::{Parameters, Sensitivity};
/// use ilqr_core::{solve, Cost, Method, Options};
/// let arm = biomech_models::ModelFile::from_json(r#"{
///   "segments": [{"mass": 1.9, "length": 0.3, "com": 0.16, "inertia": 0.06},
///                {"mass": 1.1, "length": 0.33, "com": 0.16, "inertia": 0.045}],
///   "joint_range": [[-1.0, 3.0], [0.0, 3.0]]}"#)?.build()?;
/// let setup = ChainReach::new(arm, vec![0.3, 1.2], Target::Hand([0.1, 0.45]));
/// let problem = setup.problem()?;
/// let options = Options { method: Method::Ddp, ..Options::default() };
/// let solution = solve(&problem, None, &options)?;
/// let sens = Sensitivity::new(&problem, &solution)?;
/// let names: Vec<_> = problem.cost.blocks().into_iter().map(|b| b.name).collect();
/// assert_eq!(names, ["target", "hand_weight", "terminal_velocity_weight", "r", "lengths"]);
/// // dJ*/dp* = −w_h (p(θ(T)) − p*), the envelope theorem; a tangent agrees
/// let grad = sens.gradient(&problem.cost, &sens.vjp(None, None, 1.0)?)?;
/// let phi = problem.cost.terminal(solution.final_state())?; // ½ w_h |e|², w_v = 0
/// assert!((grad[0].hypot(grad[1]) - (2.0 * 100.0 * phi).sqrt()).abs() < 1e-10);
/// let mut terms = sens.tangent_terms();
/// problem.cost.jvp(&sens, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], &mut terms)?;
/// assert!((sens.jvp(&terms)?.cost - grad[0]).abs() < 1e-10);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
impl Parameters for HandCost {
    fn blocks(&self) -> Vec<Block> {
        vec![
            Block::new("target", &[2]),
            Block::new("hand_weight", &[]),
            Block::new("terminal_velocity_weight", &[]),
            Block::new("r", &[]),
            Block::new("lengths", &[self.lengths().len()]),
        ]
    }

    fn vjp(&self, at: &Sensitivity, adjoint: &Adjoint, grad: &mut [f64]) -> Result<(), Error> {
        let (n, m, big_n) = (at.state_dim(), at.control_dim(), at.horizon());
        check_hand_dims(self, at)?;
        let count = HAND_SCALARS + self.lengths().len();
        check_len("grad", grad.len(), count)?;
        check_len("adjoint.dx", adjoint.dx.len(), (big_n + 1) * n)?;
        check_len("adjoint.du", adjoint.du.len(), big_n * m)?;
        let (dt, cost_bar) = (self.dt(), adjoint.cost_bar);
        // the running cost dt ½ r |u|²: ∂_r ∇_u l_k = dt u_k, ∂_r l_k = dt ½ |u_k|²
        for k in 0..big_n {
            let u = at.u(k);
            let au = &adjoint.du[k * m..(k + 1) * m];
            grad[HAND_R] += dt * (dot(au, u) + 0.5 * cost_bar * dot(u, u));
        }
        let (d_grad, d_value) = hand_terminal_partials(self, at.x(big_n));
        let a_n = &adjoint.dx[big_n * n..];
        for j in 0..count {
            grad[j] += dot(&d_grad[j * n..(j + 1) * n], a_n) + cost_bar * d_value[j];
        }
        Ok(())
    }

    fn jvp(&self, at: &Sensitivity, dp: &[f64], terms: &mut TangentTerms) -> Result<(), Error> {
        let (n, m, big_n) = (at.state_dim(), at.control_dim(), at.horizon());
        check_hand_dims(self, at)?;
        let count = HAND_SCALARS + self.lengths().len();
        check_len("dp", dp.len(), count)?;
        if let Some(index) = dp.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: "dp",
                index,
                value: dp[index],
            });
        }
        check_len("terms.q", terms.q.len(), (big_n + 1) * n)?;
        check_len("terms.r", terms.r.len(), big_n * m)?;
        let dt = self.dt();
        let dr = dp[HAND_R];
        if dr != 0.0 {
            for k in 0..big_n {
                let u = at.u(k);
                for (r, u) in terms.r[k * m..(k + 1) * m].iter_mut().zip(u) {
                    *r += dt * u * dr;
                }
                terms.cost += 0.5 * dt * dot(u, u) * dr;
            }
        }
        let (d_grad, d_value) = hand_terminal_partials(self, at.x(big_n));
        let q_n = &mut terms.q[big_n * n..];
        for j in 0..count {
            if dp[j] == 0.0 {
                continue;
            }
            for (q, d) in q_n.iter_mut().zip(&d_grad[j * n..(j + 1) * n]) {
                *q += d * dp[j];
            }
            terms.cost += d_value[j] * dp[j];
        }
        Ok(())
    }
}

/// The partial derivatives of a [`HandCost`]'s terminal cost
/// `φ = ½ w_h |p(θ) − p*|² + ½ w_v |θ̇|²` at `x` with respect to its
/// parameters (in the order of its blocks): `∂φ_x/∂p_j` (row j of the
/// first, P × n) and `∂φ/∂p_j` (the second, P). With `e = p(θ) − p*`,
/// `J_a = ∂p/∂θ_a = Σ_{q ≥ a} l_q s_q`, `c_q = (cos φ_q, sin φ_q)`,
/// `s_q = (−sin φ_q, cos φ_q)`: `φ_{θ_a} = w_h J_a·e`, `φ_{θ̇_j} = w_v θ̇_j`,
/// and `∂p/∂l_q = c_q`, `∂J_a/∂l_q = s_q` for `q ≥ a`.
fn hand_terminal_partials(cost: &HandCost, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (k, n) = (cost.lengths().len(), cost.state_dim());
    let count = HAND_SCALARS + k;
    let (hand, jac, phi) = cost.hand_jacobian(&x[..k]);
    let target = cost.target();
    let e = [hand[0] - target[0], hand[1] - target[1]];
    let w_h = cost.hand_weight();
    let mut d_grad = vec![0.0; count * n];
    let mut d_value = vec![0.0; count];
    // the target p*: ∂e/∂p* = −I
    for i in 0..2 {
        for a in 0..k {
            d_grad[i * n + a] = -w_h * jac[a][i];
        }
        d_value[i] = -w_h * e[i];
    }
    // w_h
    for a in 0..k {
        d_grad[2 * n + a] = jac[a][0] * e[0] + jac[a][1] * e[1];
    }
    d_value[2] = 0.5 * (e[0] * e[0] + e[1] * e[1]);
    // w_v
    let v = &x[k..2 * k];
    for j in 0..k {
        d_grad[3 * n + k + j] = v[j];
    }
    d_value[3] = 0.5 * dot(v, v);
    // r enters the running cost only; the lengths
    for q in 0..k {
        let (sin, cos) = phi[q].sin_cos();
        let row = HAND_SCALARS + q;
        let s_e = -sin * e[0] + cos * e[1];
        for a in 0..k {
            let moved = if q >= a { s_e } else { 0.0 };
            d_grad[row * n + a] = w_h * (moved + jac[a][0] * cos + jac[a][1] * sin);
        }
        d_value[row] = w_h * (e[0] * cos + e[1] * sin);
    }
    (d_grad, d_value)
}

/// The parameters of a reach's cost: its [`QuadraticCost`](ilqr_core::QuadraticCost)'s
/// for a joint-angle target (`Q`, `R`, `Qf`, `x_target`), its [`HandCost`]'s
/// for a hand target.
impl Parameters for crate::reach::ReachCost {
    fn blocks(&self) -> Vec<Block> {
        match self {
            Self::Angles(c) => c.blocks(),
            Self::Hand(c) => c.blocks(),
        }
    }
    fn vjp(&self, at: &Sensitivity, adjoint: &Adjoint, grad: &mut [f64]) -> Result<(), Error> {
        match self {
            Self::Angles(c) => c.vjp(at, adjoint, grad),
            Self::Hand(c) => c.vjp(at, adjoint, grad),
        }
    }
    fn jvp(&self, at: &Sensitivity, dp: &[f64], terms: &mut TangentTerms) -> Result<(), Error> {
        match self {
            Self::Angles(c) => c.jvp(at, dp, terms),
            Self::Hand(c) => c.jvp(at, dp, terms),
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// `Ok` if `got == expected`, else a dimension error naming `what`.
fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), Error> {
    if got != expected {
        return Err(Error::Dimension {
            what,
            expected,
            got,
        });
    }
    Ok(())
}

/// Checks that a hand cost is of the sensitivity's states.
fn check_hand_dims(cost: &HandCost, at: &Sensitivity) -> Result<(), Error> {
    if cost.state_dim() != at.state_dim() {
        return Err(Error::Invalid {
            what: "cost",
            reason: format!(
                "the HandCost has n = {}, but the solution n = {}",
                cost.state_dim(),
                at.state_dim()
            ),
        });
    }
    Ok(())
}

/// A segment's fields as a model file names them, read and written.
type SegmentField = (
    &'static str,
    fn(&crate::chain::Segment) -> f64,
    fn(&mut crate::chain::Segment, f64),
);

/// The segments' fields, in the order of [`chain_parameters`]' blocks.
const SEGMENT_FIELDS: [SegmentField; 4] = [
    ("mass", |s| s.mass, |s, v| s.mass = v),
    ("length", |s| s.length, |s, v| s.length = v),
    ("com", |s| s.com, |s, v| s.com = v),
    ("inertia", |s| s.inertia, |s, v| s.inertia = v),
];

/// The longest polynomial moment arm of `params`' muscles (0: none).
fn polynomial_len(params: &MuscleChainParams) -> usize {
    params
        .muscles
        .iter()
        .flat_map(|m| &m.moment_arms)
        .map(|(_, arm)| match arm {
            Arm::Polynomial(p) => p.len(),
            Arm::Cosine(_) => 0,
        })
        .max()
        .unwrap_or(0)
}

/// The blocks and values of a chain model's parameters (see
/// [`chain_parameters`]).
fn chain_blocks(model: &Model) -> (Vec<Block>, Vec<f64>) {
    let chain = match model {
        Model::Torques(c) => c.params(),
        Model::Muscles(m) => &m.params().chain,
    };
    let k = chain.segment_count();
    let mut blocks = Vec::new();
    let mut values = Vec::new();
    for (name, get, _) in SEGMENT_FIELDS {
        blocks.push(Block::new(name, &[k]));
        values.extend(chain.segments.iter().map(get));
    }
    blocks.push(Block::new("viscosity", &[k, k]));
    values.extend_from_slice(&chain.viscosity);
    let Model::Muscles(m) = model else {
        return (blocks, values);
    };
    let p = m.params();
    let big_m = p.muscles.len();
    blocks.push(Block::new("joint_range", &[k, 2]));
    values.extend(chain.joint_range.iter().flat_map(|&(lo, hi)| [lo, hi]));
    blocks.push(Block::new("max_force", &[big_m]));
    values.extend(p.muscles.iter().map(|m| m.max_force));
    blocks.push(Block::new("length_at_min", &[big_m]));
    values.extend(p.muscles.iter().map(|m| m.length_at_min));
    blocks.push(Block::new("length_at_max", &[big_m]));
    values.extend(p.muscles.iter().map(|m| m.length_at_max));
    blocks.push(Block::new("moment_arms", &[big_m, k, 3]));
    for muscle in &p.muscles {
        for j in 0..k {
            match muscle.moment_arms.iter().find(|(joint, _)| *joint == j) {
                Some((_, Arm::Cosine(r))) => values.extend([r.a, r.b, r.c]),
                _ => values.extend([0.0; 3]),
            }
        }
    }
    let degree = polynomial_len(p);
    if degree > 0 {
        blocks.push(Block::new("moment_arms.polynomial", &[big_m, k, degree]));
        for muscle in &p.muscles {
            for j in 0..k {
                let mut coefficients = vec![0.0; degree];
                if let Some((_, Arm::Polynomial(c))) =
                    muscle.moment_arms.iter().find(|(joint, _)| *joint == j)
                {
                    coefficients[..c.len()].copy_from_slice(c);
                }
                values.extend(coefficients);
            }
        }
    }
    blocks.push(Block::new("t_act", &[]));
    values.push(p.t_act);
    blocks.push(Block::new("t_deact", &[]));
    values.push(p.t_deact);
    match &p.curves {
        Curves::Paper(t) => {
            for f in &TensionParams::FIELDS {
                blocks.push(Block::new(format!("tension.{}", f.name()), &[]));
                values.extend(f.get(t));
            }
        }
        Curves::DeGroote { max_velocity, .. } => {
            blocks.push(Block::new("max_velocity", &[]));
            values.push(*max_velocity);
        }
    }
    (blocks, values)
}

/// The values of a parameter vector, block by block.
struct Cursor<'a> {
    p: &'a [f64],
    at: usize,
}

impl<'a> Cursor<'a> {
    /// The next `size` values.
    fn next(&mut self, size: usize) -> Result<&'a [f64], Error> {
        let values = self
            .p
            .get(self.at..self.at + size)
            .ok_or(Error::Dimension {
                what: "params",
                expected: self.at + size,
                got: self.p.len(),
            })?;
        self.at += size;
        Ok(values)
    }
}

/// The chain model `base` with its parameters set to `p`: values of the
/// blocks of [`chain_parameters`], in their order (its
/// [`params`](FiniteDifferences::params) are `base`'s own). The model that
/// differencing builds; an error if `p` has the wrong number of values or
/// makes an invalid model (a non-positive mass, …).
///
/// ```
/// use biomech_models::sensitivity::{chain_model, chain_parameters};
/// use biomech_models::{Integrator, Model, ModelFile};
/// let elbow = ModelFile::from_json(r#"{
///   "segments": [{"mass": 1.0, "length": 0.33, "com": 0.16, "inertia": 0.045}],
///   "joint_range": [[0.0, 2.5]]}"#)?.build()?;
/// let params = chain_parameters(&elbow, |m| Integrator::Euler.discretize(m, 0.01, 1))?;
/// let mut values = params.params().to_vec(); // mass, length, com, inertia, viscosity
/// values[0] = 1.5;
/// let Model::Torques(heavier) = chain_model(&elbow, &values)? else { unreachable!() };
/// assert_eq!(heavier.params().segments[0].mass, 1.5);
/// assert!(chain_model(&elbow, &values[1..]).is_err());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn chain_model(base: &Model, p: &[f64]) -> Result<Model, Error> {
    let expected: usize = chain_blocks(base).0.iter().map(Block::size).sum();
    if p.len() != expected {
        return Err(Error::Dimension {
            what: "params",
            expected,
            got: p.len(),
        });
    }
    let mut take = Cursor { p, at: 0 };
    let write_chain = |chain: &mut ChainParams, take: &mut Cursor<'_>| -> Result<(), Error> {
        let k = chain.segment_count();
        for (_, _, set) in SEGMENT_FIELDS {
            for (s, v) in chain.segments.iter_mut().zip(take.next(k)?) {
                set(s, *v);
            }
        }
        chain.viscosity.copy_from_slice(take.next(k * k)?);
        Ok(())
    };
    match base {
        Model::Torques(c) => {
            let mut chain = c.params().clone();
            write_chain(&mut chain, &mut take)?;
            let model = PlanarChain::new(chain).map_err(ModelError::from)?;
            Ok(Model::Torques(Box::new(model)))
        }
        Model::Muscles(m) => {
            let mut params = m.params().clone();
            let degree = polynomial_len(&params);
            write_chain(&mut params.chain, &mut take)?;
            let k = params.chain.segment_count();
            let big_m = params.muscles.len();
            for (range, v) in params
                .chain
                .joint_range
                .iter_mut()
                .zip(take.next(2 * k)?.chunks(2))
            {
                *range = (v[0], v[1]);
            }
            for (muscle, v) in params.muscles.iter_mut().zip(take.next(big_m)?) {
                muscle.max_force = *v;
            }
            for (muscle, v) in params.muscles.iter_mut().zip(take.next(big_m)?) {
                muscle.length_at_min = *v;
            }
            for (muscle, v) in params.muscles.iter_mut().zip(take.next(big_m)?) {
                muscle.length_at_max = *v;
            }
            let cosine = take.next(big_m * k * 3)?.to_vec();
            let polynomial = take.next(big_m * k * degree)?.to_vec();
            for (i, muscle) in params.muscles.iter_mut().enumerate() {
                let spanned: Vec<usize> = muscle.moment_arms.iter().map(|(j, _)| *j).collect();
                for (j, arm) in &mut muscle.moment_arms {
                    let at = (i * k + *j) * 3;
                    match arm {
                        Arm::Cosine(r) => {
                            *r = MomentArm {
                                a: cosine[at],
                                b: cosine[at + 1],
                                c: cosine[at + 2],
                            }
                        }
                        Arm::Polynomial(c) => {
                            let start = (i * k + *j) * degree;
                            let given = &polynomial[start..start + degree];
                            // the original coefficients, and any higher one made non-zero
                            let len = given
                                .iter()
                                .rposition(|v| *v != 0.0)
                                .map_or(0, |q| q + 1)
                                .max(c.len());
                            *c = given[..len].to_vec();
                        }
                    }
                }
                // a joint the muscle does not span: an arm of zeros, added
                // when it is made non-zero
                for j in (0..k).filter(|j| !spanned.contains(j)) {
                    let r = &cosine[(i * k + j) * 3..(i * k + j + 1) * 3];
                    if r.iter().any(|v| *v != 0.0) {
                        let arm = MomentArm {
                            a: r[0],
                            b: r[1],
                            c: r[2],
                        };
                        muscle.moment_arms.push((j, Arm::Cosine(arm)));
                    }
                }
            }
            params.t_act = take.next(1)?[0];
            params.t_deact = take.next(1)?[0];
            match &mut params.curves {
                Curves::Paper(t) => {
                    for f in &TensionParams::FIELDS {
                        f.set(t, take.next(1)?).map_err(ModelError::from)?;
                    }
                }
                Curves::DeGroote { max_velocity, .. } => *max_velocity = take.next(1)?[0],
            }
            let model = MuscleChain::new(params).map_err(ModelError::from)?;
            Ok(Model::Muscles(Box::new(model)))
        }
    }
}

/// The physical parameters of a chain model from data (a model file's
/// [`Model`]), of the dynamics `build` makes from the model, by central
/// differences of the model rebuilt from perturbed values
/// ([`FiniteDifferences`]), the step of each block's values relative to the
/// block's largest value (the viscosity's as `FiniteDifferences::new`
/// takes it). `build(model)` must be the
/// problem's dynamics (its integrator and time step).
///
/// The blocks are named as the model file names its fields (see
/// [`model_file`](crate::model_file)), k the segments, M the muscles:
/// - every chain: `mass`, `length`, `com`, `inertia` (k each, proximal
///   first) and `viscosity` (k × k, zeros when the file gives none);
/// - with muscles: `joint_range` (k × 2, the ends the length mapping reads),
///   `max_force` (M, N), `length_at_min` and `length_at_max` (M, L0),
///   `moment_arms` (M × k × 3: `a`, `b`, `c` of each muscle's arm at each
///   joint), `moment_arms.polynomial` (M × k × P, when some arm is a
///   polynomial of at most P coefficients), `t_act`, `t_deact`, and the
///   curves' constants: `tension.af`, …, `tension.fp_slope` (the paper's
///   curves) or `max_velocity` (De Groote's).
///
/// The muscles' values are those of the built model: a muscle the file
/// gives by its `pcsa` has `max_force = pcsa · specific_tension` (its
/// gradient with respect to `pcsa` is `specific_tension` times that of
/// `max_force`, and with respect to `specific_tension` the sum of `pcsa`
/// times those of the muscles so given), and one given by its tendon
/// geometry has the normalised lengths that geometry gives. A joint a
/// muscle does not span has the arm `(0, 0, 0)` in `moment_arms` (its
/// gradient that of adding an arm there); an entry of `moment_arms` whose
/// arm is a polynomial, and of `moment_arms.polynomial` whose arm is not,
/// is not read (its gradient is zero). Torque-driven chains do not read
/// their joint ranges, which are then no parameter.
///
/// ```
/// use biomech_models::sensitivity::chain_parameters;
/// use biomech_models::{Integrator, ModelFile};
/// use ilqr_core::sensitivity::Parameters;
/// let arm = ModelFile::from_json(r#"{
///   "segments": [{"mass": 1.9, "length": 0.3, "com": 0.16, "inertia": 0.06},
///                {"mass": 1.1, "length": 0.33, "com": 0.16, "inertia": 0.045}],
///   "joint_range": [[-1.0, 3.0], [0.0, 3.0]]}"#)?.build()?;
/// let params = chain_parameters(&arm, |m| Integrator::Euler.discretize(m, 0.01, 2))?;
/// let names: Vec<_> = params.blocks().into_iter().map(|b| b.name).collect();
/// assert_eq!(names, ["mass", "length", "com", "inertia", "viscosity"]);
/// assert_eq!(params.params()[..2], [1.9, 1.1]);
/// let elbow = ModelFile::from_json(r#"{
///   "segments": [{"mass": 1.0, "length": 0.33, "com": 0.16, "inertia": 0.045}],
///   "joint_range": [[0.0, 2.5]],
///   "muscles": [
///     {"name": "flexor", "moment_arms": [{"joint": 0, "a": 0.02}],
///      "pcsa": 15, "length_at_min": 1.2, "length_at_max": 0.7},
///     {"name": "extensor", "moment_arms": [{"joint": 0, "a": -0.02}],
///      "max_force": 400, "length_at_min": 0.7, "length_at_max": 1.2}]}"#)?.build()?;
/// let params = chain_parameters(&elbow, |m| Integrator::Euler.discretize(m, 0.01, 1))?;
/// let blocks = params.blocks();
/// let arms = blocks.iter().find(|b| b.name == "moment_arms").unwrap();
/// assert_eq!(arms.shape, [2, 1, 3]);
/// assert!(blocks.iter().any(|b| b.name == "tension.vmax"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
// the builder's type is an opaque closure: no alias can name it on stable Rust
#[allow(clippy::type_complexity)]
pub fn chain_parameters<D, B>(
    model: &Model,
    build: B,
) -> Result<FiniteDifferences<impl Fn(&[f64]) -> Result<D, Error>>, Error>
where
    D: Dynamics,
    B: Fn(Model) -> Result<D, Error>,
{
    let (blocks, values) = chain_blocks(model);
    let scales = chain_scales(&blocks, &values);
    let base = model.clone();
    FiniteDifferences::new(blocks, values, move |p: &[f64]| {
        build(chain_model(&base, p)?)
    })?
    .with_scales(scales)
}

/// The differencing scales of a chain's parameters: each block's largest
/// value (1 for a block of zeros), so that the physical values, mostly much
/// smaller than 1 (an inertia of 0.003 kg m², a moment arm of 2 cm), are
/// differenced at their own scale rather than at 1; but the viscosity,
/// which the dynamics read linearly (a larger step has no truncation
/// error and less rounding), at `max(1, |v|)`.
fn chain_scales(blocks: &[Block], values: &[f64]) -> Vec<f64> {
    let mut scales = Vec::with_capacity(values.len());
    let mut at = 0;
    for block in blocks {
        let v = &values[at..at + block.size()];
        if block.name == "viscosity" {
            scales.extend(v.iter().map(|x| x.abs().max(1.0)));
        } else {
            let largest = v.iter().fold(0.0f64, |s, x| s.max(x.abs()));
            let scale = if largest > 0.0 { largest } else { 1.0 };
            scales.extend(std::iter::repeat_n(scale, v.len()));
        }
        at += block.size();
    }
    scales
}
