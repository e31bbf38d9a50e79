#![allow(clippy::needless_range_loop)]
//! `ilqr_core::sensitivity` against independent references: on random LQ
//! problems (affine dynamics, dense weights) the JVP and the VJP against the
//! closed-form derivative of the dense KKT solution (the KKT matrix and its
//! right-hand side differentiated by hand, one parameter at a time) and
//! against central differences of full re-solves; the JVP's cost against
//! differences of the optimal cost; `⟨ū, J v⟩ = ⟨Jᵀ ū, v⟩`; a bounded problem
//! (controls held on their bounds) against re-solves; the typed errors.

use ilqr_core::sensitivity::{Block, FiniteDifferences, Parameters, Sensitivity};
use ilqr_core::{
    solve, Bounds, Cost, Error, LinearDynamics, ModelResult, Options, Problem, QuadraticCost,
    Solution, Status,
};
use nalgebra::{DMatrix, DVector};

use crate::common::{random_psd, row_major, Rng};

/// A random LQ problem, all its parameters.
#[derive(Clone, Debug)]
struct Case {
    n: usize,
    m: usize,
    horizon: usize,
    dt: f64,
    x0: Vec<f64>,
    q: Vec<f64>,
    r: Vec<f64>,
    qf: Vec<f64>,
    target: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
}

/// The parameters in the order of the gradients: x0, Q, R, Qf, x_target, A, B, c.
const ORDER: [&str; 8] = ["x0", "Q", "R", "Qf", "x_target", "A", "B", "c"];

impl Case {
    fn random(seed: u64, n: usize, m: usize, horizon: usize) -> Self {
        let mut rng = Rng::new(seed);
        let mut a = row_major(
            &(DMatrix::from_row_slice(n, n, &rng.vec(n * n, -1.0, 1.0))
                * (0.4 / (n as f64).sqrt())
                + DMatrix::identity(n, n) * 0.9),
        );
        a.iter_mut().for_each(|v| *v = (*v * 1e6).round() / 1e6);
        Case {
            n,
            m,
            horizon,
            dt: 0.1,
            x0: rng.vec(n, -1.0, 1.0),
            q: random_psd(&mut rng, n, 0.5, 0.2),
            r: random_psd(&mut rng, m, 0.1, 0.05),
            qf: random_psd(&mut rng, n, 1.0, 0.3),
            target: rng.vec(n, -1.0, 1.0),
            a,
            b: rng.vec(n * m, -1.0, 1.0),
            c: rng.vec(n, -0.2, 0.2),
        }
    }

    fn blocks(&self) -> Vec<&Vec<f64>> {
        vec![
            &self.x0,
            &self.q,
            &self.r,
            &self.qf,
            &self.target,
            &self.a,
            &self.b,
            &self.c,
        ]
    }

    fn params(&self) -> Vec<f64> {
        self.blocks().into_iter().flatten().copied().collect()
    }

    fn with_params(&self, p: &[f64]) -> Self {
        let mut out = self.clone();
        let mut at = 0;
        for v in [
            &mut out.x0,
            &mut out.q,
            &mut out.r,
            &mut out.qf,
            &mut out.target,
            &mut out.a,
            &mut out.b,
            &mut out.c,
        ] {
            let len = v.len();
            v.copy_from_slice(&p[at..at + len]);
            at += len;
        }
        out
    }

    /// `(name, start, len)` of each block in the parameter vector.
    fn layout(&self) -> Vec<(&'static str, usize, usize)> {
        let mut at = 0;
        ORDER
            .iter()
            .zip(self.blocks())
            .map(|(name, v)| {
                at += v.len();
                (*name, at - v.len(), v.len())
            })
            .collect()
    }

    fn problem(&self) -> Problem<LinearDynamics, QuadraticCost> {
        let dynamics = LinearDynamics::new(self.a.clone(), self.b.clone(), self.n, self.m)
            .unwrap()
            .with_offset(self.c.clone())
            .unwrap();
        let cost = QuadraticCost::new(
            self.q.clone(),
            self.r.clone(),
            self.qf.clone(),
            self.target.clone(),
            self.dt,
        )
        .unwrap();
        Problem::new(dynamics, cost, self.x0.clone(), self.horizon).unwrap()
    }

