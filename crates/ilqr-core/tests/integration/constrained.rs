//! Constrained solves (`ilqr_core::constrained`): on random LQ problems with
//! linear equality and inequality constraints the augmented Lagrangian's
//! solution equals a dense KKT / QP reference; a terminal equality holds to
//! 1e-8 on a nonlinear pendulum; infeasible constraints end `infeasible`,
//! never converged.

use std::f64::consts::PI;
use std::sync::Arc;

use ilqr_core::constrained::{
    self, AlOptions, Constraint, ConstraintKind, Knots, Linear, StateBounds,
};
use ilqr_core::{Bounds, Error, Euler, Options, Problem, QuadraticCost, Status};
use nalgebra::{DMatrix, DVector};

use crate::common::{self, random_lq, row_major, Rng};

/// A linear constraint `C x_k + D u_k + e` at the knots `at` (None: the
/// final state), in plain matrices for the dense reference.
pub(crate) struct Rows {
    pub(crate) c: DMatrix<f64>,
    pub(crate) d: Option<DMatrix<f64>>,
    pub(crate) e: DVector<f64>,
    pub(crate) kind: ConstraintKind,
    pub(crate) at: Option<(usize, usize)>,
}

impl Rows {
    pub(crate) fn constraint(&self, n: usize) -> Arc<dyn Constraint> {
        let knots = match self.at {
            Some((a, b)) => Knots::Range(a, b),
            None => Knots::Terminal,
        };
        let d = self.d.as_ref().map(row_major).unwrap_or_default();
        Arc::new(
            Linear::new(
                row_major(&self.c),
                d,
                self.e.as_slice().to_vec(),
                n,
                self.kind,
                knots,
            )
            .unwrap(),
        )
    }
}

/// The constraints' rows in the controls, `E u + f` (equalities first,
/// then inequalities), from the condensed map `x = h + G u`.
pub(crate) fn stacked(lq: &common::Lq, rows: &[Rows]) -> (DMatrix<f64>, DVector<f64>, usize) {
    let c = lq.condense();
    let (n, m, big_n) = (lq.n, lq.m, lq.horizon);
    let mut e_rows: Vec<(bool, DVector<f64>, f64)> = Vec::new();
    for r in rows {
        let knots: Vec<Option<usize>> = match r.at {
            Some((a, b)) => (a..b.min(big_n)).map(Some).collect(),
            None => vec![None],
        };
        for k in knots {
            let kx = k.unwrap_or(big_n);
            let gk = c.big_g.rows(kx * n, n);
            let hk = c.h_off.rows(kx * n, n);
            for i in 0..r.e.len() {
                let ci = r.c.row(i);
                let mut row = (ci * gk).transpose();
                let mut f = (ci * hk)[(0, 0)] + r.e[i];
                if let (Some(d), Some(k)) = (&r.d, k) {
                    for j in 0..m {
                        row[k * m + j] += d[(i, j)];
                    }
                }
                if row.amax() == 0.0 && f == 0.0 {
                    f = 0.0;
                }
                e_rows.push((r.kind == ConstraintKind::Equality, row, f));
            }
        }
    }
    e_rows.sort_by_key(|(eq, _, _)| !*eq);
    let equalities = e_rows.iter().filter(|(eq, _, _)| *eq).count();
    let mut e = DMatrix::zeros(e_rows.len(), big_n * m);
    let mut f = DVector::zeros(e_rows.len());
    for (i, (_, row, fi)) in e_rows.iter().enumerate() {
        e.set_row(i, &row.transpose());
        f[i] = *fi;
    }
    (e, f, equalities)
}

