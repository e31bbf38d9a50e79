//! What a problem answers at given controls — its rollout and the gradient
//! of its cost — computed by the solver's own stages (so it sits above them,
//! while `problem/` holds only what a user writes).

use crate::counted::Counted;
use crate::error::{check_finite, check_len, Error};
use crate::problem::{Cost, Dynamics, Problem, Rollout};
use crate::stages::forward_pass::rollout;
use crate::stages::linearize::{adjoint, linearize};
use crate::workspace::Workspace;

impl<D: Dynamics, C: Cost> Problem<D, C> {
    /// Simulates the controls `us` (`N · m`, flat) open loop from `x0` and
    /// returns the states and the total cost. A rollout that turns non-finite
    /// (or leaves the model's domain) stops there, with an infinite cost.
    pub fn rollout(&self, us: &[f64]) -> Result<Rollout, Error> {
        let (n, m) = (self.state_dim(), self.control_dim());
        let floats = self
            .horizon
            .checked_add(1)
            .and_then(|h| crate::memory::mul_add(h, n, 0));
        crate::memory::check(floats, self.horizon, n, m)?;
        check_len("u", us, self.horizon * m)?;
        check_finite("u", us)?;
        let mut states = vec![0.0; (self.horizon + 1) * self.state_dim()];
        let mut controls = us.to_vec();
        let cost = rollout(&Counted::new(self), &mut controls, &mut states)?;
        Ok(Rollout { states, cost })
    }

    /// Gradient of the total cost with respect to every control (`N · m`,
    /// flat), by the adjoint recursion of the Maximum Principle
    /// (`λ_N = φ_x`, `g_k = l_u + B_kᵀ λ_{k+1}`, `λ_k = l_x + A_kᵀ λ_{k+1}`):
    /// what CGD descends along.
    ///
    /// ```
    /// use ilqr_core::{LinearDynamics, Problem, QuadraticCost};
    /// let sys = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1).unwrap();
    /// let cost = QuadraticCost::diagonal(&[0.0], &[1.0], &[1.0], &[0.0], 1.0).unwrap();
    /// let p = Problem::new(sys, cost, vec![1.0], 1).unwrap();
    /// // J(u) = ½u² + ½(1 + u)²  ⇒  J'(0.5) = 0.5 + 1.5
    /// assert!((p.gradient(&[0.5]).unwrap()[0] - 2.0).abs() < 1e-12);
    /// ```
    pub fn gradient(&self, us: &[f64]) -> Result<Vec<f64>, Error> {
        self.check_controls(us)?;
        let mut ws = Workspace::new(self.state_dim(), self.control_dim(), self.horizon, None, 0)?;
        let traj = &mut ws.traj;
        traj.us.copy_from_slice(us);
        let counted = Counted::new(self);
        let cost = rollout(&counted, &mut traj.us, &mut traj.xs)?;
        if !cost.is_finite() {
            return Err(Error::Invalid {
                what: "u",
                reason: "the rollout of these controls is not finite".into(),
            });
        }
        linearize(&counted, ws.dims, &ws.traj, &mut ws.lin)?;
        adjoint(ws.dims, &ws.lin, &mut ws.adjoint, |_, _| {});
        Ok(ws.adjoint.grad)
    }
}