    /// The number of unknowns `z = (x_0..=x_N, u_0..u_{N−1})`.
    fn z_len(&self) -> usize {
        (self.horizon + 1) * self.n + self.horizon * self.m
    }

    /// The dense KKT system `[H Cᵀ; C 0] (z, ν) = (−g, d)` of the problem:
    /// the cost `½ zᵀ H z + gᵀ z` (weights symmetrised, as the cost reads
    /// them), the constraints `x_0 = x0`, `x_{k+1} − A x_k − B u_k = c`.
    fn kkt(&self) -> (DMatrix<f64>, DVector<f64>) {
        let (n, m, big_n) = (self.n, self.m, self.horizon);
        let nz = self.z_len();
        let nc = (big_n + 1) * n;
        let sym = |v: &[f64], r: usize| {
            let w = DMatrix::from_row_slice(r, r, v);
            (&w + w.transpose()) * 0.5
        };
        let (q, r, qf) = (sym(&self.q, n), sym(&self.r, m), sym(&self.qf, n));
        let t = DVector::from_column_slice(&self.target);
        let (a, b) = (
            DMatrix::from_row_slice(n, n, &self.a),
            DMatrix::from_row_slice(n, m, &self.b),
        );
        let mut k = DMatrix::zeros(nz + nc, nz + nc);
        let mut rhs = DVector::zeros(nz + nc);
        let xi = |k: usize| k * n;
        let ui = |k: usize| (big_n + 1) * n + k * m;
        for j in 0..=big_n {
            let (w, s) = if j < big_n { (&q, self.dt) } else { (&qf, 1.0) };
            k.view_mut((xi(j), xi(j)), (n, n)).copy_from(&(w * s));
            rhs.rows_mut(xi(j), n).copy_from(&(w * &t * s));
        }
        for j in 0..big_n {
            k.view_mut((ui(j), ui(j)), (m, m))
                .copy_from(&(&r * self.dt));
        }
        // constraint rows
        for i in 0..n {
            k[(nz + i, xi(0) + i)] = -1.0;
            rhs[nz + i] = -self.x0[i];
        }
        for j in 0..big_n {
            let row = nz + (j + 1) * n;
            k.view_mut((row, xi(j)), (n, n)).copy_from(&a);
            k.view_mut((row, ui(j)), (n, m)).copy_from(&b);
            for i in 0..n {
                k[(row + i, xi(j + 1) + i)] = -1.0;
                rhs[row + i] = -self.c[i];
            }
        }
        // symmetric: the constraint columns
        for i in nz..nz + nc {
            for j in 0..nz {
                k[(j, i)] = k[(i, j)];
            }
        }
        (k, rhs)
    }

    /// The dense solution `w = (z, ν)`.
    fn dense_solution(&self) -> DVector<f64> {
        let (k, rhs) = self.kkt();
        k.lu().solve(&rhs).unwrap()
    }

    /// The closed-form Jacobian `dz/dp` (z_len × P): the KKT system is
    /// affine in each single parameter, so `dw = K⁻¹ (d rhs − dK w)` with
    /// `dK`, `d rhs` the exact changes for a unit change of that parameter.
    fn dense_jacobian(&self) -> DMatrix<f64> {
        let p = self.params();
        let (k, rhs) = self.kkt();
        let lu = k.clone().lu();
        let w = lu.solve(&rhs).unwrap();
        let mut jac = DMatrix::zeros(self.z_len(), p.len());
        // a parameter and its derivative: Q's entries enter as (E_ij + E_ji)/2
        for j in 0..p.len() {
            let mut pj = p.clone();
            pj[j] += 1.0;
            let (k1, rhs1) = self.with_params(&pj).kkt();
            // Q x_target is bilinear: the unit change is exact only for one
            // factor at a time, which is what a single parameter is
            let d = (&rhs1 - &rhs) - (&k1 - &k) * &w;
            let dw = lu.solve(&d).unwrap();
            jac.column_mut(j).copy_from(&dw.rows(0, self.z_len()));
        }
        jac
    }