/// The QP `min ½ uᵀ H u + gᵀ u` s.t. `E_eq u + f_eq = 0`, `E_in u + f_in ≤ 0`
/// by enumerating the active sets of the (few) inequalities: the KKT point
/// with every inequality feasible and every active multiplier ≥ 0.
pub(crate) fn qp_reference(lq: &common::Lq, rows: &[Rows]) -> Vec<f64> {
    let c = lq.condense();
    let (e, f, equalities) = stacked(lq, rows);
    let inequalities = e.nrows() - equalities;
    assert!(inequalities <= 10, "too many inequality rows to enumerate");
    let dim = c.g_vec.len();
    for set in 0u32..(1 << inequalities) {
        let active: Vec<usize> = (0..equalities)
            .chain(
                (0..inequalities)
                    .filter(|i| set & (1 << i) != 0)
                    .map(|i| equalities + i),
            )
            .collect();
        let p = active.len();
        let mut kkt = DMatrix::zeros(dim + p, dim + p);
        kkt.view_mut((0, 0), (dim, dim)).copy_from(&c.h_mat);
        let mut rhs = DVector::zeros(dim + p);
        rhs.rows_mut(0, dim).copy_from(&(-&c.g_vec));
        for (r, &i) in active.iter().enumerate() {
            for j in 0..dim {
                kkt[(dim + r, j)] = e[(i, j)];
                kkt[(j, dim + r)] = e[(i, j)];
            }
            rhs[dim + r] = -f[i];
        }
        let Some(sol) = kkt.lu().solve(&rhs) else {
            continue;
        };
        let u = sol.rows(0, dim).into_owned();
        let residual = &e * &u + &f;
        let feasible = (equalities..e.nrows()).all(|i| residual[i] <= 1e-10);
        let dual_ok = active
            .iter()
            .enumerate()
            .all(|(r, &i)| i < equalities || sol[dim + r] >= -1e-10);
        if feasible && dual_ok {
            return u.as_slice().to_vec();
        }
    }
    panic!("no KKT point found");
}

/// Random linear constraints that a random control sequence satisfies
/// (equalities exactly, inequalities with some slack), so that the set is
/// feasible; the unconstrained optimum violates some of them.
pub(crate) fn random_rows(rng: &mut Rng, lq: &common::Lq, inequalities: bool) -> Vec<Rows> {
    let (n, m, big_n) = (lq.n, lq.m, lq.horizon);
    let u = DVector::from_vec(rng.vec(big_n * m, -0.3, 0.3));
    let c = lq.condense();
    let x = &c.h_off + &c.big_g * &u;
    let xk = |k: usize| x.rows(k * n, n).into_owned();
    let uk = |k: usize| u.rows(k * m, m).into_owned();
    // the offset e that makes C x_k + D u_k + e equal to -slack at the feasible point
    let offset = |cm: &DMatrix<f64>, d: Option<&DMatrix<f64>>, k: Option<usize>, slack: f64| {
        let mut v = cm * xk(k.unwrap_or(big_n));
        if let (Some(d), Some(k)) = (d, k) {
            v += d * uk(k);
        }
        v.map(|vi| -vi - slack)
    };
    let mut rows = Vec::new();
    // some components of the final state fixed
    let c_end = DMatrix::identity(n, n).rows(0, n.min(2)).into_owned();
    let e_end = offset(&c_end, None, None, 0.0);
    rows.push(Rows {
        c: c_end,
        d: None,
        e: e_end,
        kind: ConstraintKind::Equality,
        at: None,
    });
    // a combination of state and control held at knot 1
    let c_mix = DMatrix::from_row_slice(1, n, &rng.vec(n, -1.0, 1.0));
    let d_mix = DMatrix::from_row_slice(1, m, &rng.vec(m, -1.0, 1.0));
    let e_mix = offset(&c_mix, Some(&d_mix), Some(1), 0.0);
    rows.push(Rows {
        c: c_mix,
        d: Some(d_mix),
        e: e_mix,
        kind: ConstraintKind::Equality,
        at: Some((1, 2)),
    });
    if inequalities {
        // a cap on a combination of the controls at knot 0, and a band on
        // the first state at a late knot
        let c_cap = DMatrix::zeros(1, n);
        let d_cap = DMatrix::from_row_slice(1, m, &rng.vec(m, -1.0, 1.0));
        let e_cap = offset(&c_cap, Some(&d_cap), Some(0), rng.uniform(0.0, 0.05));
        rows.push(Rows {
            c: c_cap,
            d: Some(d_cap),
            e: e_cap,
            kind: ConstraintKind::Inequality,
            at: Some((0, 1)),
        });
        let late = big_n - 2;
        let c_band = DMatrix::from_fn(2, n, |i, j| if j == 0 { [1.0, -1.0][i] } else { 0.0 });
        let e_band = offset(&c_band, None, Some(late), rng.uniform(0.0, 0.05));
        rows.push(Rows {
            c: c_band,
            d: None,
            e: e_band,
            kind: ConstraintKind::Inequality,
            at: Some((late, late + 1)),
        });
    }
    rows
}

