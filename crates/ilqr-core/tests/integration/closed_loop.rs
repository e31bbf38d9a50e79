//! Models that roll out a line-search trial's whole closed loop in one call
//! ([`Dynamics::closed_loop_rollout`], what `ilqr.jax` gives): the solve is
//! the one of stepping knot by knot, the solver uses the rollout, a
//! non-finite rollout is a rejected trial, and a receding horizon passes
//! its time to it.

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::common::{rel_err, Pendulum};
use ilqr_core::{
    Bounds, ClosedLoop, Cost, Dynamics, Euler, Hessians, Method, ModelResult, Mpc, MpcOptions,
    Options, Problem, QuadraticCost, Solver, Status,
};

/// `inner` with a closed-loop rollout written independently of the
/// solver's forward pass: `u = clamp(ū + α k + K (x − x̄))` with `f64::clamp`
/// (without it if `unclamped`), stepped through `inner`; `nan_rollouts`
/// rollouts first return NaN states.
struct RollsOut<D> {
    inner: D,
    rollouts: AtomicUsize,
    nan_rollouts: usize,
    unclamped: bool,
}

impl<D> RollsOut<D> {
    fn new(inner: D, nan_rollouts: usize) -> Self {
        Self {
            inner,
            rollouts: AtomicUsize::new(0),
            nan_rollouts,
            unclamped: false,
        }
    }
}

impl<D: Dynamics> Dynamics for RollsOut<D> {
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.inner.control_dim()
    }
    fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        self.inner.step(x, u, k, x_next)
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        self.inner.jacobians(x, u, k, a, b)
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        self.inner.second_derivatives(x, u, k, w, out)
    }
    fn closed_loop_rollout(
        &self,
        law: &ClosedLoop<'_>,
        xs: &mut [f64],
        us: &mut [f64],
    ) -> ModelResult<bool> {
        let (n, m) = (self.state_dim(), self.control_dim());
        let calls = self.rollouts.fetch_add(1, Ordering::Relaxed);
        xs[..n].copy_from_slice(law.x0);
        for k in 0..law.us.len() / m {
            let (head, tail) = xs.split_at_mut((k + 1) * n);
            let x = &head[k * n..];
            for i in 0..m {
                let feedback: f64 = (0..n)
                    .map(|j| law.gains[(k * m + i) * n + j] * (x[j] - law.xs[k * n + j]))
                    .sum();
                let mut v = law.us[k * m + i] + law.alpha * law.feedforward[k * m + i] + feedback;
                if let Some((lo, hi)) = law.bounds.filter(|_| !self.unclamped) {
                    v = v.clamp(lo[i], hi[i]);
                }
                us[k * m + i] = v;
            }
            self.inner
                .step(x, &us[k * m..(k + 1) * m], law.first + k, &mut tail[..n])?;
        }
        if calls < self.nan_rollouts {
            xs[law.us.len() / m * n] = f64::NAN;
        }
        Ok(true)
    }
}

fn swing<D: Dynamics>(dynamics: D, bounded: bool) -> Problem<D, QuadraticCost> {
    let cost =
        QuadraticCost::diagonal(&[0.0, 0.0], &[1e-2], &[100.0, 10.0], &[0.0, 0.0], 0.01).unwrap();
    // from 1 rad, at rest, to upright at rest
    let p = Problem::new(dynamics, cost, vec![1.0, 0.0], 200).unwrap();
    if bounded {
        p.with_bounds(Bounds::new(vec![-4.0], vec![4.0]).unwrap())
            .unwrap()
    } else {
        p
    }
}

fn pendulum() -> Euler<Pendulum> {
    Euler::new(Pendulum, 0.01).unwrap()
}

#[test]
fn a_rolled_out_closed_loop_gives_the_stepped_solve() {
    for method in [Method::Ilqr, Method::Ddp, Method::Ilqg] {
        for bounded in [false, true] {
            let opts = Options {
                method,
                ..Options::default()
            };
            let stepped = Solver::new(swing(pendulum(), bounded))
                .unwrap()
                .solve(None, &opts)
                .unwrap();
            let model = RollsOut::new(pendulum(), 0);
            let mut solver = Solver::new(swing(model, bounded)).unwrap();
            let rolled = solver.solve(None, &opts).unwrap();
            let what = format!("{method}, bounded {bounded}");
            assert!(
                stepped.status.is_converged(),
                "{what}: {}",
                stepped.message()
            );
            assert_eq!(rolled.status, stepped.status, "{what}");
            assert_eq!(rolled.iterations, stepped.iterations, "{what}");
            // the rollout rounds as the forward pass does (its sums in the
            // same order), but its clamp is f64's, without the solver's snap
            // onto a bound within 4 ε (2e-11 measured with DDP)
            let tol = if bounded { 1e-10 } else { 1e-12 };
            let err = rel_err(&rolled.controls, &stepped.controls);
            assert!(err < tol, "{what}: {err:e}");
            assert!(
                (rolled.cost - stepped.cost).abs() <= 1e-10 * stepped.cost,
                "{what}"
            );
            // every line-search trial was one rollout
            let rollouts = solver.problem().dynamics.rollouts.load(Ordering::Relaxed);
            assert!(rollouts >= rolled.iterations, "{what}: {rollouts} rollouts");
            if bounded {
                assert!(rolled.controls.iter().all(|u| u.abs() <= 4.0), "{what}");
            }
        }
    }
}