    /// The solve's trajectory z and cost.
    fn solve(&self) -> (Vec<f64>, f64, Solution) {
        let problem = self.problem();
        let s = solve(&problem, None, &options()).unwrap();
        assert!(s.status.is_converged(), "{:?}", s.status);
        let mut z = s.states.clone();
        z.extend_from_slice(&s.controls);
        (z, s.cost, s)
    }
}

fn options() -> Options {
    Options {
        cost_tol: 1e-14,
        ..Options::default()
    }
}

/// The library's gradient for the weights `z_bar` on z and `cost_bar`, in
/// the order of [`ORDER`].
fn library_vjp(case: &Case, z_bar: &[f64], cost_bar: f64) -> Vec<f64> {
    let problem = case.problem();
    let (_, _, s) = case.solve();
    let sens = Sensitivity::new(&problem, &s).unwrap();
    let split = (case.horizon + 1) * case.n;
    let adjoint = sens
        .vjp(Some(&z_bar[..split]), Some(&z_bar[split..]), cost_bar)
        .unwrap();
    let mut grad = adjoint.x0().to_vec();
    grad.extend(sens.gradient(&problem.cost, &adjoint).unwrap());
    grad.extend(sens.gradient(&problem.dynamics, &adjoint).unwrap());
    grad
}

/// The library's JVP `(dz, dJ*)` for the tangent `v` (in the order of [`ORDER`]).
fn library_jvp(case: &Case, v: &[f64]) -> (Vec<f64>, f64) {
    let problem = case.problem();
    let (_, _, s) = case.solve();
    let sens = Sensitivity::new(&problem, &s).unwrap();
    let layout = case.layout();
    let mut terms = sens.tangent_terms();
    terms.dx0.copy_from_slice(&v[..case.n]);
    let cost_len: usize = layout[1..5].iter().map(|l| l.2).sum();
    let (cost_v, dyn_v) = v[case.n..].split_at(cost_len);
    problem.cost.jvp(&sens, cost_v, &mut terms).unwrap();
    problem.dynamics.jvp(&sens, dyn_v, &mut terms).unwrap();
    let t = sens.jvp(&terms).unwrap();
    let mut dz = t.dx;
    dz.extend(t.du);
    (dz, t.cost)
}

/// Central differences of re-solves in direction `v`: `(dz, dJ*)`.
fn resolve_differences(case: &Case, v: &[f64], h: f64) -> (Vec<f64>, f64) {
    let p = case.params();
    let at = |s: f64| {
        let ps: Vec<f64> = p.iter().zip(v).map(|(p, v)| p + s * h * v).collect();
        case.with_params(&ps).solve()
    };
    let (zp, jp, _) = at(1.0);
    let (zm, jm, _) = at(-1.0);
    let dz = zp
        .iter()
        .zip(&zm)
        .map(|(a, b)| (a - b) / (2.0 * h))
        .collect();
    (dz, (jp - jm) / (2.0 * h))
}

/// The symmetric unit direction of parameter `j`: for an off-diagonal
/// weight entry (i, l), half of (i, l) and half of (l, i).
fn unit(case: &Case, j: usize) -> Vec<f64> {
    let mut v = vec![0.0; case.params().len()];
    for (name, start, len) in case.layout() {
        if (start..start + len).contains(&j) && matches!(name, "Q" | "R" | "Qf") {
            let side = (len as f64).sqrt() as usize;
            let (i, l) = ((j - start) / side, (j - start) % side);
            v[start + i * side + l] += 0.5;
            v[start + l * side + i] += 0.5;
            return v;
        }
    }
    v[j] = 1.0;
    v
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |s, x| s.max(x.abs()))
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0f64, |s, (x, y)| s.max((x - y).abs()));
    diff / max_abs(b).max(1e-300)
}

const SHAPES: [(u64, usize, usize, usize); 4] =
    [(1, 1, 1, 3), (2, 2, 1, 6), (3, 3, 2, 8), (4, 4, 3, 10)];

