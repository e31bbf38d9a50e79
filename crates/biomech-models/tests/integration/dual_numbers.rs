//! An independent forward-mode dual-number implementation of the muscle arm
//! (written from docs/models.md, generic over `num_dual::DualNum`): its Jacobian
//! must equal the library's hand-derived one to rounding, and the two are
//! timed against each other (`cargo test --release -p biomech-models --test integration --
//! dual_numbers:: --ignored --nocapture`).
use crate::common;

use biomech_models::{ArmParams, MuscleArm, MuscleParams};
use common::Rng;
use ilqr_core::ContinuousDynamics;
use num_dual::{DualNum, DualSVec64};

type D16 = DualSVec64<16>;

struct Generic {
    arm: ArmParams,
    mp: MuscleParams,
    k: [f64; 6],
    offset: [f64; 6],
}

impl Generic {
    fn new() -> Self {
        let (arm, mp) = (ArmParams::default(), MuscleParams::default());
        let m = MuscleArm::new(arm, mp).unwrap();
        Self {
            arm,
            mp,
            k: m.length_scales(),
            offset: m.lengths([0.0, 0.0]),
        }
    }

    fn f<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D; 10], u: &[D; 6]) -> [D; 10] {
        let t = &self.mp.tension;
        let mut tau = [D::from(0.0); 2];
        for i in 0..6 {
            let mut exc = D::from(0.0);
            let mut vel = D::from(0.0);
            let mut r = [D::from(0.0); 2];
            for j in 0..2 {
                let ma = self.mp.moment_arms[i][j];
                let ct = x[j] * ma.c;
                r[j] = ct.cos() * ma.b + ma.a;
                exc += if ma.c == 0.0 {
                    x[j] * (ma.a + ma.b)
                } else {
                    x[j] * ma.a + ct.sin() * (ma.b / ma.c)
                };
                vel += r[j] * x[2 + j];
            }
            let l = exc * self.k[i] + self.offset[i];
            let v = vel * self.k[i];
            let a = x[4 + i];
            let force =
                common::paper_tension(t, a, l, v) * (self.mp.specific_tension * self.mp.pcsa[i]);
            tau[0] += r[0] * force;
            tau[1] += r[1] * force;
        }
        let (a1, a2, a3) = (self.arm.a1(), self.arm.a2(), self.arm.a3());
        let b = self.arm.friction;
        let (c2, s2) = (x[1].cos(), x[1].sin());
        let (w1, w2) = (x[2], x[3]);
        let m11 = c2 * (2.0 * a2) + a1;
        let m12 = c2 * a2 + a3;
        let m22 = D::from(a3);
        let h1 = tau[0] + w2 * (w1 * 2.0 + w2) * s2 * a2 - w1 * b[0] - w2 * b[1];
        let h2 = tau[1] - w1 * w1 * s2 * a2 - w1 * b[2] - w2 * b[3];
        let det = m11 * m22 - m12 * m12;
        let mut out = [D::from(0.0); 10];
        out[0] = w1;
        out[1] = w2;
        out[2] = (m22 * h1 - m12 * h2) / det;
        out[3] = (m11 * h2 - m12 * h1) / det;
        let (ta, td) = (self.mp.t_act, self.mp.t_deact);
        for i in 0..6 {
            let (ui, ai) = (u[i], x[4 + i]);
            let tc = if ui.re() > ai.re() {
                ui * (ta - td) + td
            } else {
                D::from(td)
            };
            out[4 + i] = (ui - ai) / tc;
        }
        out
    }

    /// Jacobians (row-major 10 × 10 and 10 × 6) by one pass of 16-wide duals.
    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) {
        let xd: [D16; 10] = std::array::from_fn(|j| D16::from_re(x[j]).derivative(j));
        let ud: [D16; 6] = std::array::from_fn(|j| D16::from_re(u[j]).derivative(10 + j));
        let out = self.f(&xd, &ud);
        for (i, o) in out.iter().enumerate() {
            match &o.eps.0 {
                Some(e) => {
                    for j in 0..10 {
                        fx[i * 10 + j] = e[j];
                    }
                    for j in 0..6 {
                        fu[i * 6 + j] = e[10 + j];
                    }
                }
                None => {
                    fx[i * 10..(i + 1) * 10].fill(0.0);
                    fu[i * 6..(i + 1) * 6].fill(0.0);
                }
            }
        }
    }
}

