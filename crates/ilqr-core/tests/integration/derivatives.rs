#![allow(clippy::needless_range_loop)]
//! Finite-difference defaults against exact derivatives, and each
//! discretizer's chain-rule Jacobians against finite differences of its
//! discrete map.

use crate::common;

use common::{rel_err, Rng, Wobbly, WobblyFd};
use ilqr_core::{
    ContinuousDynamics, Cost, Dynamics, Euler, Hessians, ModelResult, QuadraticCost, Rk4,
    SemiImplicitEuler,
};

/// A discrete map with only `step`: every derivative by the defaults.
struct StepOnly<D>(D);
impl<D: Dynamics> Dynamics for StepOnly<D> {
    fn state_dim(&self) -> usize {
        self.0.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.0.control_dim()
    }
    fn step(&self, x: &[f64], u: &[f64], k: usize, out: &mut [f64]) -> ModelResult<()> {
        self.0.step(x, u, k, out)
    }
}

fn second(
    f: impl Fn(Hessians<'_>) -> ModelResult<()>,
    n: usize,
    m: usize,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut xx, mut ux, mut uu) = (vec![0.0; n * n], vec![0.0; m * n], vec![0.0; m * m]);
    f(Hessians {
        xx: &mut xx,
        ux: &mut ux,
        uu: &mut uu,
    })
    .unwrap();
    (xx, ux, uu)
}

#[test]
fn finite_difference_defaults_match_exact_derivatives() {
    let mut rng = Rng::new(3);
    let (n, m) = (3, 2);
    for _ in 0..20 {
        let x = rng.vec(n, -2.0, 2.0);
        let u = rng.vec(m, -2.0, 2.0);
        let w = rng.vec(n, -1.0, 1.0);
        let (mut fx, mut fu) = (vec![0.0; 9], vec![0.0; 6]);
        let (mut gx, mut gu) = (vec![0.0; 9], vec![0.0; 6]);
        Wobbly { exact: true }
            .jacobians(&x, &u, &mut fx, &mut fu)
            .unwrap();
        WobblyFd.jacobians(&x, &u, &mut gx, &mut gu).unwrap();
        assert!(rel_err(&gx, &fx) < 1e-8 && rel_err(&gu, &fu) < 1e-8);
        let exact = second(
            |h| Wobbly { exact: true }.second_derivatives(&x, &u, &w, h),
            n,
            m,
        );
        let fd = second(|h| WobblyFd.second_derivatives(&x, &u, &w, h), n, m);
        assert!(
            rel_err(&fd.0, &exact.0) < 1e-6,
            "xx {:?} vs {:?}",
            fd.0,
            exact.0
        );
        assert!(
            rel_err(&fd.1, &exact.1) < 1e-6,
            "ux {:?} vs {:?}",
            fd.1,
            exact.1
        );
        assert!(
            rel_err(&fd.2, &exact.2) < 1e-6,
            "uu {:?} vs {:?}",
            fd.2,
            exact.2
        );
    }
}

#[test]
fn cost_finite_difference_defaults_match_quadratic_cost() {
    // the same quadratic cost through the trait's defaults
    struct Plain(QuadraticCost);
    impl Cost for Plain {
        fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
            self.0.running(x, u, k)
        }
        fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
            self.0.terminal(x)
        }
    }
    let mut rng = Rng::new(5);
    let q = common::random_psd(&mut rng, 3, 1.0, 0.0);
    let r = common::random_psd(&mut rng, 2, 1.0, 0.1);
    let qf = common::random_psd(&mut rng, 3, 1.0, 0.0);
    let cost = QuadraticCost::new(q, r, qf, rng.vec(3, -1.0, 1.0), 0.1).unwrap();
    let plain = Plain(cost.clone());
    let x = rng.vec(3, -1.0, 1.0);
    let u = rng.vec(2, -1.0, 1.0);
    let run = |c: &dyn Cost| {
        let (mut lx, mut lu) = (vec![0.0; 3], vec![0.0; 2]);
        let h = second(
            |h| {
                let (mut a, mut b) = (vec![0.0; 3], vec![0.0; 2]);
                c.running_derivatives(&x, &u, 0, &mut a, &mut b, h)?;
                Ok(())
            },
            3,
            2,
        );
        c.running_derivatives(
            &x,
            &u,
            0,
            &mut lx,
            &mut lu,
            Hessians {
                xx: &mut [0.0; 9],
                ux: &mut [0.0; 6],
                uu: &mut [0.0; 4],
            },
        )
        .unwrap();
        let (mut vx, mut vxx) = (vec![0.0; 3], vec![0.0; 9]);
        c.terminal_derivatives(&x, &mut vx, &mut vxx).unwrap();
        (lx, lu, h, vx, vxx)
    };
    let (a, b) = (run(&cost), run(&plain));
    assert!(rel_err(&b.0, &a.0) < 1e-8 && rel_err(&b.1, &a.1) < 1e-8);
    assert!(rel_err(&b.2 .0, &a.2 .0) < 1e-6);
    assert!(rel_err(&b.2 .1, &a.2 .1) < 1e-6);
    assert!(rel_err(&b.2 .2, &a.2 .2) < 1e-6);
    assert!(rel_err(&b.3, &a.3) < 1e-8 && rel_err(&b.4, &a.4) < 1e-6);
}

fn check_discretizer<D: Dynamics + Clone>(name: &str, d: D) {
    let mut rng = Rng::new(17);
    let (n, m) = (d.state_dim(), d.control_dim());
    let fd = StepOnly(d.clone());
    for _ in 0..10 {
        let x = rng.vec(n, -1.5, 1.5);
        let u = rng.vec(m, -1.5, 1.5);
        let w = rng.vec(n, -1.0, 1.0);
        let (mut a, mut b) = (vec![0.0; n * n], vec![0.0; n * m]);
        let (mut a2, mut b2) = (vec![0.0; n * n], vec![0.0; n * m]);
        d.jacobians(&x, &u, 0, &mut a, &mut b).unwrap();
        fd.jacobians(&x, &u, 0, &mut a2, &mut b2).unwrap();
        assert!(rel_err(&a2, &a) < 1e-8, "{name}: A {a:?} vs FD {a2:?}");
        assert!(rel_err(&b2, &b) < 1e-8, "{name}: B {b:?} vs FD {b2:?}");
        let exact = second(|h| d.second_derivatives(&x, &u, 0, &w, h), n, m);
        let num = second(|h| fd.second_derivatives(&x, &u, 0, &w, h), n, m);
        for (e, f) in [(&exact.0, &num.0), (&exact.1, &num.1), (&exact.2, &num.2)] {
            assert!(
                rel_err(f, e) < 1e-5,
                "{name}: second derivatives {e:?} vs FD {f:?}"
            );
        }
    }
}

#[test]
fn discretizer_jacobians_match_finite_differences_of_the_discrete_map() {
    let dt = 0.05;
    check_discretizer("euler", Euler::new(Wobbly { exact: true }, dt).unwrap());
    check_discretizer("rk4", Rk4::new(Wobbly { exact: true }, dt).unwrap());
    check_discretizer(
        "semi-implicit",
        SemiImplicitEuler::new(Wobbly { exact: true }, dt, 1).unwrap(),
    );
}

impl Clone for Wobbly {
    fn clone(&self) -> Self {
        Wobbly { exact: self.exact }
    }
}