#[test]
fn jvp_equals_the_closed_form_derivative_of_the_kkt_solution() {
    for (seed, n, m, horizon) in SHAPES {
        let case = Case::random(seed, n, m, horizon);
        let (z, _, _) = case.solve();
        let w = case.dense_solution();
        assert!(
            rel(&z, &w.as_slice()[..case.z_len()]) < 1e-11,
            "seed {seed}: the solve"
        );
        let jac = case.dense_jacobian();
        for j in 0..case.params().len() {
            let (dz, _) = library_jvp(&case, &unit(&case, j));
            let reference: Vec<f64> = jac.column(j).iter().copied().collect();
            let err = rel(&dz, &reference);
            assert!(
                err < 1e-10,
                "seed {seed}, parameter {j}: relative error {err:e}"
            );
        }
    }
}

#[test]
fn vjp_equals_the_closed_form_derivative_of_the_kkt_solution() {
    for (seed, n, m, horizon) in SHAPES {
        let case = Case::random(seed, n, m, horizon);
        let jac = case.dense_jacobian();
        let mut rng = Rng::new(seed + 100);
        let z_bar = rng.vec(case.z_len(), -1.0, 1.0);
        let grad = library_vjp(&case, &z_bar, 0.0);
        let reference: Vec<f64> = (jac.transpose() * DVector::from_column_slice(&z_bar))
            .iter()
            .copied()
            .collect();
        for (name, start, len) in case.layout() {
            let err = rel(&grad[start..start + len], &reference[start..start + len]);
            assert!(err < 1e-10, "seed {seed}, {name}: relative error {err:e}");
        }
    }
}

#[test]
fn jvp_and_vjp_equal_central_differences_of_re_solves() {
    for (seed, n, m, horizon) in SHAPES {
        let case = Case::random(seed, n, m, horizon);
        let mut rng = Rng::new(seed + 200);
        let z_bar = rng.vec(case.z_len(), -1.0, 1.0);
        let cost_bar = 0.7;
        let grad = library_vjp(&case, &z_bar, cost_bar);
        for j in 0..case.params().len() {
            let v = unit(&case, j);
            let (fd_dz, fd_cost) = resolve_differences(&case, &v, 1e-5);
            let (dz, cost) = library_jvp(&case, &v);
            let err = rel(&dz, &fd_dz);
            assert!(
                err < 1e-6,
                "seed {seed}, parameter {j}: JVP vs re-solves {err:e}"
            );
            let cost_err = (cost - fd_cost).abs() / fd_cost.abs().max(1e-3);
            assert!(
                cost_err < 1e-6,
                "seed {seed}, parameter {j}: dJ* {cost} vs {fd_cost}"
            );
            // the VJP's entry j (symmetric directions: the mean of (i, l), (l, i))
            let vjp_j: f64 = grad.iter().zip(&v).map(|(g, v)| g * v).sum();
            let fd_j =
                z_bar.iter().zip(&fd_dz).map(|(a, b)| a * b).sum::<f64>() + cost_bar * fd_cost;
            let scale = fd_j.abs().max(max_abs(&fd_dz)).max(1e-3);
            assert!(
                (vjp_j - fd_j).abs() < 1e-6 * scale,
                "seed {seed}, parameter {j}: VJP {vjp_j} vs re-solves {fd_j}"
            );
        }
    }
}

#[test]
fn jvp_and_vjp_are_adjoint() {
    for (seed, n, m, horizon) in SHAPES {
        let case = Case::random(seed, n, m, horizon);
        let mut rng = Rng::new(seed + 300);
        let z_bar = rng.vec(case.z_len(), -1.0, 1.0);
        let mut v = rng.vec(case.params().len(), -1.0, 1.0);
        // symmetric weight directions
        for (name, start, len) in case.layout() {
            if matches!(name, "Q" | "R" | "Qf") {
                let side = (len as f64).sqrt() as usize;
                for i in 0..side {
                    for l in 0..i {
                        v[start + i * side + l] = v[start + l * side + i];
                    }
                }
            }
        }
        let cost_bar = -1.3;
        let grad = library_vjp(&case, &z_bar, cost_bar);
        let (dz, dcost) = library_jvp(&case, &v);
        let lhs: f64 = z_bar.iter().zip(&dz).map(|(a, b)| a * b).sum::<f64>() + cost_bar * dcost;
        let rhs: f64 = grad.iter().zip(&v).map(|(a, b)| a * b).sum();
        assert!(
            (lhs - rhs).abs() < 1e-11 * lhs.abs().max(1.0),
            "seed {seed}: ⟨z̄, J v⟩ = {lhs}, ⟨Jᵀ z̄, v⟩ = {rhs}"
        );
    }
}

