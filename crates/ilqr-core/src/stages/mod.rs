//! The stages an iteration is made of, each with explicit inputs and
//! outputs among the shared workspace's typed parts:
//!
//! - `linearize`: dynamics Jacobians and cost expansion along the nominal
//!   (eq. 3), and the gradient by the adjoint recursion;
//! - `backward_pass`: the LQ subproblem of the linearisation solved by
//!   [`crate::lq`]'s Riccati recursion (eq. 13–18), with DDP's
//!   second-order terms, the bounds as a box QP and Levenberg–Marquardt
//!   `regularization`;
//! - `noise`: iLQG's linearised noise, its backward-pass terms and its
//!   expected-cost merit;
//! - `forward_pass`: rollouts on the nonlinear system and the line search.
//!
//! Methods (`crate::methods`) compose them. [`IterationStages`] runs
//! ILQR's stages one at a time, for benchmarking and profiling.

pub(crate) mod backward_pass;
pub(crate) mod forward_pass;
pub(crate) mod linearize;
pub(crate) mod noise;
pub(crate) mod regularization;

use crate::counted::Counted;
use crate::error::Error;
use crate::lq::ExpectedReduction;
use crate::options::{Method, Options};
use crate::problem::bounds::clamp_controls;
use crate::problem::{Cost, Dynamics, Problem};
use crate::workspace::Workspace;
use backward_pass::{regularized_backward_pass, Expansion, Regularized};
use forward_pass::SearchParts;
use regularization::Regularization;

/// One ILQR iteration split into its stages, around a fixed nominal
/// trajectory: [`linearize`](Self::linearize) (derivatives along the
/// trajectory, eq. 3), [`backward_pass`](Self::backward_pass) (eq. 13–18)
/// and [`line_search`](Self::line_search) (forward passes on the nonlinear
/// system). The nominal is never replaced, so each stage can be repeated.
///
/// ```
/// use ilqr_core::{stages::IterationStages, LinearDynamics, Options, Problem, QuadraticCost};
/// let sys = LinearDynamics::new(vec![1.0, 0.1, 0.0, 1.0], vec![0.0, 0.1], 2, 1).unwrap();
/// let cost = QuadraticCost::diagonal(&[0.0; 2], &[0.1], &[1.0; 2], &[1.0, 0.0], 0.1).unwrap();
/// let problem = Problem::new(sys, cost, vec![0.0; 2], 50).unwrap();
/// let mut st = IterationStages::new(&problem, &vec![0.0; 50], Options::default()).unwrap();
/// st.linearize().unwrap();
/// let predicted = st.backward_pass().unwrap();
/// let new_cost = st.line_search().unwrap();
/// assert!(predicted > 0.0 && new_cost < st.cost());
/// ```
pub struct IterationStages<'p, D, C> {
    problem: &'p Problem<D, C>,
    ws: Workspace,
    options: Options,
    cost: f64,
    expected: ExpectedReduction,
}

impl<'p, D: Dynamics, C: Cost> IterationStages<'p, D, C> {
    /// Rolls out `u` (`N · m`) as the nominal trajectory.
    pub fn new(problem: &'p Problem<D, C>, u: &[f64], options: Options) -> Result<Self, Error> {
        problem.validate()?;
        problem.check_controls(u)?;
        options.validate()?;
        let mut ws = Workspace::new(
            problem.state_dim(),
            problem.control_dim(),
            problem.horizon,
            problem.bounds.as_ref(),
            0,
        )?;
        let traj = &mut ws.traj;
        traj.us.copy_from_slice(u);
        clamp_controls(&ws.bounds.lower, &ws.bounds.upper, &mut traj.us);
        let cost = forward_pass::rollout(&Counted::new(problem), &mut traj.us, &mut traj.xs)?;
        Ok(Self {
            problem,
            ws,
            options,
            cost,
            expected: ExpectedReduction::default(),
        })
    }

    /// Cost of the nominal trajectory.
    pub fn cost(&self) -> f64 {
        self.cost
    }

    /// Dynamics Jacobians and cost derivatives at every knot.
    pub fn linearize(&mut self) -> Result<(), Error> {
        let ws = &mut self.ws;
        linearize::linearize(&Counted::new(self.problem), ws.dims, &ws.traj, &mut ws.lin)?;
        Ok(())
    }

    /// The backward pass (with regularisation retries; DDP's expansion if
    /// the options' method is [`Method::Ddp`]); returns the predicted
    /// reduction of a full step.
    pub fn backward_pass(&mut self) -> Result<f64, Error> {
        let mut reg = Regularization::from_options(&self.options);
        let expansion = match self.options.method {
            Method::Ddp => Expansion::SecondOrder,
            _ => Expansion::GaussNewton,
        };
        let p = Counted::new(self.problem);
        match regularized_backward_pass(&p, &mut self.ws, &mut reg, expansion, false)? {
            Regularized::Done(e) => {
                self.expected = e;
                Ok(e.reduction(1.0))
            }
            Regularized::Indefinite => Err(Error::Invalid {
                what: "backward_pass",
                reason: "Q_uu could not be regularised to positive definite".into(),
            }),
            Regularized::NonFinite => Err(Error::Invalid {
                what: "backward_pass",
                reason: "the derivatives along the nominal are not finite".into(),
            }),
        }
    }

    /// The forward passes of the line search; returns the cost of the step
    /// it accepts (the nominal's cost if none).
    pub fn line_search(&mut self) -> Result<f64, Error> {
        let p = Counted::new(self.problem);
        let ws = &mut self.ws;
        let parts = SearchParts {
            traj: &mut ws.traj,
            policy: &ws.policy,
            bounds: &ws.bounds,
            dx: &mut ws.dx,
        };
        let search =
            forward_pass::line_search(&p, parts, self.cost, self.expected, &self.options, None)?;
        Ok(search.cost)
    }
}
