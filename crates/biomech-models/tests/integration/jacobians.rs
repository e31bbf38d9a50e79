//! Exact Jacobians against fourth-order central finite differences.
use crate::common;

use biomech_models::{ArmParams, Pendulum, PendulumParams, TorqueArm};
use common::{check_jacobians, Rng};
use ilqr_core::{ContinuousDynamics, Hessians};

#[test]
fn pendulum_jacobians_match_finite_differences() {
    let p = Pendulum::new(PendulumParams::default()).unwrap();
    let mut rng = Rng(1);
    for _ in 0..50 {
        let x = [rng.uniform(-4.0, 4.0), rng.uniform(-5.0, 5.0)];
        let u = [rng.uniform(-10.0, 10.0)];
        check_jacobians(&p, &x, &u, 1e-3, 1e-6);
    }
}

#[test]
fn pendulum_second_derivatives_match_finite_differences() {
    let p = Pendulum::new(PendulumParams::default()).unwrap();
    let x = [0.7, -1.3];
    let u = [0.4];
    let w = [0.3, -2.0];
    let (mut xx, mut ux, mut uu) = ([0.0; 4], [0.0; 2], [0.0; 1]);
    p.second_derivatives(
        &x,
        &u,
        &w,
        Hessians {
            xx: &mut xx,
            ux: &mut ux,
            uu: &mut uu,
        },
    )
    .unwrap();
    // ∂²(w·F)/∂x1² = -w2 g/l sin x1, all others zero
    let h = 1e-4;
    let f = |t: f64| {
        let mut out = [0.0; 2];
        p.derivative(&[x[0] + t, x[1]], &u, &mut out).unwrap();
        w[0] * out[0] + w[1] * out[1]
    };
    let fd = (f(h) - 2.0 * f(0.0) + f(-h)) / (h * h);
    assert!((xx[0] - fd).abs() < 1e-5 * fd.abs(), "{} vs {fd}", xx[0]);
    assert_eq!(&xx[1..], &[0.0; 3]);
    assert_eq!((ux, uu), ([0.0; 2], [0.0]));
}

#[test]
fn torque_arm_jacobians_match_finite_differences() {
    let mut rng = Rng(2);
    for friction in [ArmParams::default().friction, [0.0; 4]] {
        let arm = TorqueArm::new(ArmParams {
            friction,
            ..ArmParams::default()
        })
        .unwrap();
        for _ in 0..50 {
            let x = [
                rng.uniform(-1.0, 4.0),
                rng.uniform(-1.0, 4.0),
                rng.uniform(-8.0, 8.0),
                rng.uniform(-8.0, 8.0),
            ];
            let u = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
            check_jacobians(&arm, &x, &u, 1e-3, 1e-6);
        }
    }
}

#[test]
fn the_check_detects_a_wrong_jacobian() {
    // The checker itself must be able to fail: a model whose Jacobian has
    // a 1e-5 relative error.
    struct Wrong(TorqueArm);
    impl ContinuousDynamics for Wrong {
        fn state_dim(&self) -> usize {
            4
        }
        fn control_dim(&self) -> usize {
            2
        }
        fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ilqr_core::ModelResult<()> {
            self.0.derivative(x, u, xd)
        }
        fn jacobians(
            &self,
            x: &[f64],
            u: &[f64],
            fx: &mut [f64],
            fu: &mut [f64],
        ) -> ilqr_core::ModelResult<()> {
            self.0.jacobians(x, u, fx, fu)?;
            fx[2 * 4 + 1] *= 1.0 + 1e-5;
            Ok(())
        }
    }
    let w = Wrong(TorqueArm::new(ArmParams::default()).unwrap());
    let r = std::panic::catch_unwind(|| {
        check_jacobians(&w, &[0.3, 0.8, 1.0, -2.0], &[0.5, 0.1], 1e-3, 1e-6)
    });
    assert!(r.is_err());
}

use biomech_models::{MuscleArm, MuscleParams, TensionParams};

fn muscle_arm() -> MuscleArm {
    MuscleArm::new(ArmParams::default(), MuscleParams::default()).unwrap()
}

fn random_muscle_state(rng: &mut Rng) -> [f64; 10] {
    let mut x = [0.0; 10];
    x[0] = rng.uniform(0.0, 3.0);
    x[1] = rng.uniform(0.0, 3.0);
    x[2] = rng.uniform(-5.0, 5.0);
    x[3] = rng.uniform(-5.0, 5.0);
    for a in &mut x[4..] {
        *a = rng.uniform(0.01, 1.0);
    }
    x
}

#[test]
fn muscle_arm_jacobians_at_random_states() {
    let sys = muscle_arm();
    let mut rng = Rng(3);
    for _ in 0..100 {
        let x = random_muscle_state(&mut rng);
        let mut u = [0.0; 6];
        for (i, ui) in u.iter_mut().enumerate() {
            // keep u away from the switch at u = a by more than the FD stencil
            *ui = loop {
                let c = rng.uniform(0.0, 1.0);
                if (c - x[4 + i]).abs() > 1e-2 {
                    break c;
                }
            };
        }
        check_jacobians(&sys, &x, &u, 1e-4, 1e-6);
    }
}

#[test]
fn muscle_arm_jacobians_with_u_on_both_sides_of_a() {
    let sys = muscle_arm();
    let mut rng = Rng(4);
    let x = random_muscle_state(&mut rng);
    let mut above = [0.0; 6];
    let mut below = [0.0; 6];
    for i in 0..6 {
        above[i] = (x[4 + i] + 0.05).min(1.0);
        below[i] = (x[4 + i] - 0.05).max(0.0);
    }
    check_jacobians(&sys, &x, &above, 1e-4, 1e-6);
    check_jacobians(&sys, &x, &below, 1e-4, 1e-6);
    // the two branches really differ in ∂ȧ/∂u
    let (mut fx, mut fu1, mut fu2) = (vec![0.0; 100], vec![0.0; 60], vec![0.0; 60]);
    sys.jacobians(&x, &above, &mut fx, &mut fu1).unwrap();
    sys.jacobians(&x, &below, &mut fx, &mut fu2).unwrap();
    assert!((fu1[4 * 6] - fu2[4 * 6]).abs() > 1.0);
}

