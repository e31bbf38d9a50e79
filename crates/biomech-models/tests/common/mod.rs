//! Test helpers: a small seeded generator, a high-order finite-difference
//! Jacobian check, random muscle-driven chains and points of them, and the
//! paper's tension curves generic over dual numbers.
#![allow(dead_code)]

use biomech_models::chain::{ChainParams, Segment};
use biomech_models::muscle_chain::{Arm, Curves, MuscleChain, MuscleChainParams, MuscleSpec};
use biomech_models::{MomentArm, TensionParams};
use ilqr_core::ContinuousDynamics;
use num_dual::DualNum;

/// splitmix64, uniform in [lo, hi).
pub struct Rng(pub u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Fourth-order central differences of `F` with step `h` (absolute),
/// returning (fx, fu) row-major.
pub fn fd_jacobians<S: ContinuousDynamics>(
    sys: &S,
    x: &[f64],
    u: &[f64],
    h: f64,
) -> (Vec<f64>, Vec<f64>) {
    let (n, m) = (sys.state_dim(), sys.control_dim());
    let eval = |x: &[f64], u: &[f64]| {
        let mut out = vec![0.0; n];
        sys.derivative(x, u, &mut out).unwrap();
        out
    };
    let mut fx = vec![0.0; n * n];
    let mut fu = vec![0.0; n * m];
    let d = |f: &dyn Fn(f64) -> Vec<f64>| {
        let (p1, m1, p2, m2) = (f(h), f(-h), f(2.0 * h), f(-2.0 * h));
        (0..n)
            .map(|i| (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * h))
            .collect::<Vec<_>>()
    };
    for j in 0..n {
        let col = d(&|s| {
            let mut xp = x.to_vec();
            xp[j] += s;
            eval(&xp, u)
        });
        for i in 0..n {
            fx[i * n + j] = col[i];
        }
    }
    for j in 0..m {
        let col = d(&|s| {
            let mut up = u.to_vec();
            up[j] += s;
            eval(x, &up)
        });
        for i in 0..n {
            fu[i * m + j] = col[i];
        }
    }
    (fx, fu)
}

/// Largest relative error between `exact` and `fd` (each entry relative to
/// the larger of its own size and 1e-3 of its row's largest entry).
pub fn max_rel_err(exact: &[f64], fd: &[f64], cols: usize) -> f64 {
    let mut worst = 0.0f64;
    for (re, rf) in exact.chunks(cols).zip(fd.chunks(cols)) {
        let row_max = re.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for (e, f) in re.iter().zip(rf) {
            assert!(e.is_finite(), "exact Jacobian entry is not finite: {e}");
            let scale = e.abs().max(1e-3 * row_max).max(1e-9);
            worst = worst.max((e - f).abs() / scale);
        }
    }
    worst
}

/// Checks exact vs FD Jacobians at (x, u), panicking with details.
pub fn check_jacobians<S: ContinuousDynamics>(sys: &S, x: &[f64], u: &[f64], h: f64, tol: f64) {
    let (n, m) = (sys.state_dim(), sys.control_dim());
    let mut fx = vec![f64::NAN; n * n];
    let mut fu = vec![f64::NAN; n * m];
    sys.jacobians(x, u, &mut fx, &mut fu).unwrap();
    let (gx, gu) = fd_jacobians(sys, x, u, h);
    let ex = max_rel_err(&fx, &gx, n);
    let eu = max_rel_err(&fu, &gu, m);
    assert!(
        ex < tol && eu < tol,
        "Jacobian mismatch at x = {x:?}, u = {u:?}: rel err fx {ex:e}, fu {eu:e}\nfx = {fx:?}\nfd = {gx:?}\nfu = {fu:?}\nfd = {gu:?}"
    );
}

/// A random point of `model`: joint angles inside the joint ranges (where
/// every muscle length is in `[0.5, 1.6]`), velocities in ±3 rad/s,
/// activations and controls in `[0, 1]` (some exactly 0 or 1), the
/// controls off the activation switch `u = a`; `rest` zeroes the joint
/// velocities (muscle velocities exactly 0).
pub fn random_chain_point(rng: &mut Rng, model: &MuscleChain, rest: bool) -> (Vec<f64>, Vec<f64>) {
    let (k, p) = (model.segments(), model.control_dim());
    let theta = (0..1000)
        .map(|_| {
            model
                .params()
                .chain
                .joint_range
                .iter()
                .map(|&(lo, hi)| rng.uniform(lo, hi))
                .collect::<Vec<_>>()
        })
        .find(|t| model.lengths(t).iter().all(|l| (0.5..=1.6).contains(l)))
        .expect("a point with valid muscle lengths");
    let mut x = theta;
    for _ in 0..k {
        x.push(if rest { 0.0 } else { rng.uniform(-3.0, 3.0) });
    }
    let pick = |rng: &mut Rng| match rng.next_u64() % 10 {
        0 => 0.0,
        1 => 1.0,
        _ => rng.uniform(0.0, 1.0),
    };
    for _ in 0..p {
        x.push(pick(rng));
    }
    let mut u = Vec::with_capacity(p);
    for i in 0..p {
        let mut v = pick(rng);
        while (v - x[2 * k + i]).abs() < 1e-3 {
            v = rng.uniform(0.0, 1.0);
        }
        u.push(v);
    }
    (x, u)
}

/// A random chain of k segments with `p` random muscles. Each muscle spans
/// one joint, two (any pair, adjacent or not) or, for three segments,
/// sometimes all three, with random cosine or constant moment arms of one
/// sign (mostly) or mixed signs; the joint ranges, viscosity (with coupling
/// terms), time constants and curve constants are random too.
pub fn random_muscle_chain(rng: &mut Rng, k: usize, p: usize, curves: Curves) -> MuscleChain {
    let segments = (0..k)
        .map(|_| {
            let (mass, length) = (rng.uniform(0.5, 3.0), rng.uniform(0.15, 0.45));
            let com = rng.uniform(0.3, 0.6) * length;
            Segment {
                mass,
                length,
                com,
                inertia: mass * com * com + rng.uniform(0.005, 0.05),
            }
        })
        .collect();
    let mut viscosity = vec![0.0; k * k];
    for j in 0..k {
        for l in 0..k {
            viscosity[j * k + l] = if j == l {
                rng.uniform(0.02, 0.1)
            } else {
                rng.uniform(-0.02, 0.02)
            };
        }
    }
    let joint_range: Vec<(f64, f64)> = (0..k)
        .map(|_| {
            let lo = rng.uniform(-1.0, 0.5);
            (lo, lo + rng.uniform(1.5, 2.8))
        })
        .collect();
    let chain = ChainParams {
        segments,
        viscosity,
        joint_range,
    };
    let lo: Vec<f64> = chain.joint_range.iter().map(|r| r.0).collect();
    let hi: Vec<f64> = chain.joint_range.iter().map(|r| r.1).collect();
    let muscles = (0..p)
        .map(|i| {
            let spans = match rng.next_u64() % 10 {
                0..=5 => 1,
                6..=8 => 2,
                _ => 3,
            }
            .min(k);
            let mut joints: Vec<usize> = (0..k).collect();
            // a random subset of `spans` joints, in random order
            for a in 0..spans {
                let b = a + (rng.next_u64() % (k - a) as u64) as usize;
                joints.swap(a, b);
            }
            joints.truncate(spans);
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            let mixed = spans > 1 && rng.uniform(0.0, 1.0) < 0.2;
            // mixed signs: redraw until the excursion's span is at least
            // 1/1.6 of its variation over the ranges (lengths stay sane)
            let moment_arms = loop {
                let arms: Vec<(usize, Arm)> = joints
                    .iter()
                    .enumerate()
                    .map(|(n, &j)| {
                        let s = if mixed && n % 2 == 1 { -sign } else { sign };
                        let c = if rng.uniform(0.0, 1.0) < 0.2 {
                            0.0
                        } else {
                            rng.uniform(0.3, 2.0)
                        };
                        let a = s * rng.uniform(0.015, 0.04);
                        let arm = if rng.uniform(0.0, 1.0) < 0.3 {
                            // degree 1–5, each term past the constant
                            // below 4 mm over the joint's range
                            let degree = 1 + (rng.next_u64() % 5) as usize;
                            let reach = lo[j].abs().max(hi[j].abs()).max(1.0);
                            let mut p = vec![a];
                            for q in 1..=degree {
                                p.push(rng.uniform(-1.0, 1.0) * 0.004 / reach.powi(q as i32));
                            }
                            Arm::Polynomial(p)
                        } else {
                            Arm::Cosine(MomentArm {
                                a,
                                b: s * rng.uniform(-0.01, 0.01),
                                c,
                            })
                        };
                        (j, arm)
                    })
                    .collect();
                let span: f64 = arms
                    .iter()
                    .map(|(j, r)| r.excursion(hi[*j]) - r.excursion(lo[*j]))
                    .sum();
                let variation: f64 = arms
                    .iter()
                    .map(|(j, r)| (r.excursion(hi[*j]) - r.excursion(lo[*j])).abs())
                    .sum();
                if span.abs() * 1.6 >= variation {
                    break arms;
                }
            };
            let (short, long) = (rng.uniform(0.6, 0.8), rng.uniform(1.1, 1.25));
            let (length_at_min, length_at_max) = if sign > 0.0 {
                (long, short)
            } else {
                (short, long)
            };
            MuscleSpec {
                name: format!("m{i}"),
                moment_arms,
                max_force: rng.uniform(100.0, 800.0),
                length_at_min,
                length_at_max,
            }
        })
        .collect();
    MuscleChain::new(MuscleChainParams {
        chain,
        muscles,
        curves,
        t_act: rng.uniform(0.03, 0.06),
        t_deact: rng.uniform(0.05, 0.09),
    })
    .unwrap()
}

/// The paper's `T(a, l, v) = A(a, l) (FL FV + FP)` (`TensionParams` docs).
pub fn paper_tension<D: DualNum<Primitive = f64> + Copy>(t: &TensionParams, a: D, l: D, v: D) -> D {
    let nf = (l.recip() - 1.0) * t.nf1 + t.nf0;
    let act = if a.re() > 0.0 {
        // 1 − exp(−(a / (af Nf))^Nf)
        -(-((a / (nf * t.af)).ln() * nf).exp()).exp() + 1.0
    } else {
        D::from(0.0)
    };
    let q = (l.powf(t.fl_beta) - 1.0) / t.fl_omega;
    let fl = (-(q.abs().powf(t.fl_rho))).exp();
    let fv = if v.re() <= 0.0 {
        (-v + t.vmax) / (v * (l * t.cv1 + t.cv0) + t.vmax)
    } else {
        (-(v * (l * l * t.av2 + l * t.av1 + t.av0)) + t.bv) / (v + t.bv)
    };
    let fp = (l * (-t.fp_slope) + t.fp_offset).exp() * t.fp_scale;
    act * (fl * fv + fp)
}

/// A model without its own second derivatives: the core's default (central
/// differences of the Jacobians along all n + m directions), to compare a
/// model's `second_derivatives` with.
pub struct DefaultSecond<'a, S>(pub &'a S);

impl<S: ContinuousDynamics> ContinuousDynamics for DefaultSecond<'_, S> {
    fn state_dim(&self) -> usize {
        self.0.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.0.control_dim()
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ilqr_core::ModelResult<()> {
        self.0.derivative(x, u, xdot)
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        fx: &mut [f64],
        fu: &mut [f64],
    ) -> ilqr_core::ModelResult<()> {
        self.0.jacobians(x, u, fx, fu)
    }
}
