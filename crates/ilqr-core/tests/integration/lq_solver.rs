#![allow(clippy::needless_range_loop)]
//! `ilqr_core::lq`, the LQ solver every method's direction comes from,
//! against independent dense references: the KKT system of the whole
//! problem (states and controls as unknowns, the dynamics as equality
//! constraints) and, with bounds, the condensed box-constrained QP solved by
//! accelerated projected gradient and polished on its active set. Random
//! problems with every term (affine dynamics, cross terms, linear terms,
//! time-varying data), singular `Q`, rank-deficient `B`, and the sizes of
//! the fixed-size kernels and of faer's blocked solves.

use ilqr_core::lq::{self, ControlBox, Lq, Policy, ValueFunction, Workspace};
use ilqr_core::Error;
use nalgebra::{DMatrix, DVector};

use crate::common;

use common::{row_major, Rng};

fn matrix(rng: &mut Rng, r: usize, c: usize, scale: f64) -> DMatrix<f64> {
    DMatrix::from_row_slice(r, c, &rng.vec(r * c, -scale, scale))
}

/// What a random problem has.
#[derive(Clone, Copy, Debug)]
struct Shape {
    n: usize,
    m: usize,
    horizon: usize,
    /// affine term, cross term and linear terms
    full: bool,
    /// Q of rank below n (every knot and the terminal one)
    singular_q: bool,
    /// B of rank 1
    rank_one_b: bool,
}

/// An LQ problem's data, owned.
struct Data {
    s: Shape,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    lxx: Vec<f64>,
    luu: Vec<f64>,
    lux: Vec<f64>,
    lx: Vec<f64>,
    lu: Vec<f64>,
}

impl Data {
    fn random(rng: &mut Rng, s: Shape) -> Self {
        let (n, m, big_n) = (s.n, s.m, s.horizon);
        let mut d = Data {
            s,
            a: vec![],
            b: vec![],
            c: vec![],
            lxx: vec![],
            luu: vec![],
            lux: vec![],
            lx: vec![],
            lu: vec![],
        };
        for k in 0..=big_n {
            // the stage Hessian W = MᵀM ⪰ 0 over (x, u), R made definite
            let rank = if s.singular_q { n.div_ceil(2) } else { n + m };
            let mm = matrix(rng, rank, n + m, 1.0);
            let mut w = mm.transpose() * &mm;
            if !s.singular_q {
                for i in 0..n {
                    w[(i, i)] += 0.1;
                }
            }
            for i in n..n + m {
                w[(i, i)] += 0.5;
            }
            let q = w.view((0, 0), (n, n)).into_owned();
            d.lxx.extend(row_major(&q));
            d.lx.extend(rng.vec(n, -1.0, 1.0));
            if k == big_n {
                break;
            }
            let r = w.view((n, n), (m, m)).into_owned();
            let cross = if s.full {
                w.view((n, 0), (m, n)).into_owned()
            } else {
                DMatrix::zeros(m, n)
            };
            d.luu.extend(row_major(&r));
            d.lux.extend(row_major(&cross));
            d.lu.extend(rng.vec(m, -1.0, 1.0));
            // A near the identity (a stable-ish discretisation), B random
            let a = DMatrix::identity(n, n) + matrix(rng, n, n, 0.3 / n as f64);
            let b = if s.rank_one_b {
                matrix(rng, n, 1, 1.0) * matrix(rng, 1, m, 1.0)
            } else {
                matrix(rng, n, m, 1.0)
            };
            d.a.extend(row_major(&a));
            d.b.extend(row_major(&b));
            d.c.extend(rng.vec(n, -0.2, 0.2));
        }
        d
    }

