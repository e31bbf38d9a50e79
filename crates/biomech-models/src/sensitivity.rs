//! Sensitivities with respect to a model's parameter table: the fields of
//! [`PendulumParams::FIELDS`](crate::PendulumParams::FIELDS),
//! [`ArmParams::FIELDS`](crate::ArmParams::FIELDS),
//! [`MuscleParams::FIELDS`](crate::MuscleParams::FIELDS), … as the
//! parameters of [`ilqr_core::sensitivity`], their partial derivatives by
//! central differences of the dynamics rebuilt from perturbed tables
//! ([`FiniteDifferences`]).

use ilqr_core::sensitivity::{Block, FiniteDifferences};
use ilqr_core::{Dynamics, Error, ModelError};

use crate::params::Param;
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
