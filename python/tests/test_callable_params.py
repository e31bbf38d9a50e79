"""Dynamics callables with a parameter vector: ``f(x, u, params)`` (and
``jacobian(x, u, params)``, a step index after it), the same solve as the
parameters bound by a closure; its checks, pickling, and its derivatives
``"dynamics.params"`` against central differences of re-solves."""

from __future__ import annotations

import pickle
from typing import Any

import numpy as np
import pytest

import ilqr

TIGHT = {"cost_tol": 1e-15, "grad_tol": 1e-13, "max_iter": 500}
P = np.array([1.0, 9.81, 0.1])  # mass, gravity, friction


def pendulum(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
    mass, gravity, friction = p
    return np.array([x[1], -gravity * np.sin(x[0]) - friction * x[1] + u[0] / mass])


def pendulum_jacobian(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mass, gravity, friction = p
    a = np.array([[0.0, 1.0], [-gravity * np.cos(x[0]), -friction]])
    return a, np.array([[0.0], [1.0 / mass]])


def problem(dynamics: Any) -> ilqr.Problem:
    cost = ilqr.QuadraticCost(
        Q=np.zeros((2, 2)), R=[1e-2], Qf=np.diag([10.0, 1.0]), x_target=[0, 0]
    )
    return ilqr.Problem(dynamics, cost, x0=[1.0, 0.0], horizon=60, dt=0.02)


@pytest.mark.parametrize("jacobian", [None, pendulum_jacobian])
def test_params_are_the_third_argument(jacobian: Any) -> None:
    with_params = ilqr.ContinuousDynamics(pendulum, 2, 1, jacobian=jacobian, params=P)
    bound = ilqr.ContinuousDynamics(
        lambda x, u: pendulum(x, u, P),
        2,
        1,
        jacobian=None if jacobian is None else (lambda x, u: pendulum_jacobian(x, u, P)),
    )
    a, b = ilqr.solve(problem(with_params)), ilqr.solve(problem(bound))
    assert a.success and a.nit == b.nit
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(with_params.params, P)


def test_discrete_and_time_dependent_dynamics_take_params_before_the_step() -> None:
    seen: list[int] = []

    def step(x: np.ndarray, u: np.ndarray, p: np.ndarray, k: int) -> np.ndarray:
        seen.append(k)
        return x + 0.02 * pendulum(x, u, p)

    d = ilqr.DiscreteDynamics(step, 2, 1, params=P)
    r = ilqr.solve(problem(d))
    ref = ilqr.solve(
        problem(ilqr.DiscreteDynamics(lambda x, u: x + 0.02 * pendulum(x, u, P), 2, 1))
    )
    assert r.success and max(seen) == 59
    np.testing.assert_allclose(r.u, ref.u, rtol=0, atol=1e-12)


def test_vectorized_jacobians_take_params() -> None:
    def jac(xs: np.ndarray, us: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        parts = [pendulum_jacobian(x, u, p) for x, u in zip(xs, us)]
        return np.array([a for a, _ in parts]), np.array([b for _, b in parts])

    v = ilqr.ContinuousDynamics(pendulum, 2, 1, jacobian=jac, vectorized=True, params=P)
    per_knot = ilqr.ContinuousDynamics(pendulum, 2, 1, jacobian=pendulum_jacobian, params=P)
    np.testing.assert_allclose(
        ilqr.solve(problem(v)).u, ilqr.solve(problem(per_knot)).u, rtol=0, atol=1e-12
    )


def test_params_are_read_only_and_checked() -> None:
    def writes(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        p[0] = 2.0
        return pendulum(x, u, p)

    with pytest.raises(ValueError, match="read-only"):
        ilqr.solve(problem(ilqr.ContinuousDynamics(writes, 2, 1, params=P)))
    for bad, match in (
        ([], "params: expected a 1-D array of at least one"),
        ([1.0, np.nan], "params: entry 1 is NaN"),
    ):
        with pytest.raises(ValueError, match=match):
            ilqr.ContinuousDynamics(pendulum, 2, 1, params=bad)
    with pytest.raises(ValueError, match="params"):
        ilqr.ContinuousDynamics(pendulum, 2, 1, params=np.ones((2, 2)))
    with pytest.raises(ValueError, match="rollout: dynamics with params"):
        ilqr.ContinuousDynamics(pendulum, 2, 1, params=P, rollout=lambda *a, **k: None)
    assert ilqr.ContinuousDynamics(lambda x, u: x, 2, 1).params is None


def test_dynamics_with_params_pickle() -> None:
    d = ilqr.ContinuousDynamics(pendulum, 2, 1, jacobian=pendulum_jacobian, params=P)
    e = pickle.loads(pickle.dumps(d))
    np.testing.assert_array_equal(e.params, P)
    np.testing.assert_array_equal(ilqr.solve(problem(e)).u, ilqr.solve(problem(d)).u)


def test_jax_dynamics_take_params() -> None:
    jax_mod = pytest.importorskip("ilqr.jax")
    jnp = pytest.importorskip("jax.numpy")

    def xdot(x: Any, u: Any, p: Any) -> Any:
        return jnp.array([x[1], -p[1] * jnp.sin(x[0]) - p[2] * x[1] + u[0] / p[0]])

    with_jax = ilqr.solve(problem(jax_mod.ContinuousDynamics(xdot, 2, 1, params=P)))
    plain = ilqr.solve(
        problem(ilqr.ContinuousDynamics(pendulum, 2, 1, jacobian=pendulum_jacobian, params=P))
    )
    assert with_jax.success
    np.testing.assert_allclose(with_jax.u, plain.u, rtol=0, atol=1e-9)

    def step(x: Any, u: Any, p: Any, k: Any) -> Any:
        return x + 0.02 * xdot(x, u, p) * (1.0 + 0.0 * k)

    stepped = ilqr.solve(problem(jax_mod.DiscreteDynamics(step, 2, 1, params=P)))
    by_numpy = ilqr.solve(
        problem(ilqr.DiscreteDynamics(lambda x, u: x + 0.02 * pendulum(x, u, P), 2, 1))
    )
    # (the numpy side's Jacobians are finite differences)
    np.testing.assert_allclose(stepped.u, by_numpy.u, rtol=0, atol=1e-7)
    with pytest.raises(TypeError, match=r"f\(x, u, params, k\)"):
        jax_mod.ContinuousDynamics(step, 2, 1, params=P)


@pytest.mark.parametrize("jacobian", [None, pendulum_jacobian])
def test_the_gradient_of_params_equals_differences_of_re_solves(jacobian: Any) -> None:
    def at(p: np.ndarray) -> ilqr.Problem:
        return problem(ilqr.ContinuousDynamics(pendulum, 2, 1, jacobian=jacobian, params=p))

    base = at(P)
    result = ilqr.solve(base, **TIGHT)
    assert result.success
    assert ilqr.parameters(base)["dynamics.params"] == (3,)
    rng = np.random.default_rng(3)
    x_bar, u_bar = rng.normal(size=result.x.shape), rng.normal(size=result.u.shape)
    grad = ilqr.vjp(base, result, x_bar=x_bar, u_bar=u_bar, cost_bar=0.7)["dynamics.params"]
    for j in range(3):
        h = 1e-4 * P[j]
        dp = np.zeros(3)
        dp[j] = h
        # from the default start: a re-solve warm-started at the optimum stops by
        # its decrement test, its cost within 1e-15 but its controls 1e-7 off
        plus = ilqr.solve(at(P + dp), **TIGHT)
        minus = ilqr.solve(at(P - dp), **TIGHT)
        loss = [np.sum(x_bar * r.x) + np.sum(u_bar * r.u) + 0.7 * r.cost for r in (plus, minus)]
        fd = (loss[0] - loss[1]) / (2 * h)
        # (without a jacobian the Jacobians and second derivatives are differences too)
        tol = 1e-6 if jacobian is not None else 1e-5
        assert abs(grad[j] - fd) <= tol * max(abs(fd), 1.0), (j, grad[j], fd)
        # the JVP of the same direction agrees with the VJP
        d = ilqr.jvp(base, result, {"dynamics.params": dp / h})
        lhs = np.sum(x_bar * d["x"]) + np.sum(u_bar * d["u"]) + 0.7 * d["cost"]
        assert abs(lhs - grad[j]) <= 1e-7 * max(abs(lhs), 1.0)


def jax_pendulum(x: Any, u: Any, p: Any) -> Any:
    """``pendulum`` in ``jax.numpy`` (module level: it pickles)."""
    import jax.numpy as jnp

    return jnp.array([x[1], -p[1] * jnp.sin(x[0]) - p[2] * x[1] + u[0] / p[0]])


@pytest.mark.parametrize("integrator", ["euler", "rk4", "semi-implicit-euler"])
def test_jax_params_have_exact_derivatives_equal_to_differences(integrator: str) -> None:
    jax_mod = pytest.importorskip("ilqr.jax")
    exact = jax_mod.ContinuousDynamics(jax_pendulum, 2, 1, nq=1, params=P)
    assert exact.param_derivatives is not None
    differenced = ilqr.ContinuousDynamics(
        pendulum, 2, 1, jacobian=pendulum_jacobian, nq=1, params=P
    )
    assert differenced.param_derivatives is None
    pj, pn = problem(exact), problem(differenced)
    pj.integrator = pn.integrator = integrator
    result = ilqr.solve(pn, **TIGHT)
    rng = np.random.default_rng(0)
    x_bar, u_bar = rng.normal(size=result.x.shape), rng.normal(size=result.u.shape)
    gj, gn = (
        ilqr.vjp(p, result, x_bar=x_bar, u_bar=u_bar, cost_bar=0.5)["dynamics.params"]
        for p in (pj, pn)
    )
    np.testing.assert_allclose(gj, gn, rtol=1e-7)
    tangent = {"dynamics.params": [0.3, -0.2, 0.5]}
    dj, dn = ilqr.jvp(pj, result, tangent), ilqr.jvp(pn, result, tangent)
    scale = np.abs(dn["x"]).max()
    assert np.abs(dj["x"] - dn["x"]).max() <= 1e-7 * scale
    assert abs(dj["cost"] - dn["cost"]) <= 1e-7 * abs(dn["cost"])
    # it pickles as the user function
    again = pickle.loads(pickle.dumps(exact))
    assert again.param_derivatives is not None


def test_time_dependent_jax_params_have_exact_derivatives() -> None:
    jax_mod = pytest.importorskip("ilqr.jax")
    jnp = pytest.importorskip("jax.numpy")

    def step(x: Any, u: Any, p: Any, k: Any) -> Any:
        drive = 1.0 + 0.01 * k  # the step index matters
        xd = jnp.array([x[1], -p[1] * jnp.sin(x[0]) - p[2] * x[1] + drive * u[0] / p[0]])
        return x + 0.02 * xd

    def step_np(x: np.ndarray, u: np.ndarray, p: np.ndarray, k: int) -> np.ndarray:
        mass, gravity, friction = p
        drive = 1.0 + 0.01 * k
        xd = np.array([x[1], -gravity * np.sin(x[0]) - friction * x[1] + drive * u[0] / mass])
        return x + 0.02 * xd

    pj = problem(jax_mod.DiscreteDynamics(step, 2, 1, params=P))
    pn = problem(ilqr.DiscreteDynamics(step_np, 2, 1, params=P))
    pj.dt = pn.dt = None
    result = ilqr.solve(pj, **TIGHT)
    assert result.success
    gj, gn = (ilqr.vjp(p, result, cost_bar=1.0)["dynamics.params"] for p in (pj, pn))
    np.testing.assert_allclose(gj, gn, rtol=1e-6)


def test_param_derivatives_are_checked() -> None:
    class Half:
        def vjp(self, *args: Any, **kw: Any) -> None: ...

    with pytest.raises(ValueError, match="param_derivatives: given without params"):
        ilqr.ContinuousDynamics(pendulum, 2, 1, param_derivatives=Half())
    with pytest.raises(TypeError, match="param_derivatives: expected an object with vjp and jvp"):
        ilqr.ContinuousDynamics(pendulum, 2, 1, params=P, param_derivatives=Half())