#[test]
fn time_varying_dynamics_and_a_tracking_reference() {
    // per-step A, B, c and a reference x_ref, u_ref: JVP vs re-solves in a
    // random direction of all of them, and the VJP in the same direction
    let (n, m, horizon) = (2, 1, 5);
    let mut rng = Rng::new(77);
    let a: Vec<f64> = (0..horizon)
        .flat_map(|_| {
            let d = rng.vec(4, -0.1, 0.1);
            vec![1.0 + d[0], 0.1 + d[1], d[2], 0.95 + d[3]]
        })
        .collect();
    let b = rng.vec(horizon * n * m, -1.0, 1.0);
    let c = rng.vec(horizon * n, -0.1, 0.1);
    let x_ref = rng.vec((horizon + 1) * n, -1.0, 1.0);
    let u_ref = rng.vec(horizon * m, -1.0, 1.0);
    let (q, r, qf) = (
        vec![1.0, 0.2, 0.2, 0.5],
        vec![0.3],
        vec![2.0, 0.0, 0.0, 1.0],
    );
    let x0 = vec![0.3, -0.2];
    let build = |p: &[f64]| {
        let (a, rest) = p.split_at(a.len());
        let (b, rest) = rest.split_at(b.len());
        let (c, rest) = rest.split_at(c.len());
        let (xr, ur) = rest.split_at(x_ref.len());
        let dynamics = LinearDynamics::new(a.to_vec(), b.to_vec(), n, m)
            .unwrap()
            .with_offset(c.to_vec())
            .unwrap();
        let cost = QuadraticCost::new(q.clone(), r.clone(), qf.clone(), vec![0.0; n], 0.1)
            .unwrap()
            .with_reference(xr.to_vec(), ur.to_vec())
            .unwrap();
        Problem::new(dynamics, cost, x0.clone(), horizon).unwrap()
    };
    let p: Vec<f64> = [&a, &b, &c, &x_ref, &u_ref]
        .into_iter()
        .flatten()
        .copied()
        .collect();
    let problem = build(&p);
    let blocks: Vec<String> = problem.cost.blocks().into_iter().map(|b| b.name).collect();
    assert_eq!(blocks, ["Q", "R", "Qf", "x_ref", "u_ref"]);
    let s = solve(&problem, None, &options()).unwrap();
    let sens = Sensitivity::new(&problem, &s).unwrap();
    let v = rng.vec(p.len(), -1.0, 1.0);
    let dyn_len = a.len() + b.len() + c.len();
    // the cost's tangent: zero weights, then the reference
    let mut cost_v = vec![0.0; n * n + m * m + n * n];
    cost_v.extend_from_slice(&v[dyn_len..]);
    let mut terms = sens.tangent_terms();
    problem
        .dynamics
        .jvp(&sens, &v[..dyn_len], &mut terms)
        .unwrap();
    problem.cost.jvp(&sens, &cost_v, &mut terms).unwrap();
    let t = sens.jvp(&terms).unwrap();
    let h = 1e-5;
    let resolve = |s: f64| {
        let ps: Vec<f64> = p.iter().zip(&v).map(|(p, v)| p + s * h * v).collect();
        let pr = build(&ps);
        solve(&pr, None, &options()).unwrap()
    };
    let (plus, minus) = (resolve(1.0), resolve(-1.0));
    let fd: Vec<f64> = plus
        .states
        .iter()
        .zip(&minus.states)
        .map(|(a, b)| (a - b) / (2.0 * h))
        .collect();
    assert!(rel(&t.dx, &fd) < 1e-6, "{:e}", rel(&t.dx, &fd));
    let fd_cost = (plus.cost - minus.cost) / (2.0 * h);
    assert!((t.cost - fd_cost).abs() < 1e-6 * fd_cost.abs().max(1.0));
    // the VJP of the final state in the same direction
    let mut x_bar = vec![0.0; (horizon + 1) * n];
    x_bar[horizon * n] = 1.0;
    let adjoint = sens.vjp(Some(&x_bar), None, 0.5).unwrap();
    let mut g = sens.gradient(&problem.dynamics, &adjoint).unwrap();
    g.extend(sens.gradient(&problem.cost, &adjoint).unwrap()[n * n + m * m + n * n..].iter());
    let lhs: f64 = g.iter().zip(&v).map(|(a, b)| a * b).sum();
    let rhs = t.dx[horizon * n] + 0.5 * t.cost;
    assert!(
        (lhs - rhs).abs() < 1e-11 * rhs.abs().max(1.0),
        "{lhs} vs {rhs}"
    );
}