    fn lq(&self) -> Lq<'_> {
        let s = self.s;
        let p = Lq::new(s.n, s.m, s.horizon, &self.a, &self.b, &self.lxx, &self.luu);
        if s.full {
            p.with_affine(&self.c)
                .with_cross(&self.lux)
                .with_linear(Some(&self.lx), Some(&self.lu))
        } else {
            // the form ILQR hands over: linear and cross terms, no affine one
            p.with_cross(&self.lux)
                .with_linear(Some(&self.lx), Some(&self.lu))
        }
    }

    fn mat(&self, v: &[f64], k: usize, r: usize, c: usize) -> DMatrix<f64> {
        DMatrix::from_row_slice(r, c, &v[k * r * c..(k + 1) * r * c])
    }

    /// The whole problem in z = (x_1 … x_N, u_0 … u_{N−1}):
    /// `½ zᵀ H z + gᵀ z` subject to `C z = d`.
    fn dense(&self, dx0: &[f64]) -> (DMatrix<f64>, DVector<f64>, DMatrix<f64>, DVector<f64>) {
        let Shape { n, m, horizon, .. } = self.s;
        let (nx, nu) = (horizon * n, horizon * m);
        let xi = |k: usize| (k - 1) * n; // x_k, k ≥ 1
        let ui = |k: usize| nx + k * m;
        let mut h = DMatrix::zeros(nx + nu, nx + nu);
        let mut g = DVector::zeros(nx + nu);
        let x0 = DVector::from_column_slice(dx0);
        let cross = |k: usize| self.mat(&self.lux, k, m, n);
        for k in 0..=horizon {
            let q = self.mat(&self.lxx, k, n, n);
            let qv = DVector::from_column_slice(&self.lx[k * n..(k + 1) * n]);
            if k >= 1 {
                h.view_mut((xi(k), xi(k)), (n, n)).copy_from(&q);
                g.rows_mut(xi(k), n).copy_from(&qv);
            }
            if k == horizon {
                break;
            }
            let r = self.mat(&self.luu, k, m, m);
            let s = cross(k);
            h.view_mut((ui(k), ui(k)), (m, m)).copy_from(&r);
            let mut rv = DVector::from_column_slice(&self.lu[k * m..(k + 1) * m]);
            if k >= 1 {
                h.view_mut((ui(k), xi(k)), (m, n)).copy_from(&s);
                h.view_mut((xi(k), ui(k)), (n, m)).copy_from(&s.transpose());
            } else {
                rv += &s * &x0;
            }
            g.rows_mut(ui(k), m).copy_from(&rv);
        }
        // x_{k+1} − A x_k − B u_k = c_k
        let mut cm = DMatrix::zeros(nx, nx + nu);
        let mut d = DVector::zeros(nx);
        for k in 0..horizon {
            let a = self.mat(&self.a, k, n, n);
            let b = self.mat(&self.b, k, n, m);
            let row = k * n;
            cm.view_mut((row, xi(k + 1)), (n, n))
                .copy_from(&DMatrix::identity(n, n));
            cm.view_mut((row, ui(k)), (n, m)).copy_from(&(-&b));
            let mut rhs = if self.s.full {
                DVector::from_column_slice(&self.c[k * n..(k + 1) * n])
            } else {
                DVector::zeros(n)
            };
            if k >= 1 {
                cm.view_mut((row, xi(k)), (n, n)).copy_from(&(-&a));
            } else {
                rhs += &a * &x0;
            }
            d.rows_mut(row, n).copy_from(&rhs);
        }
        (h, g, cm, d)
    }

    /// The KKT solution: states x_0 … x_N and controls.
    fn kkt(&self, dx0: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let Shape { n, horizon, .. } = self.s;
        let (h, g, cm, d) = self.dense(dx0);
        let (nz, nc) = (h.nrows(), cm.nrows());
        let mut k = DMatrix::zeros(nz + nc, nz + nc);
        k.view_mut((0, 0), (nz, nz)).copy_from(&h);
        k.view_mut((nz, 0), (nc, nz)).copy_from(&cm);
        k.view_mut((0, nz), (nz, nc)).copy_from(&cm.transpose());
        let mut rhs = DVector::zeros(nz + nc);
        rhs.rows_mut(0, nz).copy_from(&(-&g));
        rhs.rows_mut(nz, nc).copy_from(&d);
        let sol = k.lu().solve(&rhs).expect("the KKT matrix is regular");
        let mut xs = dx0.to_vec();
        xs.extend(sol.rows(0, horizon * n).iter());
        let us = sol
            .rows(horizon * n, nz - horizon * n)
            .iter()
            .copied()
            .collect();
        (xs, us)
    }

    /// The condensed QP in the controls: `½ uᵀ H u + gᵀ u + const`.
    fn condensed(&self, dx0: &[f64]) -> (DMatrix<f64>, DVector<f64>) {
        let Shape { n, horizon, .. } = self.s;
        let (h, g, cm, d) = self.dense(dx0);
        let nx = horizon * n;
        let nu = h.nrows() - nx;
        // x = C_x⁻¹ (d − C_u u) = x_d + T u
        let cx = cm.view((0, 0), (nx, nx)).into_owned();
        let cu = cm.view((0, nx), (nx, nu)).into_owned();
        let lu = cx.lu();
        let xd = lu.solve(&d).unwrap();
        let t = -lu.solve(&cu).unwrap();
        let mut big_t = DMatrix::zeros(nx + nu, nu);
        big_t.view_mut((0, 0), (nx, nu)).copy_from(&t);
        big_t
            .view_mut((nx, 0), (nu, nu))
            .copy_from(&DMatrix::identity(nu, nu));
        let mut z0 = DVector::zeros(nx + nu);
        z0.rows_mut(0, nx).copy_from(&xd);
        let hu = big_t.transpose() * &h * &big_t;
        let gu = big_t.transpose() * (&h * z0 + g);
        (hu, gu)
    }
}

fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let num = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let den = b.iter().map(|y| y.abs()).fold(1.0, f64::max);
    num / den
}

/// The shapes every test runs: the fixed-size kernels' (2, 1), (4, 2), the
/// dynamic path, faer's blocked solves (m ≥ 16), singular Q, rank-1 B.
fn shapes() -> Vec<Shape> {
    let s = |n, m, horizon, full, singular_q, rank_one_b| Shape {
        n,
        m,
        horizon,
        full,
        singular_q,
        rank_one_b,
    };
    vec![
        s(1, 1, 1, true, false, false),
        s(2, 1, 30, false, false, false),
        s(2, 1, 30, true, false, false),
        s(4, 2, 25, false, false, false),
        s(4, 2, 25, true, true, false),
        s(3, 2, 15, true, true, false),
        s(5, 3, 20, true, false, true),
        s(6, 3, 20, true, true, true),
        s(12, 6, 20, true, false, false),
        s(20, 16, 6, true, false, false),
    ]
}

#[test]
fn random_lq_problems_match_the_dense_kkt_solution() {
    let mut rng = Rng::new(1);
    for shape in shapes() {
        let data = Data::random(&mut rng, shape);
        let problem = data.lq();
        let dx0 = rng.vec(shape.n, -1.0, 1.0);
        let sol = lq::solve(&problem, &dx0).unwrap();
        let (xs, us) = data.kkt(&dx0);
        let (ex, eu) = (rel_err(&sol.dx, &xs), rel_err(&sol.du, &us));
        assert!(ex < 1e-10 && eu < 1e-10, "{shape:?}: x {ex:e}, u {eu:e}");
        // the value function's prediction is the optimal cost
        let j = problem.cost(&xs, &us).unwrap();
        let predicted = sol.value.value(0, &dx0);
        assert!(
            (predicted - j).abs() <= 1e-10 * j.abs().max(1.0),
            "{shape:?}: V_0 = {predicted}, J = {j}"
        );
        assert!((sol.cost - j).abs() <= 1e-10 * j.abs().max(1.0));
    }
}