#[test]
fn a_non_finite_rollout_is_a_rejected_trial() {
    // the first three trials come back with a NaN final state: rejected,
    // the line search goes on to smaller steps, the solve still converges
    let stepped = Solver::new(swing(pendulum(), false))
        .unwrap()
        .solve(None, &Options::default())
        .unwrap();
    let mut solver = Solver::new(swing(RollsOut::new(pendulum(), 3), false)).unwrap();
    let sol = solver.solve(None, &Options::default()).unwrap();
    assert!(sol.status.is_converged(), "{}", sol.message());
    assert_ne!(sol.status, Status::NonFinite);
    assert!((sol.cost - stepped.cost).abs() <= 1e-9 * stepped.cost);
    assert!(sol.cost_history.windows(2).all(|w| w[1] <= w[0]));
}

/// A pendulum pushed by a torque that changes with the step: a rollout
/// that ignored the receding horizon's time would plan for the wrong push.
struct Pushed;

impl Dynamics for Pushed {
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        let push = 0.5 * (0.1 * k as f64).sin();
        x_next[0] = x[0] + 0.01 * x[1];
        x_next[1] = x[1] + 0.01 * (9.8 * x[0].sin() - 0.01 * x[1] + u[0] + push);
        Ok(())
    }
}

#[test]
fn a_receding_horizon_passes_its_time_to_the_rollout() {
    // unbounded: the controls stay off a bound (at ±4 both would be the bound)
    let options = MpcOptions::default();
    let mut stepped = Mpc::new(swing(Pushed, false), options.clone()).unwrap();
    let mut rolled = Mpc::new(swing(RollsOut::new(Pushed, 0), false), options).unwrap();
    let mut x = vec![1.0, 0.0];
    for t in 0..5 {
        let u = stepped.step(&x, t).unwrap().to_vec();
        let v = rolled.step(&x, t).unwrap().to_vec();
        assert!(rel_err(&u, &v) < 1e-10, "t = {t}: {u:?} vs {v:?}");
        let mut next = vec![0.0; 2];
        Pushed.step(&x, &u, t, &mut next).unwrap();
        x = next;
    }
}

/// A cost that sums a whole trajectory in one call
/// ([`Cost::trajectory_cost`]), counting its calls.
struct Totals {
    inner: QuadraticCost,
    totals: AtomicUsize,
}

impl Cost for Totals {
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        self.inner.running(x, u, k)
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        self.inner.terminal(x)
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
        self.inner.running_derivatives(x, u, k, lx, lu, hess)
    }
    fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
        self.inner.terminal_derivatives(x, vx, vxx)
    }
    fn trajectory_cost(&self, first: usize, xs: &[f64], us: &[f64]) -> ModelResult<Option<f64>> {
        self.totals.fetch_add(1, Ordering::Relaxed);
        let mut total = 0.0;
        for k in 0..us.len() {
            total += self
                .inner
                .running(&xs[2 * k..2 * k + 2], &us[k..k + 1], first + k)?;
        }
        Ok(Some(total + self.inner.terminal(&xs[xs.len() - 2..])?))
    }
}

#[test]
fn a_rolled_out_trial_takes_its_cost_in_one_call() {
    let stepped = Solver::new(swing(pendulum(), true))
        .unwrap()
        .solve(None, &Options::default())
        .unwrap();
    let p = swing(RollsOut::new(pendulum(), 0), true);
    let cost = Totals {
        inner: p.cost.clone(),
        totals: AtomicUsize::new(0),
    };
    let p = Problem::new(p.dynamics, cost, p.x0.clone(), p.horizon)
        .unwrap()
        .with_bounds(Bounds::new(vec![-4.0], vec![4.0]).unwrap())
        .unwrap();
    let mut solver = Solver::new(p).unwrap();
    let sol = solver.solve(None, &Options::default()).unwrap();
    assert_eq!(sol.iterations, stepped.iterations);
    assert!((sol.cost - stepped.cost).abs() <= 1e-12 * stepped.cost);
    let problem = solver.problem();
    let (rollouts, totals) = (
        problem.dynamics.rollouts.load(Ordering::Relaxed),
        problem.cost.totals.load(Ordering::Relaxed),
    );
    assert!(
        totals > 0 && totals == rollouts,
        "{totals} totals, {rollouts} rollouts"
    );
}

#[test]
fn a_rollout_that_ignores_the_bounds_is_an_error() {
    // the swing with controls in [-4, 4] needs more at first: a rollout
    // that does not clamp would return controls outside the bounds
    let model = RollsOut {
        unclamped: true,
        ..RollsOut::new(pendulum(), 0)
    };
    let mut solver = Solver::new(swing(model, true)).unwrap();
    let err = solver.solve(None, &Options::default()).unwrap_err();
    let message = err.to_string();
    assert!(message.contains("outside its bounds"), "{message}");
}