#[test]
fn finite_differences_of_a_parametric_model_equal_the_exact_gradient() {
    let case = Case::random(5, 3, 2, 8);
    let problem = case.problem();
    let (_, _, s) = case.solve();
    let sens = Sensitivity::new(&problem, &s).unwrap();
    let (n, m) = (case.n, case.m);
    let build = |p: &[f64]| {
        LinearDynamics::new(p[..n * n].to_vec(), p[n * n..n * n + n * m].to_vec(), n, m)?
            .with_offset(p[n * n + n * m..].to_vec())
    };
    let mut p = case.a.clone();
    p.extend_from_slice(&case.b);
    p.extend_from_slice(&case.c);
    let blocks = vec![
        Block::new("A", &[n, n]),
        Block::new("B", &[n, m]),
        Block::new("c", &[n]),
    ];
    let by_differences = FiniteDifferences::new(blocks, p.clone(), build).unwrap();
    let mut rng = Rng::new(9);
    let z_bar = rng.vec(case.z_len(), -1.0, 1.0);
    let split = (case.horizon + 1) * n;
    let adjoint = sens
        .vjp(Some(&z_bar[..split]), Some(&z_bar[split..]), 0.3)
        .unwrap();
    let exact = sens.gradient(&problem.dynamics, &adjoint).unwrap();
    let approx = sens.gradient(&by_differences, &adjoint).unwrap();
    assert!(rel(&approx, &exact) < 1e-8, "{:e}", rel(&approx, &exact));
    let v = rng.vec(p.len(), -1.0, 1.0);
    let (mut exact_terms, mut approx_terms) = (sens.tangent_terms(), sens.tangent_terms());
    problem.dynamics.jvp(&sens, &v, &mut exact_terms).unwrap();
    by_differences.jvp(&sens, &v, &mut approx_terms).unwrap();
    let (te, ta) = (
        sens.jvp(&exact_terms).unwrap(),
        sens.jvp(&approx_terms).unwrap(),
    );
    assert!(rel(&ta.dx, &te.dx) < 1e-8 && rel(&ta.du, &te.du) < 1e-8);
    assert!((ta.cost - te.cost).abs() < 1e-8 * te.cost.abs().max(1.0));
    // the blocks B and c only: the same entries of the same gradient
    let only = FiniteDifferences::new(
        by_differences.blocks(),
        by_differences.params().to_vec(),
        build,
    )
    .unwrap()
    .only(&["c", "B"])
    .unwrap();
    let names: Vec<_> = only.blocks().into_iter().map(|b| b.name).collect();
    assert_eq!(names, ["B", "c"], "in the blocks' order");
    assert_eq!(only.params(), &p[n * n..]);
    let some = sens.gradient(&only, &adjoint).unwrap();
    assert_eq!(
        some,
        sens.gradient(&by_differences, &adjoint).unwrap()[n * n..]
    );
    let err = by_differences.only(&["A", "C"]).unwrap_err().to_string();
    assert!(
        err.contains("\"C\"") && err.contains("\"A\", \"B\", \"c\""),
        "{err}"
    );
}

