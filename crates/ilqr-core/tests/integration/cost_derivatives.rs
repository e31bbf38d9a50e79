#![allow(clippy::needless_range_loop)]
//! The running cost's derivatives at every knot from one call (issue 30,
//! item 5): `Cost::running_derivatives_along` is called once per
//! linearisation with the absolute steps, its default gives bit for bit what
//! the per-knot loop gave, and a cost known by its gradient alone gets its
//! Hessians by differences of the gradient (`hessians_from_gradient`), at
//! every knot from one call (`hessians_from_gradient_along`).

use std::cell::{Cell, RefCell};

use crate::common;

use common::{rel_err, Pendulum, Rng};
use ilqr_core::mpc::{Horizon, Mpc, MpcOptions};
use ilqr_core::{
    hessians_from_gradient, hessians_from_gradient_along, Cost, Euler, Hessians, Method,
    ModelError, ModelResult, Options, Problem, QuadraticCost, Solver,
};

/// A cart-pole-like non-quadratic running cost of two states and one
/// control, time-varying: `l = w_k (1 − cos x₀) + ½ x₁² + ½ r u² + x₀ u / 4`
/// with `w_k = 1 + k / 100`, and its exact gradient and Hessian.
struct Swing;

const R: f64 = 0.1;

fn weight(k: usize) -> f64 {
    1.0 + k as f64 / 100.0
}

impl Swing {
    fn gradient(x: &[f64], u: &[f64], k: usize, gx: &mut [f64], gu: &mut [f64]) {
        gx[0] = weight(k) * x[0].sin() + 0.25 * u[0];
        gx[1] = x[1];
        gu[0] = R * u[0] + 0.25 * x[0];
    }
}

impl Cost for Swing {
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        Ok(weight(k) * (1.0 - x[0].cos())
            + 0.5 * x[1] * x[1]
            + 0.5 * R * u[0] * u[0]
            + 0.25 * x[0] * u[0])
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        Ok(10.0 * (1.0 - x[0].cos()) + x[1] * x[1])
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
        Self::gradient(x, u, k, lx, lu);
        hess.xx
            .copy_from_slice(&[weight(k) * x[0].cos(), 0.0, 0.0, 1.0]);
        hess.ux.copy_from_slice(&[0.25, 0.0]);
        hess.uu[0] = R;
        Ok(())
    }
}

/// [`Swing`] known by its value and gradient only, per knot
/// ([`hessians_from_gradient`]) or at every knot from one call
/// ([`hessians_from_gradient_along`]), counting the gradient calls and
/// rows.
struct SwingGradient {
    along: bool,
    calls: Cell<usize>,
    rows: Cell<usize>,
}

impl SwingGradient {
    fn new(along: bool) -> Self {
        Self {
            along,
            calls: Cell::new(0),
            rows: Cell::new(0),
        }
    }
    fn gradient_rows(
        &self,
        first: usize,
        per: usize,
        xs: &[f64],
        us: &[f64],
        gx: &mut [f64],
        gu: &mut [f64],
    ) -> ModelResult<()> {
        self.calls.set(self.calls.get() + 1);
        self.rows.set(self.rows.get() + us.len());
        for r in 0..us.len() {
            let (x, u) = (&xs[2 * r..2 * r + 2], &us[r..r + 1]);
            Swing::gradient(
                x,
                u,
                first + r / per,
                &mut gx[2 * r..2 * r + 2],
                &mut gu[r..r + 1],
            );
        }
        Ok(())
    }
}