fn random_point(rng: &mut Rng) -> ([f64; 10], [f64; 6]) {
    let mut x = [0.0; 10];
    x[0] = rng.uniform(0.0, 3.0);
    x[1] = rng.uniform(0.0, 3.0);
    x[2] = rng.uniform(-5.0, 5.0);
    x[3] = rng.uniform(-5.0, 5.0);
    for a in &mut x[4..] {
        *a = rng.uniform(0.0, 1.0);
    }
    let u = std::array::from_fn(|_| rng.uniform(0.0, 1.0));
    (x, u)
}

#[test]
fn dual_number_jacobians_equal_the_hand_derived_ones() {
    let g = Generic::new();
    let sys = MuscleArm::new(ArmParams::default(), MuscleParams::default()).unwrap();
    let mut rng = Rng(11);
    let mut points: Vec<_> = (0..200).map(|_| random_point(&mut rng)).collect();
    // a = 0 (u = 0 and u > 0) and resting joints (v = 0)
    let mut x0 = [0.0; 10];
    x0[0] = 0.2;
    x0[1] = 0.5;
    points.push((x0, [0.0; 6]));
    points.push((x0, [0.4; 6]));
    for (x, u) in points {
        let (mut ax, mut au) = (vec![0.0; 100], vec![0.0; 60]);
        let (mut bx, mut bu) = (vec![0.0; 100], vec![0.0; 60]);
        sys.jacobians(&x, &u, &mut ax, &mut au).unwrap();
        g.jacobians(&x, &u, &mut bx, &mut bu);
        // values agree too
        let mut f = [0.0; 10];
        sys.derivative(&x, &u, &mut f).unwrap();
        let fd = g.f(&x, &u);
        for (a, b) in f.iter().zip(fd) {
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0));
        }
        for (a, b) in ax.iter().chain(&au).zip(bx.iter().chain(&bu)) {
            assert!(b.is_finite());
            assert!(
                (a - b).abs() <= 1e-10 * a.abs().max(1.0),
                "x = {x:?}, u = {u:?}: {a} vs {b}"
            );
        }
    }
}

