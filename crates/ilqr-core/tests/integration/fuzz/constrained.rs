//! Constrained solves (issue 28) on random LQ problems with random linear
//! equality and inequality constraints, at the end, at a knot and on a
//! combination of state and control, feasible or made infeasible by a
//! terminal inequality that contradicts a terminal equality, with random
//! outer-loop options (tolerance, first penalty, penalty factor), by ILQR
//! and by DDP.
//!
//! Properties: the solve returns (no error, no panic); the violation it
//! reports is the one recomputed here from the dense constraint rows at its
//! controls; the cost it reports is the cost of its controls; a converged
//! status only with the violation within the tolerance, the KKT conditions
//! holding with the multipliers it returns (stationarity `H u + g + Eᵀ μ = 0`
//! in the condensed controls to 1e-5 relative, `μ ≥ 0` on the inequalities)
//! and, on a feasible problem, at the dense QP reference's optimal cost
//! within the duality bound (`|ΔJ| ≤ 2 (Σ |μ_i r_i| + |μ|₁ · violation)`: the solution
//! is the KKT point of rows shifted by at most the tolerance and their
//! slack, which on an ill-conditioned random row moves the controls by 1e-5
//! relative at a violation of 4e-9); never a converged status on an
//! infeasible one. Half of `FUZZ_CASES` problems (each is several outer solves).

use std::sync::Arc;

use super::{cases, check, count, report, runner_of};
use crate::common::{random_lq, to_problem, Rng};
use crate::constrained::{qp_reference, random_rows, stacked, Rows};
use ilqr_core::constrained::{self, AlOptions, Constraint, ConstraintKind};
use ilqr_core::{Method, Options};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// The largest violation of `rows` at the controls `u`, from the dense rows
/// `E u + f` (equalities first).
fn dense_violation(e: &DMatrix<f64>, f: &DVector<f64>, equalities: usize, u: &[f64]) -> f64 {
    let r = e * DVector::from_column_slice(u) + f;
    r.iter()
        .enumerate()
        .map(|(i, v)| if i < equalities { v.abs() } else { v.max(0.0) })
        .fold(0.0, f64::max)
}

/// The library's multipliers (one vector per constraint: N · p on the path,
/// p at the end) in the order of [`stacked`]'s rows: constraint by
/// constraint, knot by knot, component by component, equalities first.
fn dense_multipliers(rows: &[Rows], multipliers: &[Vec<f64>], horizon: usize) -> DVector<f64> {
    let mut out: Vec<(bool, f64)> = Vec::new();
    for (r, mu) in rows.iter().zip(multipliers) {
        let p = r.e.len();
        let equality = r.kind == ConstraintKind::Equality;
        match r.at {
            Some((a, b)) => {
                for k in a..b.min(horizon) {
                    out.extend((0..p).map(|i| (equality, mu[k * p + i])));
                }
            }
            None => out.extend(mu.iter().map(|&v| (equality, v))),
        }
    }
    out.sort_by_key(|(eq, _)| !*eq);
    DVector::from_iterator(out.len(), out.into_iter().map(|(_, v)| v))
}

