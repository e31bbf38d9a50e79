"""Functions with a domain (issue 30, item 3): NaN or inf at a trial point
is a rejected step, finite differences near the domain's edge stay inside
it, and a solve that ends ``non_finite`` says which function at which knot."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import ilqr

DT = 0.05


def step(x, u):
    return np.array([x[0] + DT * x[1], x[1] + DT * u[0]])


def running(x, u):
    # log barriers: |u| < 1 and velocity < 0.5 (NaN outside, as numpy gives)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return 1e-3 * (u @ u - np.log(1 - u[0] ** 2) - np.log(0.5 - x[1]))


def terminal(x):
    return 100 * ((x[0] - 1.2) ** 2 + x[1] ** 2)


def barrier_problem(**kw):
    args = dict(
        dynamics=ilqr.DiscreteDynamics(step, 2, 1),
        objective=ilqr.Cost(running, terminal),
        x0=[0.0, 0.0],
        horizon=60,
    )
    args.update(kw)
    return ilqr.Problem(**args)


@pytest.mark.parametrize("method", ["ilqr", "ddp", "ilqg", "cgd"])
def test_a_log_barrier_converges_from_a_feasible_start(method):
    r = ilqr.solve(barrier_problem(), method=method, max_iter=1000)
    assert r.success, r.message
    assert np.all(np.abs(r.u) < 1) and np.all(r.x[:, 1] < 0.5)
    best = ilqr.solve(barrier_problem(), method="ilqr")
    assert abs(r.cost - best.cost) <= 1e-6 * best.cost


def test_the_papers_full_step_outside_the_domain_names_the_knot():
    r = ilqr.solve(barrier_problem(), method="ilqr-paper")
    assert r.status == "non_finite" and not r.success
    assert "the running cost at knot" in r.message
    assert np.isfinite(r.cost)


def test_a_start_outside_the_domain_names_the_function_and_the_knot():
    u = np.full((60, 1), 0.5)
    u[7] = 1.5
    r = ilqr.solve(barrier_problem(), u_init=u)
    assert r.status == "non_finite" and r.nit == 0
    assert r.message.endswith("the running cost at knot 7"), r.message


def test_a_nan_jacobian_names_the_jacobian_and_its_knot():
    def jacobian(x, u):
        a = np.array([[1.0, DT], [0.0, 1.0]])
        if x[1] > 0.01:  # only beyond the first knots
            a[0, 0] = np.nan
        return a, np.array([[0.0], [DT]])

    def cost(x, u):
        return float(u @ u)

    p = ilqr.Problem(
        dynamics=ilqr.DiscreteDynamics(step, 2, 1, jacobian=jacobian),
        objective=ilqr.Cost(cost, terminal),
        x0=[0.0, 0.0],
        horizon=20,
    )
    r = ilqr.solve(p, u_init=np.ones((20, 1)))
    assert r.status == "non_finite"
    # x[1] = 0.05 k from u = 1: the first knot with x[1] > 0.01 is 1
    assert r.message.endswith("the dynamics' Jacobian at knot 1"), r.message