/// The muscle arm's second derivatives of `w · F` (skeleton rows by
/// differences of the exact Jacobians along the states, activation rows
/// exact) against the exact Hessian of `w · F` by second-order dual
/// numbers, at random points off the activation switch `u = a` and off
/// `a = 0`: the blocks in the controls exact (measured 2e-16 of the
/// Hessian's largest entry, the core's default differences 2e-9), the state
/// block the default's (the same differences: equal to 1e-12, and within
/// their truncation error, 6e-5 measured, of the exact one).
#[test]
fn second_derivatives_equal_the_dual_number_hessian() {
    use ilqr_core::Hessians;
    use num_dual::{hessian, Dual2SVec64};
    let g = Generic::new();
    let sys = MuscleArm::new(ArmParams::default(), MuscleParams::default()).unwrap();
    let mut rng = Rng(13);
    let (mut state, mut control, mut default_control, mut same) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for case in 0..100 {
        let (mut x, mut u) = random_point(&mut rng);
        for i in 0..6 {
            x[4 + i] = x[4 + i].max(0.05);
            // half the cases activating, half deactivating
            u[i] = if case % 2 == 0 {
                (x[4 + i] + 0.2).min(1.0)
            } else {
                x[4 + i] * 0.5
            };
        }
        let w: [f64; 10] = std::array::from_fn(|_| rng.uniform(-1.0, 1.0));
        let blocks = |sys: &dyn ContinuousDynamics| {
            let (mut xx, mut ux, mut uu) = ([0.0; 100], [0.0; 60], [0.0; 36]);
            let out = Hessians {
                xx: &mut xx,
                ux: &mut ux,
                uu: &mut uu,
            };
            sys.second_derivatives(&x, &u, &w, out).unwrap();
            (xx, ux, uu)
        };
        let (xx, ux, uu) = blocks(&sys);
        let (dxx, dux, duu) = blocks(&common::DefaultSecond(&sys));
        let z: nalgebra::SVector<f64, 16> =
            nalgebra::SVector::from_iterator(x.iter().chain(&u).copied());
        let (_, _, h) = hessian(
            |z: nalgebra::SVector<Dual2SVec64<16>, 16>| {
                let xd: [Dual2SVec64<16>; 10] = std::array::from_fn(|i| z[i]);
                let ud: [Dual2SVec64<16>; 6] = std::array::from_fn(|i| z[10 + i]);
                let f = g.f(&xd, &ud);
                f.iter()
                    .zip(&w)
                    .fold(Dual2SVec64::<16>::from(0.0), |acc, (fi, wi)| {
                        acc + *fi * *wi
                    })
            },
            &z,
        );
        let scale = h.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for i in 0..10 {
            for j in 0..10 {
                state = state.max((xx[i * 10 + j] - h[(i, j)]).abs() / scale);
                same = same.max((xx[i * 10 + j] - dxx[i * 10 + j]).abs() / scale);
            }
        }
        for i in 0..6 {
            for j in 0..10 {
                control = control.max((ux[i * 10 + j] - h[(10 + i, j)]).abs() / scale);
                default_control =
                    default_control.max((dux[i * 10 + j] - h[(10 + i, j)]).abs() / scale);
            }
            for j in 0..6 {
                control = control.max((uu[i * 6 + j] - h[(10 + i, 10 + j)]).abs() / scale);
                default_control =
                    default_control.max((duu[i * 6 + j] - h[(10 + i, 10 + j)]).abs() / scale);
            }
        }
    }
    println!(
        "relative to the Hessian's largest entry: controls {control:.1e} (the default's \
         {default_control:.1e}), states {state:.1e}, states against the default's {same:.1e}"
    );
    assert!(control < 1e-10, "{control:e}");
    assert!(same < 1e-9, "{same:e}");
    assert!(state < 2e-4, "{state:e}");
}

#[test]
#[ignore = "timing; run with --release --ignored --nocapture"]
fn time_hand_derived_vs_dual_jacobians() {
    use std::time::Instant;
    let g = Generic::new();
    let sys = MuscleArm::new(ArmParams::default(), MuscleParams::default()).unwrap();
    let mut rng = Rng(12);
    let points: Vec<_> = (0..1000).map(|_| random_point(&mut rng)).collect();
    let (mut fx, mut fu) = (vec![0.0; 100], vec![0.0; 60]);
    let reps = 200;
    let mut best = [f64::INFINITY; 3];
    for _ in 0..5 {
        let t = Instant::now();
        for _ in 0..reps {
            for (x, u) in &points {
                sys.jacobians(x, u, &mut fx, &mut fu).unwrap();
                std::hint::black_box((&fx, &fu));
            }
        }
        best[0] = best[0].min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        for _ in 0..reps {
            for (x, u) in &points {
                g.jacobians(x, u, &mut fx, &mut fu);
                std::hint::black_box((&fx, &fu));
            }
        }
        best[1] = best[1].min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let mut xd = [0.0; 10];
        for _ in 0..reps {
            for (x, u) in &points {
                sys.derivative(x, u, &mut xd).unwrap();
                std::hint::black_box(&xd);
            }
        }
        best[2] = best[2].min(t.elapsed().as_secs_f64());
    }
    let per = |s: f64| s / (reps * points.len()) as f64 * 1e9;
    println!(
        "muscle arm, ns per call (min of 5): F {:.0}, hand-derived Jacobians {:.0}, dual-number Jacobians {:.0}",
        per(best[2]),
        per(best[0]),
        per(best[1])
    );
}
