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


# The pendulum of ilqr.models.Pendulum as Python callables: xdot = F(x, u),
# its Jacobians at one knot, and the same for all knots at once.
G_L, FRICTION = 9.8, 0.01
F_U = np.array([[0.0], [1.0]])


def pendulum_xdot(x, u):
    return np.array([x[1], G_L * np.sin(x[0]) - FRICTION * x[1] + u[0]])


def pendulum_jacobian(x, u):
    return np.array([[0.0, 1.0], [G_L * np.cos(x[0]), -FRICTION]]), F_U


def pendulum_jacobian_along(xs, us):
    fx = np.zeros((len(xs), 2, 2))
    fx[:, 0, 1] = 1.0
    fx[:, 1, 0] = G_L * np.cos(xs[:, 0])
    fx[:, 1, 1] = -FRICTION
    return fx, np.broadcast_to(F_U, (len(xs), 2, 1))


def euler_step(x, u, dt=0.01):
    return x + dt * pendulum_xdot(x, u)


def euler_jacobian(x, u, dt=0.01):
    fx, fu = pendulum_jacobian(x, u)
    return np.eye(2) + dt * fx, dt * fu


def euler_jacobian_along(xs, us, dt=0.01):
    fx, fu = pendulum_jacobian_along(xs, us)
    return np.eye(2) + dt * fx, dt * fu


def pendulum_problem(vectorized: bool, form: str = "continuous", **kw) -> ilqr.Problem:
    if form == "discrete":
        jac = euler_jacobian_along if vectorized else euler_jacobian
        dynamics = ilqr.DiscreteDynamics(euler_step, 2, 1, jac, vectorized=vectorized)
        return ilqr.problems.pendulum_swing_up(dynamics=dynamics, dt=None, integrator=None, **kw)
    jac = pendulum_jacobian_along if vectorized else pendulum_jacobian
    dynamics = ilqr.ContinuousDynamics(pendulum_xdot, 2, 1, jac, nq=1, vectorized=vectorized)
    return ilqr.problems.pendulum_swing_up(dynamics=dynamics, **kw)


@pytest.mark.parametrize(
    "form, integrator, method",
    [
        ("continuous", "euler", "ilqr"),
        ("continuous", "semi-implicit-euler", "ilqr"),
        ("continuous", "rk4", "ilqr"),
        ("continuous", "euler", "ddp"),
        ("continuous", "euler", "ode"),
        ("discrete", None, "ilqr"),
        ("discrete", None, "cgd"),
        ("discrete", None, "ddp"),
    ],
)
def test_vectorized_jacobian_gives_the_per_knot_solution(form, integrator, method):
    kw = {} if form == "discrete" else {"integrator": integrator}
    ref = ilqr.solve(pendulum_problem(False, form, **kw), method=method, max_iter=60)
    r = ilqr.solve(pendulum_problem(True, form, **kw), method=method, max_iter=60)
    assert (r.status, r.nit) == (ref.status, ref.nit)
    assert r.cost == pytest.approx(ref.cost, rel=1e-12, abs=1e-12)
    np.testing.assert_allclose(r.x, ref.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.u, ref.u, rtol=0, atol=1e-12)
    # the same Jacobian evaluations, counted per knot
    assert r.njev == ref.njev


def test_vectorized_jacobian_is_called_once_per_linearisation():
    seen = []

    def jac(xs, us):
        seen.append((xs.dtype, xs.shape, us.shape, xs.flags.c_contiguous))
        return pendulum_jacobian_along(xs, us)

    p = pendulum_problem(True)
    p.dynamics = ilqr.ContinuousDynamics(pendulum_xdot, 2, 1, jac, vectorized=True)
    r = ilqr.solve(p, second_order_below=0.0)
    assert r.nit > 2 and set(seen) == {(np.dtype(np.float64), (200, 2), (200, 1), True)}
    assert len(seen) * 200 == r.njev


def test_vectorized_needs_a_jacobian_and_is_a_bool():
    with pytest.raises(ValueError, match="vectorized"):
        ilqr.ContinuousDynamics(pendulum_xdot, 2, 1, vectorized=True)
    with pytest.raises(ValueError, match="vectorized"):
        ilqr.DiscreteDynamics(euler_step, 2, 1, jacobian=None, vectorized=True)
    with pytest.raises(TypeError, match="vectorized"):
        ilqr.DiscreteDynamics(euler_step, 2, 1, euler_jacobian_along, vectorized=1)
    d = ilqr.DiscreteDynamics(euler_step, 2, 1, euler_jacobian_along, vectorized=True)
    assert d.vectorized and "vectorized=True" in repr(d)
    assert not ilqr.DiscreteDynamics(euler_step, 2, 1).vectorized