#[test]
fn controls_on_their_bounds_are_held() {
    // a reach whose first controls saturate: derivatives with the active
    // set held against re-solves (small changes keep the active set)
    let mut case = Case::random(3, 3, 2, 8);
    case.x0 = vec![2.0, -2.0, 1.5];
    let bounds = Bounds::new(vec![-0.6, -0.6], vec![0.6, 0.6]).unwrap();
    let solve_bounded = |c: &Case| {
        let problem = c.problem().with_bounds(bounds.clone()).unwrap();
        let s = solve(&problem, None, &options()).unwrap();
        assert!(s.status.is_converged(), "{:?}", s.status);
        (problem, s)
    };
    let (problem, s) = solve_bounded(&case);
    let sens = Sensitivity::new(&problem, &s).unwrap();
    let held: usize = (0..case.horizon)
        .map(|k| (0..case.m).filter(|&i| sens.is_held(k, i)).count())
        .sum();
    assert!(held > 0 && held < case.horizon * case.m, "{held} held");
    let h = 1e-6;
    for j in [0, 1, 2, 4, 12, 16, 20, 30] {
        let v = unit(&case, j);
        let p = case.params();
        let at = |sign: f64| {
            let ps: Vec<f64> = p.iter().zip(&v).map(|(p, v)| p + sign * h * v).collect();
            solve_bounded(&case.with_params(&ps)).1
        };
        let (plus, minus) = (at(1.0), at(-1.0));
        let fd: Vec<f64> = plus
            .controls
            .iter()
            .zip(&minus.controls)
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect();
        let mut terms = sens.tangent_terms();
        terms.dx0.copy_from_slice(&v[..case.n]);
        let layout = case.layout();
        let cost_len: usize = layout[1..5].iter().map(|l| l.2).sum();
        let (cost_v, dyn_v) = v[case.n..].split_at(cost_len);
        problem.cost.jvp(&sens, cost_v, &mut terms).unwrap();
        problem.dynamics.jvp(&sens, dyn_v, &mut terms).unwrap();
        let t = sens.jvp(&terms).unwrap();
        let err = rel(&t.du, &fd);
        assert!(err < 1e-5, "parameter {j}: {err:e}");
        for k in 0..case.horizon {
            for i in 0..case.m {
                if sens.is_held(k, i) {
                    assert_eq!(t.du[k * case.m + i], 0.0);
                }
            }
        }
    }
}

#[test]
fn a_solution_that_has_not_converged_is_an_error() {
    let case = Case::random(2, 2, 1, 6);
    let problem = case.problem();
    let (_, _, mut s) = case.solve();
    for status in Status::ALL {
        s.status = status;
        match Sensitivity::new(&problem, &s) {
            Ok(_) => assert!(status.is_converged()),
            Err(e @ Error::NotConverged { status: got, .. }) => {
                assert!(!status.is_converged());
                assert_eq!(got.parse::<Status>().unwrap(), status);
                assert!(e.to_string().contains(status.name()), "{e}");
            }
            Err(e) => panic!("{status:?}: {e}"),
        }
    }
    // a solution of another problem
    let other = Case::random(2, 2, 1, 7).problem();
    s.status = Status::ConvergedCost;
    assert!(matches!(
        Sensitivity::new(&other, &s),
        Err(Error::Invalid {
            what: "solution",
            ..
        })
    ));
}

/// `l = −½ u² + ¼ u⁴` per step and no terminal cost: `u = 0` is a
/// stationary point and a maximum.
struct DoubleWell;
impl Cost for DoubleWell {
    fn running(&self, _x: &[f64], u: &[f64], _k: usize) -> ModelResult<f64> {
        Ok(-0.5 * u[0] * u[0] + 0.25 * u[0].powi(4))
    }
    fn terminal(&self, _x: &[f64]) -> ModelResult<f64> {
        Ok(0.0)
    }
}

