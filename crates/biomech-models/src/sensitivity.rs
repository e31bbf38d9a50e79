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
