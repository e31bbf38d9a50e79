//! The planar chain: as two segments it is the paper's torque arm (eq.
//! 21–27) to 1e-12 in dynamics and Jacobians; for random chains of 1–3
//! segments its exact Jacobians match central finite differences and the
//! dual-number derivatives of an independent generic implementation, and
//! without viscosity or torque it conserves its kinetic energy.

use biomech_models::chain::{ChainParams, PlanarChain, Segment};
use biomech_models::{ArmParams, TorqueArm};
use ilqr_core::ContinuousDynamics;
use num_dual::{Dual64, DualNum};

use crate::common;

use common::{check_jacobians, Rng};

/// A random chain evaluated by the general sums (for two segments too:
/// `PlanarChain::new` would use the 2-link closed forms).
fn random_chain(rng: &mut Rng, k: usize, viscous: bool) -> PlanarChain {
    let segments = (0..k)
        .map(|_| {
            let (mass, length) = (rng.uniform(0.5, 3.0), rng.uniform(0.1, 0.5));
            let com = rng.uniform(0.2, 0.8) * length;
            let inertia = mass * com * com + rng.uniform(0.002, 0.05);
            Segment {
                mass,
                length,
                com,
                inertia,
            }
        })
        .collect();
    let mut viscosity = vec![0.0; k * k];
    if viscous {
        for i in 0..k {
            for j in 0..k {
                viscosity[i * k + j] = if i == j { 0.05 } else { 0.02 };
            }
        }
    }
    PlanarChain::general(ChainParams {
        segments,
        viscosity,
        joint_range: vec![(-3.0, 3.0); k],
    })
    .unwrap()
}

#[test]
fn two_segments_are_the_papers_torque_arm() {
    let p = ArmParams::default();
    let arm = TorqueArm::new(p).unwrap();
    let mut rng = Rng(3);
    for chain in [
        PlanarChain::new(ChainParams::from_arm(&p)).unwrap(),
        PlanarChain::general(ChainParams::from_arm(&p)).unwrap(),
    ] {
        for _ in 0..200 {
            let x: Vec<f64> = (0..4).map(|_| rng.uniform(-3.0, 3.0)).collect();
            let u = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
            let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
            chain.derivative(&x, &u, &mut a).unwrap();
            arm.derivative(&x, &u, &mut b).unwrap();
            let (mut fa, mut ua, mut fb, mut ub) = ([0.0; 16], [0.0; 8], [0.0; 16], [0.0; 8]);
            chain.jacobians(&x, &u, &mut fa, &mut ua).unwrap();
            arm.jacobians(&x, &u, &mut fb, &mut ub).unwrap();
            for (what, p, q) in [
                ("f", &a[..], &b[..]),
                ("fx", &fa[..], &fb[..]),
                ("fu", &ua[..], &ub[..]),
            ] {
                let scale = q.iter().fold(1.0f64, |s, v| s.max(v.abs()));
                let err = p
                    .iter()
                    .zip(q)
                    .map(|(p, q)| (p - q).abs())
                    .fold(0.0, f64::max);
                assert!(err <= 1e-12 * scale, "{what} at {x:?}: {err:e}");
            }
        }
    }
}

#[test]
fn jacobians_of_random_chains_match_finite_differences() {
    let mut rng = Rng(16);
    for k in 1..=3 {
        for case in 0..30 {
            let chain = random_chain(&mut rng, k, case % 2 == 0);
            let n = 2 * k;
            let x: Vec<f64> = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let u: Vec<f64> = (0..k).map(|_| rng.uniform(-3.0, 3.0)).collect();
            // fourth-order differences (the NaN-filled exact buffers check
            // that every entry is written)
            check_jacobians(&chain, &x, &u, 1e-4, 1e-6);
        }
    }
}