#[test]
fn a_stationary_point_that_is_not_a_minimum_is_an_error() {
    let dynamics = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1).unwrap();
    let problem = Problem::new(dynamics, DoubleWell, vec![0.0], 3).unwrap();
    let mut s = solve(&problem, Some(&[0.0; 3]), &Options::default()).unwrap();
    s.status = Status::ConvergedGradient;
    match Sensitivity::new(&problem, &s) {
        Err(e @ Error::NotMinimum { knot: 2 }) => {
            assert!(e.to_string().contains("strict local minimum"), "{e}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_weights_are_named_errors() {
    let case = Case::random(2, 2, 1, 6);
    let problem = case.problem();
    let (_, _, s) = case.solve();
    let sens = Sensitivity::new(&problem, &s).unwrap();
    assert!(matches!(
        sens.vjp(Some(&[1.0; 3]), None, 0.0),
        Err(Error::Dimension { what: "x_bar", .. })
    ));
    assert!(matches!(
        sens.vjp(None, Some(&[f64::NAN; 6]), 0.0),
        Err(Error::NonFinite { what: "u_bar", .. })
    ));
    assert!(matches!(
        sens.vjp(None, None, f64::INFINITY),
        Err(Error::NonFinite {
            what: "cost_bar",
            ..
        })
    ));
    let mut terms = sens.tangent_terms();
    assert!(matches!(
        problem.cost.jvp(&sens, &[0.0; 2], &mut terms),
        Err(Error::Dimension { what: "dp", .. })
    ));
}

#[test]
fn a_loss_minimised_through_the_solve_recovers_the_problem() {
    // the optimal trajectory of a random LQ problem is recorded; from x0, A,
    // B, c, Q and R perturbed (Qf and the target kept: they fix the weights'
    // scale), Gauss-Newton on ½ |z(p) − z_recorded|² with the JVP's Jacobian
    // (its gradient Jᵀ r checked against the VJP's) finds them again
    let truth = Case::random(21, 2, 1, 12);
    let (recorded, _, _) = truth.solve();
    let p_true = truth.params();
    // the directions of the free parameters: one per entry, one per pair of
    // symmetric weight entries (the upper triangle)
    let mut directions = Vec::new();
    for (name, start, len) in truth.layout() {
        let side = (len as f64).sqrt() as usize;
        for j in start..start + len {
            let upper = (j - start) / side.max(1) <= (j - start) % side.max(1);
            match name {
                "x0" | "A" | "B" | "c" => directions.push(unit(&truth, j)),
                "Q" | "R" if upper => directions.push(unit(&truth, j)),
                _ => {}
            }
        }
    }
    let mut rng = Rng::new(22);
    let mut p = p_true.clone();
    for d in &directions {
        let delta = 0.05 * rng.uniform(-1.0, 1.0);
        for (pi, di) in p.iter_mut().zip(d) {
            *pi += delta * di;
        }
    }
    let residual = |p: &[f64]| {
        let (z, _, _) = truth.with_params(p).solve();
        z.iter()
            .zip(&recorded)
            .map(|(a, b)| a - b)
            .collect::<Vec<f64>>()
    };
    let half_square = |r: &[f64]| 0.5 * r.iter().map(|v| v * v).sum::<f64>();
    let mut r = residual(&p);
    let start = half_square(&r);
    let mut iterations = 0;
    while half_square(&r) > 1e-28 && iterations < 30 {
        iterations += 1;
        let case = truth.with_params(&p);
        let columns: Vec<Vec<f64>> = directions.iter().map(|d| library_jvp(&case, d).0).collect();
        let jac = DMatrix::from_fn(r.len(), columns.len(), |i, j| columns[j][i]);
        let rv = DVector::from_column_slice(&r);
        let jtr = jac.transpose() * &rv;
        // the VJP's gradient along each direction is Jᵀ r
        let vjp = library_vjp(&case, &r, 0.0);
        let along: Vec<f64> = directions
            .iter()
            .map(|d| d.iter().zip(&vjp).map(|(a, b)| a * b).sum())
            .collect();
        assert!(rel(&along, jtr.as_slice()) < 1e-8, "iteration {iterations}");
        let step = (jac.transpose() * &jac).lu().solve(&jtr).unwrap();
        for (d, s) in directions.iter().zip(step.iter()) {
            for (pi, di) in p.iter_mut().zip(d) {
                *pi -= s * di;
            }
        }
        r = residual(&p);
    }
    let err = p
        .iter()
        .zip(&p_true)
        .fold(0.0f64, |s, (a, b)| s.max((a - b).abs()));
    assert!(
        err < 1e-8,
        "after {iterations} iterations: loss {:e} (from {start:e}), parameter error {err:e}",
        half_square(&r)
    );
}