#[test]
fn the_value_function_predicts_every_rollout_of_its_policy() {
    let mut rng = Rng::new(2);
    for shape in shapes() {
        let data = Data::random(&mut rng, shape);
        let problem = data.lq();
        let (n, m, big_n) = (shape.n, shape.m, shape.horizon);
        let mut ws = Workspace::new(n, m);
        let mut policy = Policy::new(n, m, big_n);
        let mut value = ValueFunction::new(n, big_n);
        lq::backward_pass(&problem, 0.0, &mut ws, &mut policy, &mut value).unwrap();
        let (mut dx, mut du) = (vec![0.0; (big_n + 1) * n], vec![0.0; big_n * m]);
        for _ in 0..3 {
            let dx0 = rng.vec(n, -2.0, 2.0);
            lq::rollout(&problem, &policy, 1.0, &dx0, &mut dx, &mut du).unwrap();
            let j = problem.cost(&dx, &du).unwrap();
            let v = value.value(0, &dx0);
            assert!(
                (v - j).abs() <= 1e-10 * j.abs().max(1.0),
                "{shape:?}: {v} vs {j}"
            );
            // and from every knot on: the cost-to-go of the tail
            let k = big_n / 2;
            let tail = Lq {
                horizon: big_n - k,
                a: &data.a[k * n * n..],
                b: &data.b[k * n * m..],
                c: problem.c.map(|c| &c[k * n..]),
                lxx: &data.lxx[k * n * n..],
                luu: &data.luu[k * m * m..],
                lux: problem.lux.map(|s| &s[k * m * n..]),
                lx: problem.lx.map(|q| &q[k * n..]),
                lu: problem.lu.map(|r| &r[k * m..]),
                ..problem
            };
            let jt = tail.cost(&dx[k * n..], &du[k * m..]).unwrap();
            let vt = value.value(k, &dx[k * n..(k + 1) * n]);
            assert!(
                (vt - jt).abs() <= 1e-10 * jt.abs().max(1.0),
                "{shape:?}: tail"
            );
        }
    }
}

#[test]
fn the_expected_reduction_is_the_cost_of_the_scaled_feedforward() {
    // δx_0 = 0 and no affine term: the rollout with the feedforward scaled
    // by α costs exactly α dv1 + α² dv2 (what the line search predicts)
    let mut rng = Rng::new(3);
    for mut shape in shapes() {
        shape.full = false;
        let data = Data::random(&mut rng, shape);
        let problem = data.lq();
        let (n, m, big_n) = (shape.n, shape.m, shape.horizon);
        let mut ws = Workspace::new(n, m);
        let mut policy = Policy::new(n, m, big_n);
        let mut value = ValueFunction::new(n, big_n);
        let e = lq::backward_pass(&problem, 0.0, &mut ws, &mut policy, &mut value).unwrap();
        assert!(e.reduction(1.0) > 0.0);
        let (mut dx, mut du) = (vec![0.0; (big_n + 1) * n], vec![0.0; big_n * m]);
        for alpha in [1.0, 0.5, 0.125] {
            lq::rollout(&problem, &policy, alpha, &vec![0.0; n], &mut dx, &mut du).unwrap();
            let change = problem.cost(&dx, &du).unwrap();
            let predicted = -e.reduction(alpha);
            assert!(
                (change - predicted).abs() <= 1e-10 * e.dv1.abs(),
                "{shape:?}, α = {alpha}: {change} vs {predicted}"
            );
        }
    }
}