#[allow(clippy::too_many_arguments)]
fn case(
    seed: u64,
    (n, m, horizon): (usize, usize, usize),
    inequalities: bool,
    infeasible: bool,
    (tol, rho, factor): (f64, f64, f64),
) -> Result<(), TestCaseError> {
    let mut rng = Rng::new(seed);
    let lq = random_lq(&mut rng, n, m, horizon, seed.is_multiple_of(3));
    let mut rows = random_rows(&mut rng, &lq, inequalities);
    if infeasible {
        // x_N[0] = v (the first rows' equality) and x_N[0] >= v + 0.1
        let v = -rows[0].e[0];
        let mut c = DMatrix::zeros(1, n);
        c[(0, 0)] = -1.0;
        rows.push(Rows {
            c,
            d: None,
            e: DVector::from_element(1, v + 0.1),
            kind: ConstraintKind::Inequality,
            at: None,
        });
    }
    let constraints: Vec<Arc<dyn Constraint>> = rows.iter().map(|r| r.constraint(n)).collect();
    let problem = to_problem(&lq);
    let (e, f, equalities) = stacked(&lq, &rows);
    let reference = (!infeasible).then(|| qp_reference(&lq, &rows));
    let al = AlOptions {
        constraint_tol: tol,
        penalty_init: rho,
        penalty_factor: factor,
        ..AlOptions::default()
    };
    for method in [Method::Ilqr, Method::Ddp] {
        let options = Options {
            method,
            ..Options::default()
        };
        let sol = constrained::solve(&problem, &constraints, None, &options, &al)
            .map_err(|err| TestCaseError::fail(format!("{method}: {err}")))?;
        let status = sol.solution.status;
        count("constrained", method, status);
        let controls = &sol.solution.controls;
        let recomputed = dense_violation(&e, &f, equalities, controls);
        check(
            (recomputed - sol.violation).abs() <= 1e-9 * (1.0 + recomputed),
            || {
                format!(
                    "{method}: reported violation {:e}, recomputed {recomputed:e}",
                    sol.violation
                )
            },
        )?;
        let cost = problem
            .rollout(controls)
            .map_err(|err| TestCaseError::fail(format!("{method}: rollout {err}")))?
            .cost;
        check(cost == sol.solution.cost, || {
            format!(
                "{method}: reported cost {}, its controls' {cost}",
                sol.solution.cost
            )
        })?;
        if !status.is_converged() {
            continue;
        }
        check(!infeasible, || {
            format!("{method}: {status:?} on infeasible constraints, violation {recomputed:e}")
        })?;
        check(recomputed <= tol, || {
            format!("{method}: {status:?} with violation {recomputed:e} > {tol:e}")
        })?;
        // stationarity with the returned multipliers: H u + g + Eᵀ μ = 0, μ ≥ 0 on
        // the inequalities
        let mu = dense_multipliers(&rows, &sol.multipliers, horizon);
        let c = lq.condense();
        let u = DVector::from_column_slice(controls);
        let grad = &c.h_mat * &u + &c.g_vec;
        let pull = e.transpose() * &mu;
        let scale = grad.amax().max(pull.amax()).max(1.0);
        let residual = (&grad + &pull).amax() / scale;
        check(residual <= 1e-5, || {
            format!("{method}: {status:?} but the KKT stationarity residual is {residual:e}")
        })?;
        check(
            mu.rows(equalities, mu.len() - equalities).min() >= 0.0,
            || format!("{method}: a negative inequality multiplier"),
        )?;
        // Σ |μ_i r_i| over every row: the violation's share of the duality gap
        // and the complementarity gap (an inequality met with slack while its
        // multiplier has not decayed)
        let rows_at = &e * &u + &f;
        let dual_gap: f64 = mu
            .iter()
            .zip(rows_at.iter())
            .map(|(a, b)| (a * b).abs())
            .sum();
        // the optimal cost within the duality bound: with stationarity exact,
        // J(u) − J* ≤ −μᵀ r(u) ≤ Σ |μ_i r_i|, and J* − J(u) ≤ |μ|₁ · violation
        // to first order (the solution is the KKT point of rows shifted by at
        // most the tolerance and the slack)
        if let Some(reference) = &reference {
            let ref_cost = problem.rollout(reference).unwrap().cost;
            let allowed =
                2.0 * (dual_gap + mu.abs().sum() * recomputed) + 1e-9 * (1.0 + ref_cost.abs());
            let gap = (sol.solution.cost - ref_cost).abs();
            check(gap <= allowed, || {
                format!(
                    "{method}: {status:?} at cost {}, the QP's optimum {ref_cost} \
                     ({gap:e} > {allowed:e})",
                    sol.solution.cost
                )
            })?;
        }
    }
    Ok(())
}

#[test]
fn constrained_lq_problems_converge_only_at_the_kkt_point() {
    let strategy = (
        any::<u64>(),
        (1usize..=4, 1usize..=3, 3usize..=10),
        (any::<bool>(), 0u8..4),
        (
            prop::sample::select(vec![1e-8, 1e-6]),
            prop::sample::select(vec![0.1, 1.0, 10.0]),
            prop::sample::select(vec![3.0, 10.0, 30.0]),
        ),
    );
    runner_of(cases().div_ceil(2))
        .run(&strategy, |(seed, dims, (inequalities, kind), options)| {
            // a quarter of the problems infeasible
            case(seed, dims, inequalities, kind == 0, options)
        })
        .unwrap();
    report("constrained");
}