impl Cost for SwingGradient {
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        Swing.running(x, u, k)
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        Swing.terminal(x)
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
        let gradient = |x: &[f64], u: &[f64], gx: &mut [f64], gu: &mut [f64]| {
            self.gradient_rows(k, 1, x, u, gx, gu)
        };
        hessians_from_gradient(x, u, gradient, lx, lu, hess)
    }
    fn running_derivatives_along(
        &self,
        first: usize,
        xs: &[f64],
        us: &[f64],
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        if !self.along {
            for k in 0..us.len() {
                let hess = Hessians {
                    xx: &mut hess.xx[4 * k..4 * k + 4],
                    ux: &mut hess.ux[2 * k..2 * k + 2],
                    uu: &mut hess.uu[k..k + 1],
                };
                let (x, u) = (&xs[2 * k..2 * k + 2], &us[k..k + 1]);
                let (gx, gu) = (&mut lx[2 * k..2 * k + 2], &mut lu[k..k + 1]);
                self.running_derivatives(x, u, first + k, gx, gu, hess)?;
            }
            return Ok(());
        }
        let rows =
            |f: usize, per: usize, xs: &[f64], us: &[f64], gx: &mut [f64], gu: &mut [f64]| {
                self.gradient_rows(f, per, xs, us, gx, gu)
            };
        hessians_from_gradient_along(first, xs, us, rows, lx, lu, hess)
    }
}

/// A cost that overrides nothing but counts the batched calls and records
/// their first knots, delegating to the default.
struct CountAlong<C> {
    inner: C,
    firsts: RefCell<Vec<usize>>,
    knots: Cell<usize>,
}

impl<C> CountAlong<C> {
    fn new(inner: C) -> Self {
        Self {
            inner,
            firsts: RefCell::new(Vec::new()),
            knots: Cell::new(0),
        }
    }
}

impl<C: Cost> Cost for CountAlong<C> {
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
    fn running_derivatives_along(
        &self,
        first: usize,
        xs: &[f64],
        us: &[f64],
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        self.firsts.borrow_mut().push(first);
        self.knots.set(self.knots.get() + us.len());
        self.inner
            .running_derivatives_along(first, xs, us, lx, lu, hess)
    }
    fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
        self.inner.terminal_derivatives(x, vx, vxx)
    }
    fn steps(&self) -> Option<usize> {
        self.inner.steps()
    }
}

const DT: f64 = 0.02;
const HORIZON: usize = 60;

fn swing_problem<C: Cost>(cost: C) -> Problem<Euler<Pendulum>, C> {
    Problem::new(
        Euler::new(Pendulum, DT).unwrap(),
        cost,
        vec![0.4, 0.0],
        HORIZON,
    )
    .unwrap()
}

fn solve<C: Cost>(cost: C, method: Method) -> ilqr_core::Solution {
    let options = Options {
        method,
        max_iter: 100,
        ..Options::default()
    };
    Solver::new(swing_problem(cost))
        .unwrap()
        .solve(None, &options)
        .unwrap()
}

/// The linearisation asks for the running cost's derivatives once per
/// iteration, for all N knots from knot 0; for a cost that keeps the
/// default it gives the per-knot loop's numbers: the solve equals, bit for
/// bit, the one whose cost is the same but not wrapped.
#[test]
fn the_linearisation_makes_one_call_for_all_knots_with_the_same_numbers() {
    for method in [
        Method::Ilqr,
        Method::Ddp,
        Method::Ilqg,
        Method::Cgd,
        Method::IlqrPaper,
    ] {
        let plain = solve(Swing, method);
        let counted = CountAlong::new(Swing);
        let sol = solve(&counted, method);
        assert_eq!(sol.controls, plain.controls, "{method}");
        assert_eq!(sol.cost.to_bits(), plain.cost.to_bits(), "{method}");
        assert_eq!(sol.evaluations, plain.evaluations, "{method}");
        let firsts = counted.firsts.borrow();
        assert!(
            !firsts.is_empty() && firsts.iter().all(|&f| f == 0),
            "{method}"
        );
        assert_eq!(counted.knots.get(), firsts.len() * HORIZON, "{method}");
        // one evaluation per knot, as before (the terminal cost's too)
        assert_eq!(
            sol.evaluations.cost_derivatives,
            firsts.len() * (HORIZON + 1),
            "{method}"
        );
    }
    // a finite-difference cost (the default of everything) likewise
    let quad = || QuadraticCost::diagonal(&[1.0, 0.1], &[0.1], &[10.0, 1.0], &[0.0; 2], DT);
    let plain = solve(quad().unwrap(), Method::Ilqr);
    let counted = solve(CountAlong::new(quad().unwrap()), Method::Ilqr);
    assert_eq!(counted.controls, plain.controls);
}