#[test]
fn bounds_that_do_not_bind_change_nothing() {
    let mut rng = Rng::new(4);
    for shape in shapes() {
        let data = Data::random(&mut rng, shape);
        let dx0 = rng.vec(shape.n, -1.0, 1.0);
        let free = lq::solve(&data.lq(), &dx0).unwrap();
        let (lo, hi) = (vec![-1e3; shape.m], vec![1e3; shape.m]);
        let offset = rng.vec(shape.horizon * shape.m, -1.0, 1.0);
        let bx = ControlBox {
            lower: &lo,
            upper: &hi,
            offset: Some(&offset),
        };
        let boxed = lq::solve(&data.lq().with_bounds(bx), &dx0).unwrap();
        let (xs, us) = data.kkt(&dx0);
        assert!(rel_err(&boxed.du, &us) < 1e-10, "{shape:?}");
        assert!(rel_err(&boxed.dx, &xs) < 1e-10, "{shape:?}");
        assert!(rel_err(boxed.policy.gains(), free.policy.gains()) < 1e-10);
    }
}

/// The box-constrained QP `min ½ uᵀ H u + gᵀ u, lo ≤ u ≤ hi` solved by
/// accelerated projected gradient to a step of 1e-14 (no restarts: the
/// common reference's are slow here), then exactly on its active set (the
/// free components' Newton system); checks its KKT conditions.
fn box_qp_reference(h: &DMatrix<f64>, g: &DVector<f64>, lo: &[f64], hi: &[f64]) -> Vec<f64> {
    let len = g.len();
    let step = 1.0 / h.clone().symmetric_eigenvalues().max();
    let proj = |v: &DVector<f64>| DVector::from_fn(len, |i, _| v[i].clamp(lo[i], hi[i]));
    let mut u = proj(&DVector::zeros(len));
    let mut y = u.clone();
    let mut t = 1.0f64;
    for _ in 0..200_000 {
        let next = proj(&(&y - (h * &y + g) * step));
        let t_next = 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt());
        y = &next + (&next - &u) * ((t - 1.0) / t_next);
        let change = (&next - &u).amax();
        u = next;
        t = t_next;
        if change < 1e-14 {
            break;
        }
    }
    // polish: the components strictly inside are free
    let free: Vec<usize> = (0..len).filter(|&i| u[i] > lo[i] && u[i] < hi[i]).collect();
    let mut rhs = DVector::from_fn(free.len(), |a, _| -g[free[a]]);
    for (a, &i) in free.iter().enumerate() {
        for j in (0..len).filter(|j| !free.contains(j)) {
            rhs[a] -= h[(i, j)] * u[j];
        }
    }
    let hff = DMatrix::from_fn(free.len(), free.len(), |a, b| h[(free[a], free[b])]);
    let uf = hff.cholesky().expect("H is definite").solve(&rhs);
    for (a, &i) in free.iter().enumerate() {
        u[i] = uf[a];
    }
    let grad = h * &u + g;
    for i in 0..len {
        assert!(
            u[i] >= lo[i] - 1e-12 && u[i] <= hi[i] + 1e-12,
            "polish left the box"
        );
        let tol = 1e-9 * grad.amax().max(1.0);
        if free.contains(&i) {
            assert!(grad[i].abs() <= tol);
        } else if u[i] <= lo[i] {
            assert!(grad[i] >= -tol, "not a minimum at a lower bound");
        } else {
            assert!(grad[i] <= tol, "not a minimum at an upper bound");
        }
    }
    u.as_slice().to_vec()
}