#[test]
fn muscle_arm_jacobians_at_zero_activation() {
    // every reach starts from a = 0: the derivatives of A(a, l) there are
    // limits (a^Nf ln a -> 0) that a naive formula turns into NaN.
    let sys = muscle_arm();
    let mut x = [0.0; 10];
    x[0] = 0.2;
    x[1] = 0.5;
    // u = a = 0 (the switch): FD only in the direction u > 0 is meaningful
    // for u, so check fx with FD on x around a = 0 from above via a tiny a.
    let (mut fx, mut fu) = (vec![0.0; 100], vec![0.0; 60]);
    sys.jacobians(&x, &[0.0; 6], &mut fx, &mut fu).unwrap();
    assert!(fx.iter().chain(&fu).all(|v| v.is_finite()));
    // ∂θ̈/∂a = 0 at a = 0 (A is flat there) ...
    for r in 2..4 {
        for c in 4..10 {
            assert_eq!(fx[r * 10 + c], 0.0);
        }
    }
    // ... and is the limit of the derivative at small a > 0, which decays
    // like a^(Nf - 1) (slowly: Nf(l) is close to 1 for long muscles)
    let mut prev = f64::INFINITY;
    for a0 in [1e-4, 1e-8, 1e-12, 1e-16] {
        let mut xs = x;
        xs[4..].fill(a0);
        let mut fx2 = vec![0.0; 100];
        sys.jacobians(&xs, &[0.0; 6], &mut fx2, &mut fu).unwrap();
        let worst = (2..4)
            .flat_map(|r| (4..10).map(move |c| (r, c)))
            .fold(0.0f64, |s, (r, c)| s.max(fx2[r * 10 + c].abs()));
        assert!(worst < 0.5 * prev, "a = {a0}: {worst} vs {prev}");
        prev = worst;
    }
    // with u > 0 and a = 0, the one-sided (a >= 0) finite differences agree:
    // use a forward stencil in a, central in the rest, by checking at a
    // small positive activation with an FD step below it.
    let mut xa = x;
    xa[2] = 0.7;
    xa[3] = -0.4;
    for a in &mut xa[4..] {
        *a = 2e-3;
    }
    check_jacobians(&sys, &xa, &[0.3; 6], 2e-5, 1e-6);
    // exact zero activation with moving joints and u > a: FD in θ, θ̇, u
    // (columns of a excluded, since a < 0 is outside the model)
    xa[4..].fill(0.0);
    let (gx, gu) = common::fd_jacobians(&sys, &xa, &[0.3; 6], 1e-5);
    sys.jacobians(&xa, &[0.3; 6], &mut fx, &mut fu).unwrap();
    for r in 0..10 {
        for c in 0..4 {
            let (e, f) = (fx[r * 10 + c], gx[r * 10 + c]);
            assert!(
                (e - f).abs() <= 1e-6 * e.abs().max(1e-6),
                "({r},{c}) {e} vs {f}"
            );
        }
    }
    assert!(common::max_rel_err(&fu, &gu, 6) < 1e-6);
}

#[test]
fn muscle_arm_jacobians_near_zero_muscle_velocity() {
    // v_i = k_i Σ_j r_ij θ̇_j: at θ̇ = ±ε every |v| is small; FD steps well
    // below |v| stay on one branch of FV.
    let sys = muscle_arm();
    let mut rng = Rng(5);
    for sign in [1.0, -1.0] {
        for _ in 0..10 {
            let mut x = random_muscle_state(&mut rng);
            x[2] = sign * 1e-2;
            x[3] = sign * 1e-2;
            let u = [0.5; 6];
            check_jacobians(&sys, &x, &u, 1e-6, 1e-6);
        }
    }
    // exactly v = 0 (at rest): the shortening branch's derivatives, which
    // match the one-sided difference from below
    let t = TensionParams::default();
    let d = t.tension_derivatives(0.7, 0.9, 0.0).unwrap();
    let h = 1e-7;
    let fd = (t.tension(0.7, 0.9, 0.0).unwrap() - t.tension(0.7, 0.9, -h).unwrap()) / h;
    assert!((d.t_v - fd).abs() < 1e-5 * fd.abs(), "{} vs {fd}", d.t_v);
}

#[test]
fn tension_partials_match_finite_differences() {
    let t = TensionParams::default();
    let mut rng = Rng(6);
    for _ in 0..200 {
        let a = rng.uniform(0.01, 1.0);
        let l = rng.uniform(0.5, 1.3);
        let v = rng.uniform(-3.0, 3.0);
        if v.abs() < 1e-2 {
            continue;
        }
        let d = t.tension_derivatives(a, l, v).unwrap();
        let h = 1e-5;
        let c = |f: &dyn Fn(f64) -> f64| (f(h) - f(-h)) / (2.0 * h);
        let da = c(&|s| t.tension(a + s, l, v).unwrap());
        let dl = c(&|s| t.tension(a, l + s, v).unwrap());
        let dv = c(&|s| t.tension(a, l, v + s).unwrap());
        for (e, f) in [(d.t_a, da), (d.t_l, dl), (d.t_v, dv)] {
            assert!(
                (e - f).abs() < 1e-6 * e.abs().max(1e-3),
                "a={a} l={l} v={v}: {e} vs {f}"
            );
        }
    }
}