/// In a receding-horizon controller the batched call starts at the
/// window's absolute step, as `running_derivatives` is called at it.
#[test]
fn a_receding_window_asks_from_its_absolute_step() {
    let cost = CountAlong::new(Swing);
    let problem = swing_problem(&cost);
    let options = MpcOptions {
        horizon: Horizon::Receding,
        ..Default::default()
    };
    let mut mpc = Mpc::new(&problem, options).unwrap();
    let mut x = problem.x0.clone();
    for t in 0..5 {
        cost.firsts.borrow_mut().clear();
        let u = mpc.step(&x, t).unwrap()[0];
        assert!(!cost.firsts.borrow().is_empty());
        assert!(cost.firsts.borrow().iter().all(|&f| f == t), "step {t}");
        x[1] += DT * u;
    }
}

fn derivatives_at(
    cost: &impl Cost,
    first: usize,
    xs: &[f64],
    us: &[f64],
    along: bool,
) -> [Vec<f64>; 5] {
    let knots = us.len();
    let (mut lx, mut lu) = (vec![0.0; 2 * knots], vec![0.0; knots]);
    let (mut xx, mut ux, mut uu) = (vec![0.0; 4 * knots], vec![0.0; 2 * knots], vec![0.0; knots]);
    if along {
        let hess = Hessians {
            xx: &mut xx,
            ux: &mut ux,
            uu: &mut uu,
        };
        cost.running_derivatives_along(first, xs, us, &mut lx, &mut lu, hess)
            .unwrap();
    } else {
        for k in 0..knots {
            let hess = Hessians {
                xx: &mut xx[4 * k..4 * k + 4],
                ux: &mut ux[2 * k..2 * k + 2],
                uu: &mut uu[k..k + 1],
            };
            let (gx, gu) = (&mut lx[2 * k..2 * k + 2], &mut lu[k..k + 1]);
            cost.running_derivatives(
                &xs[2 * k..2 * k + 2],
                &us[k..k + 1],
                first + k,
                gx,
                gu,
                hess,
            )
            .unwrap();
        }
    }
    [lx, lu, xx, ux, uu]
}

/// The Hessians from differences of an exact gradient match the exact
/// ones to ~1e-9 (against ~1e-6 for differences of the value), and the
/// batched form gives the per-knot numbers bit for bit from one call of
/// 1 + 2 (n + m) rows per knot.
#[test]
fn hessians_from_the_gradient_match_the_exact_ones_and_batch_bit_for_bit() {
    let mut rng = Rng::new(5);
    let knots = 40;
    let xs = rng.vec(2 * knots, -3.0, 3.0);
    let us = rng.vec(knots, -2.0, 2.0);
    let exact = derivatives_at(&Swing, 7, &xs, &us, false);
    let per_knot = SwingGradient::new(false);
    let by_knot = derivatives_at(&per_knot, 7, &xs, &us, false);
    assert_eq!(per_knot.calls.get(), knots * 7);
    let batched = SwingGradient::new(true);
    let along = derivatives_at(&batched, 7, &xs, &us, true);
    assert_eq!((batched.calls.get(), batched.rows.get()), (1, knots * 7));
    for (i, (a, b)) in by_knot.iter().zip(&exact).enumerate() {
        assert!(rel_err(a, b) < 1e-9, "block {i}: {}", rel_err(a, b));
    }
    // the gradient itself is the exact one, bit for bit
    assert_eq!(by_knot[..2], exact[..2]);
    assert_eq!(along, by_knot);
    // the Hessian blocks are symmetric exactly
    for k in 0..knots {
        assert_eq!(along[2][4 * k + 1], along[2][4 * k + 2]);
    }
    // finite differences of the value are far less accurate
    struct ValueOnly;
    impl Cost for ValueOnly {
        fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
            Swing.running(x, u, k)
        }
        fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
            Swing.terminal(x)
        }
    }
    let fd = derivatives_at(&ValueOnly, 7, &xs, &us, true);
    assert!(rel_err(&fd[2], &exact[2]) > 10.0 * rel_err(&along[2], &exact[2]));
}