#[test]
fn without_viscosity_or_torque_kinetic_energy_is_conserved() {
    let mut rng = Rng(7);
    for k in 1..=3 {
        let chain = random_chain(&mut rng, k, false);
        let n = 2 * k;
        let mut x: Vec<f64> = (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let u = vec![0.0; k];
        let e0 = chain.kinetic_energy(&x);
        let dt = 1e-4;
        let f = |x: &[f64]| {
            let mut out = vec![0.0; n];
            chain.derivative(x, &u, &mut out).unwrap();
            out
        };
        for _ in 0..2000 {
            // classical RK4
            let k1 = f(&x);
            let x2: Vec<f64> = x.iter().zip(&k1).map(|(a, b)| a + 0.5 * dt * b).collect();
            let k2 = f(&x2);
            let x3: Vec<f64> = x.iter().zip(&k2).map(|(a, b)| a + 0.5 * dt * b).collect();
            let k3 = f(&x3);
            let x4: Vec<f64> = x.iter().zip(&k3).map(|(a, b)| a + dt * b).collect();
            let k4 = f(&x4);
            for i in 0..n {
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        let e1 = chain.kinetic_energy(&x);
        assert!((e1 - e0).abs() <= 1e-9 * e0, "k = {k}: {e0} -> {e1}");
    }
}

#[test]
fn bad_chains_are_named() {
    let good = ChainParams::from_arm(&ArmParams::default());
    let cases: Vec<(ChainParams, &str)> = vec![
        (
            ChainParams {
                segments: vec![],
                viscosity: vec![],
                joint_range: vec![],
            },
            "segments",
        ),
        (
            ChainParams {
                segments: vec![good.segments[0]; 4],
                viscosity: vec![0.0; 16],
                joint_range: vec![(-1.0, 1.0); 4],
            },
            "segments",
        ),
        (
            ChainParams {
                segments: vec![
                    Segment {
                        mass: -1.0,
                        ..good.segments[0]
                    },
                    good.segments[1],
                ],
                ..good.clone()
            },
            "segment.mass",
        ),
        (
            ChainParams {
                segments: vec![
                    good.segments[0],
                    Segment {
                        inertia: 0.01,
                        ..good.segments[1]
                    },
                ],
                ..good.clone()
            },
            "segment 1",
        ),
        (
            ChainParams {
                viscosity: vec![0.0; 3],
                ..good.clone()
            },
            "viscosity",
        ),
        (
            ChainParams {
                viscosity: vec![f64::NAN; 4],
                ..good.clone()
            },
            "viscosity",
        ),
        (
            ChainParams {
                joint_range: vec![(0.0, 1.0), (1.0, 1.0)],
                ..good.clone()
            },
            "joint 1",
        ),
        (
            ChainParams {
                joint_range: vec![(0.0, 1.0)],
                ..good.clone()
            },
            "joint_range",
        ),
    ];
    for (params, what) in cases {
        let e = PlanarChain::new(params).unwrap_err();
        assert!(e.to_string().contains(what), "{what}: {e}");
    }
}

/// The chain's equations of motion written again, generic over dual
/// numbers (the kinetic energy's `H`, `W` and `c` of the module docs, with
/// a Gaussian elimination for `M θ̈ = r`): forward-mode derivatives of this
/// independent code must equal the hand-derived Jacobians to rounding.
fn generic_derivative<D: DualNum<Primitive = f64> + Copy>(
    p: &ChainParams,
    x: &[D],
    u: &[D],
) -> Vec<D> {
    let k = p.segments.len();
    let ell = |i: usize, q: usize| {
        if q < i {
            p.segments[q].length
        } else {
            p.segments[i].com
        }
    };
    let zero = D::from(0.0);
    let mut phi = vec![zero; k];
    let mut phid = vec![zero; k];
    for q in 0..k {
        phi[q] = x[..=q].iter().fold(zero, |s, v| s + *v);
        phid[q] = x[k..=k + q].iter().fold(zero, |s, v| s + *v);
    }
    let w = |a: usize, b: usize| -> f64 {
        (a.max(b)..k)
            .map(|i| p.segments[i].mass * ell(i, a) * ell(i, b))
            .sum()
    };
    // M_jl = Σ_{p ≥ j, q ≥ l} H_pq
    let h = |a: usize, b: usize| -> D {
        let diag = if a == b {
            p.segments[a].inertia_about_com()
        } else {
            0.0
        };
        (phi[a] - phi[b]).cos() * w(a, b) + diag
    };
    let mut m = vec![zero; k * k];
    for j in 0..k {
        for l in 0..k {
            for a in j..k {
                for b in l..k {
                    m[j * k + l] += h(a, b);
                }
            }
        }
    }
    let c: Vec<D> = (0..k)
        .map(|a| {
            (0..k).fold(zero, |s, b| {
                s + (phi[a] - phi[b]).sin() * phid[b] * phid[b] * w(a, b)
            })
        })
        .collect();
    let mut r: Vec<D> = (0..k)
        .map(|j| {
            let tc = c[j..].iter().fold(zero, |s, v| s + *v);
            let bw = (0..k).fold(zero, |s, l| s + x[k + l] * p.viscosity[j * k + l]);
            u[j] - bw - tc
        })
        .collect();
    // Gaussian elimination without pivoting (M is positive definite)
    for col in 0..k {
        for row in col + 1..k {
            let f = m[row * k + col] / m[col * k + col];
            for c2 in col..k {
                let v = m[col * k + c2];
                m[row * k + c2] -= f * v;
            }
            let v = r[col];
            r[row] -= f * v;
        }
    }
    let mut acc = vec![zero; k];
    for row in (0..k).rev() {
        let s = (row + 1..k).fold(r[row], |s, c2| s - m[row * k + c2] * acc[c2]);
        acc[row] = s / m[row * k + row];
    }
    x[k..2 * k].iter().copied().chain(acc).collect()
}

#[test]
fn jacobians_of_random_chains_match_dual_numbers() {
    let mut rng = Rng(21);
    for k in 1..=3 {
        for case in 0..20 {
            let chain = random_chain(&mut rng, k, case % 2 == 1);
            let n = 2 * k;
            let x: Vec<f64> = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let u: Vec<f64> = (0..k).map(|_| rng.uniform(-3.0, 3.0)).collect();
            let (mut fx, mut fu) = (vec![0.0; n * n], vec![0.0; n * k]);
            chain.jacobians(&x, &u, &mut fx, &mut fu).unwrap();
            for col in 0..n + k {
                let xd: Vec<Dual64> = (0..n)
                    .map(|i| Dual64::new(x[i], if i == col { 1.0 } else { 0.0 }))
                    .collect();
                let ud: Vec<Dual64> = (0..k)
                    .map(|i| Dual64::new(u[i], if n + i == col { 1.0 } else { 0.0 }))
                    .collect();
                let f = generic_derivative(chain.params(), &xd, &ud);
                for row in 0..n {
                    let exact = if col < n {
                        fx[row * n + col]
                    } else {
                        fu[row * k + col - n]
                    };
                    let dual = f[row].eps;
                    assert!(
                        (dual - exact).abs() <= 1e-11 * (1.0 + exact.abs()),
                        "k = {k}, case {case}, ({row}, {col}): exact {exact}, dual {dual}"
                    );
                }
                // the values agree too
                let mut value = vec![0.0; n];
                chain.derivative(&x, &u, &mut value).unwrap();
                for row in 0..n {
                    assert!((f[row].re - value[row]).abs() <= 1e-12 * (1.0 + value[row].abs()));
                }
            }
        }
    }
}

/// Second derivatives of `w · F` along the states only (the torques enter
/// linearly) agree with the core's default differences along every
/// direction: the state block to rounding, the mixed block to the
/// default's truncation error, the torque block zero; for random chains of
/// 1–3 segments and the paper's torque arm.
#[test]
fn second_derivatives_along_the_states_are_the_default_ones() {
    use biomech_models::{ArmParams, TorqueArm};
    use ilqr_core::Hessians;
    fn check(
        sys: &dyn ContinuousDynamics,
        d: &dyn ContinuousDynamics,
        x: &[f64],
        u: &[f64],
        w: &[f64],
    ) {
        let (n, m) = (x.len(), u.len());
        let blocks = |s: &dyn ContinuousDynamics| {
            let (mut xx, mut ux, mut uu) = (vec![0.0; n * n], vec![0.0; m * n], vec![0.0; m * m]);
            let out = Hessians {
                xx: &mut xx,
                ux: &mut ux,
                uu: &mut uu,
            };
            s.second_derivatives(x, u, w, out).unwrap();
            [xx, ux, uu]
        };
        let (ours, default) = (blocks(sys), blocks(d));
        let scale = default.iter().flatten().fold(1.0f64, |s, v| s.max(v.abs()));
        for (block, tol) in [(0, 1e-9), (1, 1e-6), (2, 1e-6)] {
            for (a, b) in ours[block].iter().zip(&default[block]) {
                assert!((a - b).abs() <= tol * scale, "block {block}: {a} vs {b}");
            }
        }
        assert!(ours[2].iter().all(|v| *v == 0.0));
    }
    let mut rng = Rng(31);
    for k in 1..=3 {
        for _ in 0..5 {
            let chain = random_chain(&mut rng, k, true);
            let x: Vec<f64> = (0..2 * k).map(|_| rng.uniform(-1.5, 1.5)).collect();
            let u: Vec<f64> = (0..k).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let w: Vec<f64> = (0..2 * k).map(|_| rng.uniform(-1.0, 1.0)).collect();
            check(&chain, &common::DefaultSecond(&chain), &x, &u, &w);
        }
    }
    let arm = TorqueArm::new(ArmParams::default()).unwrap();
    check(
        &arm,
        &common::DefaultSecond(&arm),
        &[0.3, 1.2, 0.4, -0.7],
        &[0.2, -0.1],
        &[0.5, -0.3, 0.8, 0.1],
    );
}
