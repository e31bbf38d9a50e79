"""Systems and costs written in Python."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import A2, B2, double_integrator

import ilqr


def python_double_integrator(jacobian: bool) -> ilqr.DiscreteDynamics:
    jac = (lambda x, u: (A2, B2)) if jacobian else None
    return ilqr.DiscreteDynamics(lambda x, u: A2 @ x + B2 @ u, 2, 1, jacobian=jac)


@pytest.mark.parametrize("jacobian", [False, True])
def test_discrete_callable_matches_linear_dynamics(jacobian):
    ref = ilqr.solve(double_integrator())
    p = double_integrator()
    p.dynamics = python_double_integrator(jacobian)
    r = ilqr.solve(p)
    assert r.cost == pytest.approx(ref.cost, rel=1e-6)
    np.testing.assert_allclose(r.u, ref.u, atol=1e-6)
    np.testing.assert_allclose(r.x, ref.x, atol=1e-6)


def test_continuous_callable_matches_linear_dynamics():
    # xdot = (v, u) with Euler at dt = 0.1 is exactly A2, B2
    ref = ilqr.solve(double_integrator())
    p = double_integrator(dt=0.1)
    p.dynamics = ilqr.ContinuousDynamics(
        lambda x, u: np.array([x[1], u[0]]),
        2,
        1,
        jacobian=lambda x, u: (np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])),
    )
    p.objective = ilqr.QuadraticCost(Q=[0, 0], R=[1e-2], Qf=[1, 1], x_target=[1, 0], dt=1.0)
    r = ilqr.solve(p)
    assert r.cost == pytest.approx(ref.cost, rel=1e-9)
    np.testing.assert_allclose(r.u, ref.u, atol=1e-8)


def test_callable_cost_matches_quadratic_cost():
    ref = ilqr.solve(double_integrator())
    t = np.array([1.0, 0.0])
    p = double_integrator()
    p.objective = ilqr.Cost(
        running=lambda x, u: 0.5 * 1e-2 * float(u @ u),
        terminal=lambda x: 0.5 * float((x - t) @ (x - t)),
    )
    r = ilqr.solve(p)
    assert r.cost == pytest.approx(ref.cost, rel=1e-6)
    np.testing.assert_allclose(r.u, ref.u, atol=1e-5)


class Boom(Exception):
    pass


def raise_boom(*args):
    raise Boom("from the callable")


@pytest.mark.parametrize(
    "where",
    ["f", "jacobian", "running", "terminal", "callback", "rollout"],
)
def test_exception_in_a_callable_propagates_unchanged(where):
    p = double_integrator(horizon=5)
    kw = {}
    if where == "f":
        p.dynamics = ilqr.DiscreteDynamics(raise_boom, 2, 1)
    elif where == "jacobian":
        p.dynamics = ilqr.DiscreteDynamics(lambda x, u: A2 @ x + B2 @ u, 2, 1, raise_boom)
    elif where == "running":
        p.objective = ilqr.Cost(raise_boom, lambda x: 0.0)
    elif where == "terminal":
        p.objective = ilqr.Cost(lambda x, u: 0.0, raise_boom)
    elif where == "callback":
        kw["callback"] = raise_boom
    if where == "rollout":
        p.dynamics = ilqr.DiscreteDynamics(raise_boom, 2, 1)
        with pytest.raises(Boom, match="from the callable") as info:
            p.rollout(np.zeros((5, 1)))
    else:
        with pytest.raises(Boom, match="from the callable") as info:
            ilqr.solve(p, **kw)
    assert type(info.value) is Boom


def test_keyboard_interrupt_from_a_callable_propagates():
    def f(x, u):
        raise KeyboardInterrupt

    p = double_integrator(horizon=5)
    p.dynamics = ilqr.DiscreteDynamics(f, 2, 1)
    with pytest.raises(KeyboardInterrupt):
        ilqr.solve(p)


@pytest.mark.parametrize(
    "f, jac, exc, words",
    [
        (lambda x, u: np.zeros(3), None, ValueError, ["dynamics f(x, u)", "(2,)", "(3,)"]),
        (lambda x, u: "x", None, TypeError, ["dynamics f(x, u)"]),
        (lambda x, u: A2 @ x + B2 @ u, lambda x, u: A2, TypeError, ["jacobian", "pair"]),
        (
            lambda x, u: A2 @ x + B2 @ u,
            lambda x, u: (A2, np.ones((2, 2))),
            ValueError,
            ["jacobian(x, u)[1]", "(2, 1)"],
        ),
    ],
)
def test_bad_callable_results(f, jac, exc, words):
    p = double_integrator(horizon=5)
    p.dynamics = ilqr.DiscreteDynamics(f, 2, 1, jacobian=jac)
    with pytest.raises(exc) as info:
        ilqr.solve(p)
    for w in words:
        assert w in str(info.value)


def test_cost_must_return_a_number():
    p = double_integrator(horizon=5)
    p.objective = ilqr.Cost(lambda x, u: "cheap", lambda x: 0.0)
    with pytest.raises(TypeError, match="running"):
        ilqr.solve(p)


def test_callables_receive_float64_vectors():
    seen = []

    def f(x, u):
        seen.append((x.dtype, x.shape, u.shape))
        return A2 @ x + B2 @ u

    p = double_integrator(horizon=3)
    p.dynamics = ilqr.DiscreteDynamics(f, 2, 1)
    ilqr.solve(p, max_iter=1)
    assert set(seen) == {(np.dtype(np.float64), (2,), (1,))}