/// More knots than one call's rows may hold (2²⁰ floats): the batch is
/// made in chunks of whole knots, one call each, with the same numbers.
#[test]
fn a_long_batch_is_made_in_chunks_with_the_same_numbers() {
    let knots = 45_000;
    let mut rng = Rng::new(9);
    let xs = rng.vec(2 * knots, -3.0, 3.0);
    let us = rng.vec(knots, -2.0, 2.0);
    let batched = SwingGradient::new(true);
    let along = derivatives_at(&batched, 2, &xs, &us, true);
    assert_eq!((batched.calls.get(), batched.rows.get()), (3, knots * 7));
    for k in [0, 1, 20_559, 20_560, 20_561, 41_120, knots - 1] {
        let one = SwingGradient::new(true);
        let (x, u) = (&xs[2 * k..2 * k + 2], &us[k..k + 1]);
        let single = derivatives_at(&one, 2 + k, x, u, true);
        let sizes = [2, 1, 4, 2, 1];
        for (b, (block, per)) in single.iter().zip(sizes).enumerate() {
            assert_eq!(
                block[..],
                along[b][k * per..(k + 1) * per],
                "knot {k}, block {b}"
            );
        }
    }
}

/// A terminal cost (no controls): `hessians_from_gradient` with `u` empty.
#[test]
fn a_terminal_cost_gets_its_hessian_from_its_gradient() {
    let (mut vx, mut vxx) = ([0.0; 2], [0.0; 4]);
    let gradient = |x: &[f64], _u: &[f64], gx: &mut [f64], _gu: &mut [f64]| {
        gx[0] = 10.0 * x[0].sin();
        gx[1] = 2.0 * x[1];
        Ok(())
    };
    let hess = Hessians {
        xx: &mut vxx,
        ux: &mut [],
        uu: &mut [],
    };
    hessians_from_gradient(&[0.7, -1.0], &[], gradient, &mut vx, &mut [], hess).unwrap();
    assert_eq!(vx, [10.0 * 0.7f64.sin(), -2.0]);
    let want = [10.0 * 0.7f64.cos(), 0.0, 0.0, 2.0];
    assert!(rel_err(&vxx, &want) < 1e-9, "{vxx:?}");
}

/// l(x, u, k) = −ln(1 − u²) + x₀² k: the gradient is NaN outside |u| < 1,
/// so a knot within a step of u = ±1 has its probes shrunk; the batched
/// form redoes that knot by single rows and keeps the per-knot numbers.
struct Barrier;
impl Barrier {
    fn rows(first: usize, per: usize, xs: &[f64], us: &[f64], gx: &mut [f64], gu: &mut [f64]) {
        for r in 0..us.len() {
            let k = (first + r / per) as f64;
            gx[2 * r] = 2.0 * k * xs[2 * r];
            gx[2 * r + 1] = 0.0;
            let u = us[r];
            gu[r] = if u.abs() < 1.0 {
                2.0 * u / (1.0 - u * u)
            } else {
                f64::NAN
            };
        }
    }
}