@pytest.mark.parametrize(
    "jac, exc, words",
    [
        (lambda xs, us: euler_jacobian(xs[0], us[0]), ValueError, ["[0]", "(200, 2, 2)", "(2, 2)"]),
        (
            lambda xs, us: (euler_jacobian_along(xs, us)[0], np.zeros((200, 1, 2))),
            ValueError,
            ["[1]", "(200, 2, 1)", "(200, 1, 2)"],
        ),
        (lambda xs, us: euler_jacobian_along(xs, us)[0], TypeError, ["pair"]),
        (lambda xs, us: (np.full((200, 2, 2), "a"), us), TypeError, ["[0]"]),
    ],
)
def test_bad_vectorized_results_raise_errors_naming_the_callable(jac, exc, words):
    p = pendulum_problem(True, "discrete")
    p.dynamics = ilqr.DiscreteDynamics(euler_step, 2, 1, jac, vectorized=True)
    with pytest.raises(exc) as info:
        ilqr.solve(p)
    for w in ["jacobian(xs, us)", *words]:
        assert w in str(info.value)


@pytest.mark.parametrize("form", ["discrete", "continuous"])
def test_exception_in_a_vectorized_jacobian_propagates_unchanged(form):
    p = pendulum_problem(True, form)
    if form == "discrete":
        p.dynamics = ilqr.DiscreteDynamics(euler_step, 2, 1, raise_boom, vectorized=True)
    else:
        p.dynamics = ilqr.ContinuousDynamics(pendulum_xdot, 2, 1, raise_boom, vectorized=True)
    with pytest.raises(Boom, match="from the callable") as info:
        ilqr.solve(p)
    assert type(info.value) is Boom


def test_a_nan_jacobian_ends_the_solve_as_it_does_per_knot():
    # NaN is a value, not a shape: the core treats it as for the per-knot
    # callable (the iterate has no gradient), so both forms end alike
    def per_knot(x, u):
        a, b = euler_jacobian(x, u)
        return (a * np.nan, b) if x[0] < 2.0 else (a, b)

    def along(xs, us):
        a, b = euler_jacobian_along(xs, us)
        a = a.copy()
        a[xs[:, 0] < 2.0] = np.nan
        return a, b

    results = []
    for jac, vectorized in [(per_knot, False), (along, True)]:
        p = pendulum_problem(vectorized, "discrete")
        p.dynamics = ilqr.DiscreteDynamics(euler_step, 2, 1, jac, vectorized=vectorized)
        results.append(ilqr.solve(p, max_iter=30))
    ref, r = results
    assert (r.status, r.nit, r.message) == (ref.status, ref.nit, ref.message)
    np.testing.assert_array_equal(r.u, ref.u)


@pytest.mark.parametrize("form", ["discrete", "continuous"])
def test_second_order_terms_take_one_vectorized_call_per_linearisation(form):
    # DDP's finite-difference second derivatives: the 2 (n + m) = 6 perturbed
    # points of all 200 knots in one call of 1200 rows, made after the
    # linearisation's own call (of 200 rows) and reused by retried sweeps
    rows = []
    along = euler_jacobian_along if form == "discrete" else pendulum_jacobian_along

    def jac(xs, us):
        rows.append(len(xs))
        return along(xs, us)

    p = pendulum_problem(True, form)
    if form == "discrete":
        p.dynamics = ilqr.DiscreteDynamics(euler_step, 2, 1, jac, vectorized=True)
    else:
        p.dynamics = ilqr.ContinuousDynamics(pendulum_xdot, 2, 1, jac, vectorized=True)
    r = ilqr.solve(p, method="ddp", max_iter=5)
    assert set(rows) == {200, 1200}
    assert all(rows[i - 1] == 200 for i, n in enumerate(rows) if n == 1200)
    assert rows.count(200) * 200 == r.njev
    assert r.nhev % 200 == 0 and r.nhev >= 200 * rows.count(1200) > 0