#[test]
fn with_binding_bounds_the_optimum_is_a_fixed_point_and_iterating_reaches_it() {
    // ILQR's use of the solver on an LQ problem: around a nominal (x̄, ū),
    // the deviations' problem has the gradient of the cost as its linear
    // terms and the bounds as a box around ū; at the constrained optimum
    // its solution is zero, and from anywhere repeated solves reach it
    let mut rng = Rng::new(5);
    for mut shape in shapes() {
        shape.full = false;
        let (n, m, big_n) = (shape.n, shape.m, shape.horizon);
        let data = Data::random(&mut rng, shape);
        let x0 = rng.vec(n, -3.0, 3.0);
        let (h, g) = data.condensed(&x0);
        // bounds that cut the unconstrained optimum's largest control
        let free = h.clone().cholesky().unwrap().solve(&(-&g));
        let scale = free.amax();
        let (lo, hi) = (vec![-0.5 * scale; m], vec![0.4 * scale; m]);
        let lo_all = lo.repeat(big_n);
        let hi_all = hi.repeat(big_n);
        let u_ref = box_qp_reference(&h, &g, &lo_all, &hi_all);
        let active = (0..big_n * m)
            .filter(|&i| u_ref[i] == lo_all[i] || u_ref[i] == hi_all[i])
            .count();
        assert!(
            active > 0,
            "{shape:?}: no bound binds; the test tests nothing"
        );
        // the nominal: ū = 0 rolled out, then solves around it
        let mut us = vec![0.0; big_n * m];
        let mut ws = Workspace::new(n, m);
        let mut policy = Policy::new(n, m, big_n);
        let mut value = ValueFunction::new(n, big_n);
        let (mut dx, mut du) = (vec![0.0; (big_n + 1) * n], vec![0.0; big_n * m]);
        let mut iterations = 0;
        loop {
            let xs = simulate(&data, &x0, &us);
            // the linear terms: the cost's gradient at the nominal
            let (lx, lu) = gradients(&data, &xs, &us);
            let bx = ControlBox {
                lower: &lo,
                upper: &hi,
                offset: Some(&us),
            };
            let problem = Lq::new(n, m, big_n, &data.a, &data.b, &data.lxx, &data.luu)
                .with_cross(&data.lux)
                .with_linear(Some(&lx), Some(&lu))
                .with_bounds(bx);
            lq::backward_pass(&problem, 0.0, &mut ws, &mut policy, &mut value).unwrap();
            lq::rollout(&problem, &policy, 1.0, &vec![0.0; n], &mut dx, &mut du).unwrap();
            let step = du.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            if rel_err(&us, &u_ref) < 1e-10 {
                // at the optimum: nothing left to do
                assert!(
                    step < 1e-10,
                    "{shape:?}: the optimum is not a fixed point ({step:e})"
                );
                break;
            }
            for (u, d) in us.iter_mut().zip(&du) {
                *u += d;
            }
            // the bounds hold exactly
            for (i, u) in us.iter().enumerate() {
                assert!(*u >= lo[i % m] && *u <= hi[i % m]);
            }
            iterations += 1;
            assert!(
                iterations <= 30,
                "{shape:?}: no convergence ({:e})",
                rel_err(&us, &u_ref)
            );
        }
    }
}

/// States of the linear system from `x0` under `us` (with the affine term).
fn simulate(d: &Data, x0: &[f64], us: &[f64]) -> Vec<f64> {
    let Shape { n, m, horizon, .. } = d.s;
    let mut xs = x0.to_vec();
    for k in 0..horizon {
        let x = DVector::from_column_slice(&xs[k * n..(k + 1) * n]);
        let u = DVector::from_column_slice(&us[k * m..(k + 1) * m]);
        let mut next = d.mat(&d.a, k, n, n) * x + d.mat(&d.b, k, n, m) * u;
        if d.s.full {
            next += DVector::from_column_slice(&d.c[k * n..(k + 1) * n]);
        }
        xs.extend(next.iter());
    }
    xs
}

/// The gradients `Q x + Sᵀ u + q`, `R u + S x + r` of the stage costs.
fn gradients(d: &Data, xs: &[f64], us: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let Shape { n, m, horizon, .. } = d.s;
    let (mut lx, mut lu) = (Vec::new(), Vec::new());
    for k in 0..=horizon {
        let x = DVector::from_column_slice(&xs[k * n..(k + 1) * n]);
        let mut gx =
            d.mat(&d.lxx, k, n, n) * &x + DVector::from_column_slice(&d.lx[k * n..(k + 1) * n]);
        if k < horizon {
            let u = DVector::from_column_slice(&us[k * m..(k + 1) * m]);
            let s = d.mat(&d.lux, k, m, n);
            gx += s.transpose() * &u;
            let gu = d.mat(&d.luu, k, m, m) * &u
                + &s * &x
                + DVector::from_column_slice(&d.lu[k * m..(k + 1) * m]);
            lu.extend(gu.iter());
        }
        lx.extend(gx.iter());
    }
    (lx, lu)
}