#[test]
fn a_knot_at_the_domains_edge_is_redone_knot_by_knot_with_the_same_numbers() {
    let us = [0.2, 1.0 - 1e-7, -0.5, -(1.0 - 2e-7)];
    let xs = [0.5, 0.0, 1.0, 2.0, -1.5, 0.3, 0.0, 0.0];
    let calls = Cell::new(0);
    let batched = |f: usize, per: usize, xs: &[f64], us: &[f64], gx: &mut [f64], gu: &mut [f64]| {
        calls.set(calls.get() + 1);
        Barrier::rows(f, per, xs, us, gx, gu);
        Ok(())
    };
    let (mut lx, mut lu) = ([0.0; 8], [0.0; 4]);
    let (mut xx, mut ux, mut uu) = ([0.0; 16], [0.0; 8], [0.0; 4]);
    let hess = Hessians {
        xx: &mut xx,
        ux: &mut ux,
        uu: &mut uu,
    };
    hessians_from_gradient_along(3, &xs, &us, batched, &mut lx, &mut lu, hess).unwrap();
    // one call for all, then the two knots at the edge by rows
    assert!(calls.get() > 1 + 2 * 7, "{}", calls.get());
    for k in 0..4 {
        let (mut kx, mut ku) = ([0.0; 2], [0.0]);
        let (mut kxx, mut kux, mut kuu) = ([0.0; 4], [0.0; 2], [0.0]);
        let hess = Hessians {
            xx: &mut kxx,
            ux: &mut kux,
            uu: &mut kuu,
        };
        let one = |x: &[f64], u: &[f64], gx: &mut [f64], gu: &mut [f64]| {
            Barrier::rows(3 + k, 1, x, u, gx, gu);
            Ok(())
        };
        let (x, u) = (&xs[2 * k..2 * k + 2], &us[k..k + 1]);
        hessians_from_gradient(x, u, one, &mut kx, &mut ku, hess).unwrap();
        assert_eq!(kx, lx[2 * k..2 * k + 2], "knot {k}");
        assert_eq!(ku, lu[k..k + 1], "knot {k}");
        assert_eq!(kxx, xx[4 * k..4 * k + 4], "knot {k}");
        assert_eq!(kux, ux[2 * k..2 * k + 2], "knot {k}");
        assert_eq!(kuu, uu[k..k + 1], "knot {k}");
        assert!(kuu[0].is_finite(), "knot {k}");
        // d²/du² −ln(1 − u²) = 2 (1 + u²) / (1 − u²)²
        let u = us[k];
        let want = 2.0 * (1.0 + u * u) / (1.0 - u * u).powi(2);
        assert!(
            (kuu[0] - want).abs() < 1e-2 * want,
            "knot {k}: {} vs {want}",
            kuu[0]
        );
    }
}

/// A solve with the Hessians from the gradient (per knot, batched) reaches
/// the exact-derivative solve's optimum; the batched form makes one
/// gradient call per linearisation.
#[test]
fn a_solve_from_the_gradient_alone_reaches_the_exact_optimum() {
    let exact = solve(Swing, Method::Ilqr);
    assert!(exact.status.is_converged(), "{}", exact.message());
    for along in [false, true] {
        let cost = SwingGradient::new(along);
        let sol = solve(&cost, Method::Ilqr);
        assert!(sol.status.is_converged(), "{}", sol.message());
        assert!(
            rel_err(&sol.controls, &exact.controls) < 1e-7,
            "along {along}"
        );
        assert!((sol.cost - exact.cost).abs() < 1e-10 * exact.cost.abs());
        let linearisations = sol.evaluations.cost_derivatives / (HORIZON + 1);
        let calls = if along { 1 } else { HORIZON * 7 };
        assert_eq!(cost.calls.get(), linearisations * calls, "along {along}");
    }
    let by_knot = solve(SwingGradient::new(false), Method::Ilqr);
    let along = solve(SwingGradient::new(true), Method::Ilqr);
    assert_eq!(by_knot.controls, along.controls);
}

/// Slices that do not hold the same knots are an error, not a panic.
#[test]
fn inconsistent_slices_are_an_error() {
    let (mut lx, mut lu) = ([0.0; 4], [0.0; 2]);
    let (mut xx, mut ux, mut uu) = ([0.0; 8], [0.0; 4], [0.0; 2]);
    let hess = Hessians {
        xx: &mut xx,
        ux: &mut ux,
        uu: &mut uu,
    };
    // three states for two knots of two
    let err = Swing
        .running_derivatives_along(0, &[0.0; 3], &[0.0; 2], &mut lx, &mut lu, hess)
        .unwrap_err();
    assert!(err.to_string().contains("inconsistent lengths"), "{err}");
    let hess = Hessians {
        xx: &mut xx,
        ux: &mut ux,
        uu: &mut uu,
    };
    let rows = |_: usize, _: usize, _: &[f64], _: &[f64], _: &mut [f64], _: &mut [f64]| {
        Err(ModelError::msg("not called"))
    };
    let err = hessians_from_gradient_along(0, &[0.0; 4], &[0.0; 3], rows, &mut lx, &mut lu, hess)
        .unwrap_err();
    assert!(err.to_string().contains("inconsistent lengths"), "{err}");
}