fn check_against_reference(seed: u64, inequalities: bool) {
    let mut rng = Rng::new(seed);
    for (n, m, horizon) in [(2, 1, 8), (3, 2, 6), (4, 2, 10)] {
        let lq = random_lq(&mut rng, n, m, horizon, seed.is_multiple_of(2));
        let rows = random_rows(&mut rng, &lq, inequalities);
        let constraints: Vec<Arc<dyn Constraint>> = rows.iter().map(|r| r.constraint(n)).collect();
        let problem = common::to_problem(&lq);
        let sol = constrained::solve(
            &problem,
            &constraints,
            None,
            &Options::default(),
            &AlOptions::default(),
        )
        .unwrap();
        assert!(
            sol.solution.status.is_converged(),
            "n = {n}, m = {m}: {:?}, violation {:e}",
            sol.solution.status,
            sol.violation
        );
        assert!(sol.violation <= 1e-8, "violation {:e}", sol.violation);
        let reference = qp_reference(&lq, &rows);
        let err = common::rel_err(&sol.solution.controls, &reference);
        assert!(
            err <= 1e-7,
            "n = {n}, m = {m}, horizon = {horizon}: controls off by {err:e}"
        );
    }
}

#[test]
fn random_lq_problems_with_linear_equalities_match_the_dense_kkt_solution() {
    for seed in 0..4 {
        check_against_reference(seed, false);
    }
}

#[test]
fn random_lq_problems_with_inequalities_match_the_dense_qp_solution() {
    for seed in 10..14 {
        check_against_reference(seed, true);
    }
}

/// The pendulum (θ from upright) brought upright and at rest in 2 s from
/// 0.3 rad by an effort cost alone: the end is an equality.
fn swing_up() -> Problem<Euler<common::Pendulum>, QuadraticCost> {
    upright_from(0.3)
}

/// [`swing_up`] from `theta0`.
fn upright_from(theta0: f64) -> Problem<Euler<common::Pendulum>, QuadraticCost> {
    let dt = 0.02;
    let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-2], &[0.0, 0.0], &[0.0, 0.0], dt).unwrap();
    let dynamics = Euler::new(common::Pendulum, dt).unwrap();
    Problem::new(dynamics, cost, vec![theta0, 0.0], 100).unwrap()
}

#[test]
fn a_terminal_equality_holds_on_the_nonlinear_pendulum() {
    let problem = swing_up();
    let end: Arc<dyn Constraint> = Arc::new(Linear::terminal_state(&[0.0, 0.0], None).unwrap());
    let sol = constrained::solve(
        &problem,
        &[end],
        None,
        &Options::default(),
        &AlOptions::default(),
    )
    .unwrap();
    assert!(
        sol.solution.status.is_converged(),
        "{:?}",
        sol.solution.status
    );
    let x = sol.solution.final_state();
    assert!(
        x[0].abs() <= 1e-8 && x[1].abs() <= 1e-8,
        "final state {x:?}"
    );
    assert!(sol.violation <= 1e-8);
    // the cost is the problem's own objective at the returned controls
    let rollout = problem.rollout(&sol.solution.controls).unwrap();
    assert_eq!(sol.solution.cost, rollout.cost);
    assert!(sol.outer_iterations > 1 && sol.solution.iterations >= sol.outer_iterations);
}