#[test]
fn bad_input_names_the_field() {
    let (a, b, q, r) = ([1.0; 3], [1.0; 3], [1.0; 4], [1.0; 3]);
    let good = Lq::new(1, 1, 3, &a, &b, &q, &r);
    assert!(good.validate().is_ok());
    let short = [1.0; 2];
    let what = |e: Error| match e {
        Error::Dimension { what, .. }
        | Error::NonFinite { what, .. }
        | Error::Invalid { what, .. }
        | Error::Definiteness { what, .. } => what,
        Error::ZeroHorizon => "horizon",
        Error::BoundsInverted { .. } => "bounds",
        other => panic!("{other:?}"),
    };
    assert_eq!(
        what(Lq { b: &short, ..good }.validate().unwrap_err()),
        "lq.b"
    );
    let nan = [1.0, f64::NAN, 1.0, 1.0];
    assert_eq!(
        what(Lq { lxx: &nan, ..good }.validate().unwrap_err()),
        "lq.lxx"
    );
    assert_eq!(
        what(good.with_affine(&short).validate().unwrap_err()),
        "lq.c"
    );
    assert_eq!(
        what(Lq { horizon: 0, ..good }.validate().unwrap_err()),
        "horizon"
    );
    let inverted = ControlBox {
        lower: &[1.0],
        upper: &[0.0],
        offset: None,
    };
    assert!(matches!(
        good.with_bounds(inverted).validate(),
        Err(Error::BoundsInverted { index: 0, .. })
    ));
    let wrong = ControlBox {
        lower: &[0.0, 0.0],
        upper: &[1.0, 1.0],
        offset: None,
    };
    assert_eq!(
        what(good.with_bounds(wrong).validate().unwrap_err()),
        "lq.bounds.lower"
    );
    // buffers of another problem
    let (mut ws, mut policy, mut value) = (
        Workspace::new(2, 1),
        Policy::new(1, 1, 3),
        ValueFunction::new(1, 3),
    );
    let e = lq::backward_pass(&good, 0.0, &mut ws, &mut policy, &mut value).unwrap_err();
    assert_eq!(what(e), "workspace");
    let mut ws = Workspace::new(1, 1);
    let mut long = Policy::new(1, 1, 4);
    let e = lq::backward_pass(&good, 0.0, &mut ws, &mut long, &mut value).unwrap_err();
    assert_eq!(what(e), "policy");
    let e = lq::backward_pass(&good, -1.0, &mut ws, &mut policy, &mut value).unwrap_err();
    assert_eq!(what(e), "regularization");
    let (mut dx, mut du) = (vec![0.0; 4], vec![0.0; 3]);
    let e = lq::rollout(&good, &policy, 1.0, &[f64::NAN], &mut dx, &mut du).unwrap_err();
    assert_eq!(what(e), "dx0");
    let e = lq::rollout(&good, &policy, 1.0, &[0.0], &mut dx[..3], &mut du).unwrap_err();
    assert_eq!(what(e), "dx");
    // no minimum in the control at the last knot: R < 0 and no state cost
    let neg = [1.0, 1.0, -1.0];
    let zero = [0.0; 4];
    let e = lq::solve(&Lq::new(1, 1, 3, &a, &b, &zero, &neg), &[0.0]).unwrap_err();
    match e {
        Error::Definiteness { what, reason } => {
            assert_eq!(what, "lq");
            assert!(reason.contains("knot 2"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}
