"""Every bad input raises ValueError or TypeError naming the argument."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import A2, B2, double_integrator

import ilqr

COST = ilqr.QuadraticCost(Q=[0, 0], R=[1e-2], Qf=[1, 1], x_target=[1, 0])
LIN = ilqr.LinearDynamics(A2, B2)


def problem(**kw):
    args = dict(dynamics=LIN, objective=COST, x0=[0.0, 0.0], horizon=10)
    args.update(kw)
    return ilqr.Problem(**args)


@pytest.mark.parametrize(
    "make, exc, words",
    [
        (lambda: ilqr.LinearDynamics(np.ones((2, 3)), B2), ValueError, ["A", "(2, 3)"]),
        (lambda: ilqr.LinearDynamics(np.ones(4), B2), ValueError, ["A", "(4,)"]),
        (lambda: ilqr.LinearDynamics(A2, np.ones((3, 1))), ValueError, ["B", "(3, 1)"]),
        (
            lambda: ilqr.LinearDynamics(np.ones((3, 2, 2)), np.ones((4, 2, 1))),
            ValueError,
            ["B", "(3, 2, m)"],
        ),
        (lambda: ilqr.LinearDynamics(A2, B2, c=[1, 2, 3]), ValueError, ["c", "(3,)"]),
        (lambda: ilqr.LinearDynamics([[1, np.nan], [0, 1]], B2), ValueError, ["A", "not finite"]),
        (lambda: ilqr.LinearDynamics("abc", B2), TypeError, ["A"]),
        (lambda: ilqr.LinearDynamics(None, B2), TypeError, ["A"]),
        (
            lambda: ilqr.QuadraticCost(Q=[[1, 2], [0, 1]], R=[1], Qf=[1, 1]),
            ValueError,
            ["Q", "symmetric"],
        ),
        (
            lambda: ilqr.QuadraticCost(Q=[1, 1], R=[0.0], Qf=[1, 1]),
            ValueError,
            ["R", "positive definite"],
        ),
        (
            lambda: ilqr.QuadraticCost(Q=[1, 1], R=[1], Qf=[-1, 1]),
            ValueError,
            ["Q_f", "semi-definite"],
        ),
        (lambda: ilqr.QuadraticCost(Q=[1, 1], R=[1], Qf=[1, 1, 1]), ValueError, ["Qf"]),
        (
            lambda: ilqr.QuadraticCost(Q=[1, 1], R=[1], Qf=[1, 1], x_target=[1]),
            ValueError,
            ["Q", "(1, 1)"],
        ),
        (lambda: ilqr.QuadraticCost(Q=[1, 1], R=[1], Qf=[1, 1], dt=-1.0), ValueError, ["dt"]),
        (lambda: ilqr.DiscreteDynamics(3, 2, 1), TypeError, ["f", "callable"]),
        (lambda: ilqr.DiscreteDynamics(lambda x, u: x, 0, 1), ValueError, ["state_dim"]),
        (lambda: ilqr.DiscreteDynamics(lambda x, u: x, 2, -1), ValueError, ["control_dim"]),
        (lambda: ilqr.DiscreteDynamics(lambda x, u: x, 2.5, 1), TypeError, ["state_dim"]),
        (lambda: ilqr.Cost(lambda x, u: 0.0, "x"), TypeError, ["terminal"]),
    ],
)
def test_bad_parts(make, exc, words):
    with pytest.raises(exc) as info:
        make()
    for w in words:
        assert w in str(info.value)


@pytest.mark.parametrize(
    "kw, solve_kw, exc, words",
    [
        (dict(x0=[0, 0, 0]), {}, ValueError, ["x0", "(2,)", "(3,)"]),
        (dict(x0=[0, np.nan]), {}, ValueError, ["x0", "not finite"]),
        (dict(x0=[[0, 0]]), {}, ValueError, ["x0"]),
        (dict(horizon=0), {}, ValueError, ["horizon"]),
        (dict(horizon=-3), {}, ValueError, ["horizon", "non-negative"]),
        (dict(horizon=2.5), {}, TypeError, ["horizon", "integer"]),
        (dict(bounds=(1.0, -1.0)), {}, ValueError, ["bounds", "greater"]),
        (dict(bounds=([0, 0], [1, 1])), {}, ValueError, ["bounds.lower", "(1,)"]),
        (dict(bounds=(np.nan, 1)), {}, ValueError, ["bounds.lower", "not finite"]),
        (dict(bounds=1.0), {}, TypeError, ["bounds", "pair"]),
        (dict(objective="quadratic"), {}, TypeError, ["objective"]),
        (
            dict(objective=ilqr.QuadraticCost(Q=[1], R=[1], Qf=[1])),
            {},
            ValueError,
            ["objective", "n = 1"],
        ),
        (dict(dynamics=np.eye(2)), {}, TypeError, ["dynamics"]),
        (dict(integrator="rk4"), {}, ValueError, ["integrator", "discrete"]),
        ({}, dict(method="newton"), ValueError, ["method", "newton"]),
        ({}, dict(method=3), TypeError, ["method"]),
        ({}, dict(u_init=np.zeros((10, 2))), ValueError, ["u_init", "(10, 1)", "(10, 2)"]),
        ({}, dict(u_init=np.full((10, 1), np.inf)), ValueError, ["u_init", "not finite"]),
        ({}, dict(u_init="zeros"), TypeError, ["u_init"]),
        ({}, dict(max_iter=-1), ValueError, ["max_iter"]),
        ({}, dict(tol=-1.0), ValueError, ["cost_tol"]),
        ({}, dict(mu_factor=0.5), ValueError, ["mu_factor"]),
        ({}, dict(alpha_min=2.0), ValueError, ["alpha_min"]),
        ({}, dict(foo=1.0), TypeError, ["foo", "grad_tol"]),
        ({}, dict(grad_tol="small"), TypeError, ["grad_tol"]),
        ({}, dict(callback=5), TypeError, ["callback", "callable"]),
    ],
)
def test_bad_problem_or_solve_arguments(kw, solve_kw, exc, words):
    with pytest.raises(exc) as info:
        ilqr.solve(problem(**kw), **solve_kw)
    for w in words:
        assert w in str(info.value), str(info.value)


def test_solve_needs_a_problem():
    with pytest.raises(TypeError, match="problem"):
        ilqr.solve("not a problem")


def test_bad_rollout_and_cost_arguments():
    p = double_integrator(horizon=10)
    with pytest.raises(ValueError, match=r"u: expected shape \(10, 1\)"):
        p.rollout(np.zeros((9, 1)))
    with pytest.raises(ValueError, match=r"x: expected shape \(11, 2\)"):
        p.cost(np.zeros((10, 2)), np.zeros((10, 1)))
    with pytest.raises(TypeError, match="QuadraticCost"):
        ilqr.Problem(LIN, ilqr.Cost(lambda x, u: 0.0, lambda x: 0.0), [0, 0], 5).target = [1, 1]


def test_continuous_dynamics_need_dt_and_a_known_integrator():
    f = ilqr.ContinuousDynamics(lambda x, u: np.array([x[1], u[0]]), 2, 1)
    with pytest.raises(ValueError, match="dt"):
        ilqr.solve(problem(dynamics=f))
    with pytest.raises(ValueError, match="dt"):
        ilqr.solve(problem(dynamics=f, dt=0.0))
    with pytest.raises(ValueError, match="integrator.*heun"):
        ilqr.solve(problem(dynamics=f, dt=0.1, integrator="heun"))
    with pytest.raises(ValueError, match="nq"):
        ilqr.solve(problem(dynamics=f, dt=0.1, integrator="semi-implicit-euler"))