#[test]
fn state_bounds_hold_along_the_path_with_control_bounds() {
    // hanging (θ = π from upright), moved by 0.5 rad to rest, |u| <= 5
    let problem = upright_from(PI)
        .with_bounds(Bounds::new(vec![-5.0], vec![5.0]).unwrap())
        .unwrap();
    let end: Arc<dyn Constraint> =
        Arc::new(Linear::terminal_state(&[PI - 0.5, 0.0], None).unwrap());
    let (options, al) = (Options::default(), AlOptions::default());
    let free =
        constrained::solve(&problem, std::slice::from_ref(&end), None, &options, &al).unwrap();
    assert!(free.solution.status.is_converged());
    let top = (0..=100)
        .map(|k| free.solution.x(k)[1].abs())
        .fold(0.0, f64::max);
    // the speed bounded to 70 % of the free movement's peak
    let cap = 0.7 * top;
    let speed: Arc<dyn Constraint> = Arc::new(
        StateBounds::new(
            vec![f64::NEG_INFINITY, -cap],
            vec![f64::INFINITY, cap],
            Knots::Path,
        )
        .unwrap(),
    );
    let sol = constrained::solve(&problem, &[end, speed], None, &options, &al).unwrap();
    assert!(
        sol.solution.status.is_converged(),
        "{:?}",
        sol.solution.status
    );
    assert!(sol.violation <= 1e-8, "violation {:e}", sol.violation);
    for k in 0..100 {
        assert!(sol.solution.x(k)[1].abs() <= cap + 1e-8);
        assert!(sol.solution.u(k)[0].abs() <= 5.0);
    }
    let x_end = sol.solution.final_state();
    assert!((x_end[0] - (PI - 0.5)).abs() <= 1e-8 && x_end[1].abs() <= 1e-8);
    assert!(sol.solution.cost > free.solution.cost);
    // the multipliers of the speed bound are non-negative, zero where it is
    // slack, and positive somewhere (it binds)
    let lambda = &sol.multipliers[1];
    assert!(lambda.iter().all(|&l| l >= 0.0) && lambda.iter().any(|&l| l > 0.0));
    for k in 0..100 {
        if cap - sol.solution.x(k)[1].abs() > 1e-3 {
            assert_eq!((lambda[2 * k], lambda[2 * k + 1]), (0.0, 0.0), "knot {k}");
        }
    }
}

#[test]
fn infeasible_constraints_end_infeasible_never_converged() {
    let problem = swing_up();
    let end: Arc<dyn Constraint> = Arc::new(Linear::terminal_state(&[0.0, 0.0], None).unwrap());
    // and the final angle at least 0.5: contradicts the equality
    let beyond: Arc<dyn Constraint> = Arc::new(
        StateBounds::new(
            vec![0.5, f64::NEG_INFINITY],
            vec![f64::INFINITY; 2],
            Knots::Terminal,
        )
        .unwrap(),
    );
    let al = AlOptions {
        max_outer: 12,
        ..AlOptions::default()
    };
    let sol = constrained::solve(&problem, &[end, beyond], None, &Options::default(), &al).unwrap();
    assert_eq!(sol.solution.status, Status::Infeasible);
    assert!(!sol.solution.status.is_converged());
    assert!(sol.violation > 1e-3, "violation {:e}", sol.violation);
}

#[test]
fn bad_options_and_constraints_name_the_argument() {
    let problem = swing_up();
    for (al, what) in [
        (
            AlOptions {
                constraint_tol: 0.0,
                ..AlOptions::default()
            },
            "constraint_tol",
        ),
        (
            AlOptions {
                penalty_factor: 1.0,
                ..AlOptions::default()
            },
            "penalty_factor",
        ),
        (
            AlOptions {
                max_outer: 0,
                ..AlOptions::default()
            },
            "max_outer",
        ),
        (
            AlOptions {
                penalty_init: f64::NAN,
                ..AlOptions::default()
            },
            "penalty_init",
        ),
    ] {
        match constrained::solve(&problem, &[], None, &Options::default(), &al) {
            Err(Error::Invalid { what: w, .. }) => assert_eq!(w, what),
            other => panic!("{what}: {other:?}"),
        }
    }
    assert!(matches!(
        StateBounds::new(vec![1.0], vec![0.0], Knots::Path),
        Err(Error::Invalid {
            what: "state bounds",
            ..
        })
    ));
    assert!(matches!(
        Linear::terminal_state(&[0.0, 0.0], Some(&[2])),
        Err(Error::Invalid {
            what: "terminal state indices",
            ..
        })
    ));
    assert!(matches!(
        Linear::new(
            vec![1.0],
            vec![1.0],
            vec![0.0],
            1,
            ConstraintKind::Equality,
            Knots::Terminal
        ),
        Err(Error::Invalid {
            what: "linear constraint D",
            ..
        })
    ));
}
