"""ilqr.Cost with the step index and derivative callables (issue 30, item 5):
``running(x, u, k)``, ``gradient`` / ``hessian`` per knot or vectorized over
all knots, the terminal cost's ``terminal_gradient`` / ``terminal_hessian``;
and a QuadraticCost tracking ``x_ref`` without ``u_ref``."""

from __future__ import annotations

import functools
import math
import pickle

import numpy as np
import pytest
from conftest import A2, B2

import ilqr

# --- a tracking problem: the double integrator following a reference -------

DT = 0.1
Q = np.diag([2.0, 0.5])
R = np.array([[0.3]])
QF = np.diag([10.0, 1.0])
L = 25


def reference() -> tuple[np.ndarray, np.ndarray]:
    t = DT * np.arange(L + 1)
    x_ref = np.stack([np.sin(t), np.cos(t)], axis=1)
    u_ref = -np.sin(t[:L])[:, None]
    return x_ref, u_ref


X_REF, U_REF = reference()


def tracking_problem(objective) -> ilqr.Problem:
    return ilqr.Problem(ilqr.LinearDynamics(A2, B2), objective, x0=[0.3, 0.0], horizon=L, dt=DT)


def track_running(x, u, k):
    dx, du = x - X_REF[k], u - U_REF[k]
    return DT * 0.5 * float(dx @ Q @ dx + du @ R @ du)


def track_terminal(x):
    dx = x - X_REF[L]
    return 0.5 * float(dx @ QF @ dx)


def track_gradient(x, u, k):
    return DT * Q @ (x - X_REF[k]), DT * R @ (u - U_REF[k])


def track_hessian(x, u, k):
    return DT * Q, DT * R, None


def track_gradient_along(xs, us, ks):
    return DT * (xs - X_REF[ks]) @ Q, DT * (us - U_REF[ks]) @ R


def track_hessian_along(xs, us, ks):
    big_k = len(ks)
    return (
        np.broadcast_to(DT * Q, (big_k, 2, 2)),
        np.broadcast_to(DT * R, (big_k, 1, 1)),
        np.zeros((big_k, 1, 2)),
    )


def track_terminal_gradient(x):
    return QF @ (x - X_REF[L])


def track_terminal_hessian(x):
    return QF


TRACKING_FORMS = {
    "finite differences": dict(),
    "gradient": dict(gradient=track_gradient, terminal_gradient=track_terminal_gradient),
    "gradient and hessian": dict(
        gradient=track_gradient,
        hessian=track_hessian,
        terminal_gradient=track_terminal_gradient,
        terminal_hessian=track_terminal_hessian,
    ),
    "vectorized gradient": dict(gradient=track_gradient_along, vectorized=True),
    "vectorized gradient and hessian": dict(
        gradient=track_gradient_along, hessian=track_hessian_along, vectorized=True
    ),
}


@pytest.mark.parametrize("form", TRACKING_FORMS)
def test_a_time_indexed_cost_equals_the_quadratic_tracking_cost(form):
    ref = ilqr.solve(
        tracking_problem(ilqr.QuadraticCost(Q=Q, R=R, Qf=QF, x_ref=X_REF, u_ref=U_REF))
    )
    assert ref.success
    cost = ilqr.Cost(track_running, track_terminal, **TRACKING_FORMS[form])
    assert cost.time_indexed
    res = ilqr.solve(tracking_problem(cost))
    assert res.success, res.message
    # the finite differences of the values cost a few digits of the controls
    atol = 1e-7 if form == "finite differences" else 1e-8
    np.testing.assert_allclose(res.u, ref.u, rtol=0, atol=atol)
    np.testing.assert_allclose(res.x, ref.x, rtol=0, atol=atol)
    assert res.cost == pytest.approx(ref.cost, rel=1e-10, abs=1e-12)


def test_tracking_without_u_ref_tracks_zero_controls():
    zero = ilqr.QuadraticCost(Q=Q, R=R, Qf=QF, x_ref=X_REF, u_ref=np.zeros((L, 1)))
    states_only = ilqr.QuadraticCost(Q=Q, R=R, Qf=QF, x_ref=X_REF)
    np.testing.assert_array_equal(states_only.u_ref, np.zeros((L, 1)))
    assert states_only.reference_steps == L
    a, b = ilqr.solve(tracking_problem(zero)), ilqr.solve(tracking_problem(states_only))
    np.testing.assert_array_equal(a.u, b.u)
    assert a.cost == b.cost
    # it pickles as the reference it has
    again = pickle.loads(pickle.dumps(states_only))
    np.testing.assert_array_equal(again.u_ref, np.zeros((L, 1)))
    # u_ref alone is still an error
    with pytest.raises(TypeError, match="x_ref: .*needs x_ref"):
        ilqr.QuadraticCost(Q=Q, R=R, Qf=QF, u_ref=U_REF)


def test_the_index_is_the_absolute_step_in_mpc():
    seen: list[int] = []

    def running(x, u, k):
        seen.append(k)
        return DT * 0.5 * float(x @ x + u @ u)

    problem = ilqr.Problem(
        ilqr.LinearDynamics(A2, B2),
        ilqr.Cost(running, lambda x: float(x @ x)),
        x0=[1.0, 0.0],
        horizon=10,
    )
    mpc = ilqr.MPC(problem, window="receding")
    mpc.step(problem.x0, 0)
    assert set(seen) == set(range(10))
    seen.clear()
    mpc.step(problem.x0, 7)
    assert set(seen) == set(range(7, 17))


# --- a non-quadratic cost: the pendulum held up with 1 - cos(theta) --------

PEND_DT, PEND_N = 0.02, 60


def swing_running(x, u, k):
    w = 1.0 + k / PEND_N
    return PEND_DT * (w * 2.0 * (1.0 - math.cos(x[0])) + 0.05 * x[1] ** 2 + 5e-3 * u[0] ** 2)


def swing_gradient(x, u, k):
    w = 1.0 + k / PEND_N
    return (
        PEND_DT * np.array([w * 2.0 * math.sin(x[0]), 0.1 * x[1]]),
        PEND_DT * np.array([1e-2 * u[0]]),
    )


def swing_hessian(x, u, k):
    w = 1.0 + k / PEND_N
    return (
        PEND_DT * np.array([[w * 2.0 * math.cos(x[0]), 0.0], [0.0, 0.1]]),
        PEND_DT * np.array([[1e-2]]),
        np.zeros((1, 2)),
    )


def swing_gradient_along(xs, us, ks):
    w = 1.0 + ks / PEND_N
    gx = PEND_DT * np.stack([w * 2.0 * np.sin(xs[:, 0]), 0.1 * xs[:, 1]], axis=1)
    return gx, PEND_DT * 1e-2 * us


def swing_hessian_along(xs, us, ks):
    w = 1.0 + ks / PEND_N
    hxx = np.zeros((len(ks), 2, 2))
    hxx[:, 0, 0] = PEND_DT * w * 2.0 * np.cos(xs[:, 0])
    hxx[:, 1, 1] = PEND_DT * 0.1
    return hxx, np.full((len(ks), 1, 1), PEND_DT * 1e-2), None


def swing_terminal(x):
    return 10.0 * (1.0 - math.cos(x[0])) + x[1] ** 2


def swing_terminal_gradient(x):
    return np.array([10.0 * math.sin(x[0]), 2.0 * x[1]])


def swing_terminal_hessian(x):
    return np.array([[10.0 * math.cos(x[0]), 0.0], [0.0, 2.0]])


class Counted:
    """A callable that counts its calls and the rows it was given."""

    def __init__(self, f):
        self.f, self.calls, self.rows = f, 0, 0
        functools.update_wrapper(self, f)

    def __call__(self, *args):
        self.calls += 1
        self.rows += len(args[0]) if np.ndim(args[0]) == 2 else 1
        return self.f(*args)


def swing_problem(cost) -> ilqr.Problem:
    return ilqr.Problem(ilqr.models.Pendulum(), cost, x0=[1.2, 0.0], horizon=PEND_N, dt=PEND_DT)


def counted_cost(**derivatives):
    """The swing cost with every callable counted: (cost, counters)."""
    counters = {"running": Counted(swing_running)}
    counters.update({name: Counted(f) for name, f in derivatives.items() if callable(f)})
    kw = {k: v for k, v in derivatives.items() if not callable(v)}
    calls = {k: c for k, c in counters.items() if k != "running"}
    return ilqr.Cost(counters["running"], swing_terminal, **calls, **kw), counters


def test_analytic_derivatives_give_the_finite_difference_solve_with_far_fewer_calls():
    fd_cost, fd = counted_cost()
    by_fd = ilqr.solve(swing_problem(fd_cost))
    assert by_fd.success, by_fd.message
    exact_cost, exact = counted_cost(gradient=swing_gradient, hessian=swing_hessian)
    by_exact = ilqr.solve(swing_problem(exact_cost))
    assert by_exact.success, by_exact.message
    np.testing.assert_allclose(by_exact.u, by_fd.u, rtol=0, atol=1e-5)
    assert by_exact.cost == pytest.approx(by_fd.cost, rel=1e-8)
    # finite differences: 2 (n + m) + 2 (n + m)(n + m + 1) = 30 calls per knot
    # and linearisation, against one gradient and one hessian call
    linearisations = exact["gradient"].calls // PEND_N
    assert exact["gradient"].calls == exact["hessian"].calls == linearisations * PEND_N
    exact_calls = sum(c.calls for c in exact.values())
    fd_calls = fd["running"].calls
    assert fd_calls > 5 * exact_calls, (fd_calls, exact_calls)
    # the running cost is then called in the rollouts only
    assert exact["running"].calls < fd_calls / 10


def test_a_gradient_alone_gives_the_hessians_by_its_differences():
    exact_cost, _ = counted_cost(gradient=swing_gradient, hessian=swing_hessian)
    by_exact = ilqr.solve(swing_problem(exact_cost))
    cost, counters = counted_cost(gradient=swing_gradient)
    res = ilqr.solve(swing_problem(cost))
    assert res.success, res.message
    np.testing.assert_allclose(res.u, by_exact.u, rtol=0, atol=1e-7)
    # one call at the knot and 2 (n + m) at its perturbed points
    assert counters["gradient"].calls % (7 * PEND_N) == 0
    # and with a terminal gradient, its Hessian likewise
    cost = ilqr.Cost(
        swing_running,
        swing_terminal,
        gradient=swing_gradient,
        terminal_gradient=swing_terminal_gradient,
    )
    res = ilqr.solve(swing_problem(cost))
    np.testing.assert_allclose(res.u, by_exact.u, rtol=0, atol=1e-7)


def one_row(along):
    """The per-knot form of a vectorized callable: the same numbers."""

    def at(x, u, k):
        return tuple(None if p is None else p[0] for p in along(x[None], u[None], np.array([k])))

    return at


def test_vectorized_derivatives_equal_the_per_knot_ones_with_one_call_per_linearisation():
    per_knot = ilqr.solve(
        swing_problem(
            ilqr.Cost(
                swing_running,
                swing_terminal,
                gradient=one_row(swing_gradient_along),
                hessian=one_row(swing_hessian_along),
            )
        )
    )
    cost, c = counted_cost(
        gradient=swing_gradient_along, hessian=swing_hessian_along, vectorized=True
    )
    assert cost.vectorized
    res = ilqr.solve(swing_problem(cost))
    assert res.success
    np.testing.assert_array_equal(res.u, per_knot.u)
    assert res.cost == per_knot.cost
    linearisations = res.evaluations["cost_derivatives"] // (PEND_N + 1)
    assert c["gradient"].calls == c["hessian"].calls == linearisations
    assert c["gradient"].rows == linearisations * PEND_N
    # the gradient alone: one call per linearisation with 1 + 2 (n + m) rows a knot
    cost, c = counted_cost(gradient=swing_gradient_along, vectorized=True)
    res = ilqr.solve(swing_problem(cost))
    linearisations = res.evaluations["cost_derivatives"] // (PEND_N + 1)
    assert c["gradient"].calls == linearisations
    assert c["gradient"].rows == linearisations * PEND_N * 7
    by_rows = ilqr.solve(
        swing_problem(
            ilqr.Cost(swing_running, swing_terminal, gradient=one_row(swing_gradient_along))
        )
    )
    np.testing.assert_array_equal(res.u, by_rows.u)
    # and both agree with the scalar (math.sin) per-knot form to rounding
    scalar = ilqr.solve(
        swing_problem(
            ilqr.Cost(swing_running, swing_terminal, gradient=swing_gradient, hessian=swing_hessian)
        )
    )
    np.testing.assert_allclose(per_knot.u, scalar.u, rtol=1e-9, atol=0)


# a polynomial cost computes the same numbers one row or many at a time
def poly_running(x, u):
    return 0.5 * float(x @ x) + 0.25 * float(x[0] ** 4) + 0.5 * float(u @ u) + float(x[1] * u[0])


def poly_gradient(x, u):
    return np.array([x[0] + x[0] ** 3, x[1] + u[0]]), np.array([u[0] + x[1]])


def poly_gradient_along(xs, us):
    return np.stack([xs[:, 0] + xs[:, 0] ** 3, xs[:, 1] + us[:, 0]], axis=1), us + xs[:, 1:2]


def poly_problem(cost) -> ilqr.Problem:
    return ilqr.Problem(ilqr.LinearDynamics(A2, B2), cost, x0=[1.5, -0.5], horizon=30, dt=DT)


def test_vectorized_gradient_differences_equal_the_per_knot_ones_bit_for_bit():
    terminal = lambda x: 5.0 * float(x @ x)  # noqa: E731
    a = ilqr.solve(poly_problem(ilqr.Cost(poly_running, terminal, gradient=poly_gradient)))
    cost = ilqr.Cost(poly_running, terminal, gradient=poly_gradient_along, vectorized=True)
    assert not cost.time_indexed
    b = ilqr.solve(poly_problem(cost))
    assert a.success
    np.testing.assert_array_equal(b.u, a.u)
    assert b.cost == a.cost and b.nit == a.nit


def test_a_vectorized_cost_is_called_with_one_row_where_one_knot_is_asked_for():
    # the ODE method asks for the cost's derivatives point by point
    terminal = lambda x: 5.0 * float(x @ x)  # noqa: E731
    rows = []

    def gradient(xs, us):
        rows.append(xs.shape)
        return poly_gradient_along(xs, us)

    cost = ilqr.Cost(poly_running, terminal, gradient=gradient, vectorized=True)
    per_knot = ilqr.Cost(poly_running, terminal, gradient=poly_gradient)
    a = ilqr.solve(poly_problem(cost), method="ode")
    b = ilqr.solve(poly_problem(per_knot), method="ode")
    assert (7, 2) in set(rows)
    np.testing.assert_array_equal(a.u, b.u)


# --- which callables get k -------------------------------------------------


class WithK:
    def __call__(self, x, u, k):
        return 0.0


def two(x, u):
    return 0.0


def three(x, u, k):
    return 0.0


@pytest.mark.parametrize(
    "running, takes_k",
    [
        (two, False),
        (three, True),
        # a default is a parameter of its own (the loop-variable idiom), not k
        (lambda x, u, w=1.0: 0.0, False),
        (lambda x, u, k, w=1.0: 0.0, True),
        (lambda *args: 0.0, False),
        (lambda x, u, *args: 0.0, False),
        (WithK(), True),
        (functools.partial(lambda w, x, u, k: 0.0, 1.0), True),
        (functools.partial(lambda w, x, u: 0.0, 1.0), False),
        (max, False),  # no readable signature: called with (x, u)
    ],
)
def test_the_index_is_passed_when_the_signature_requires_a_third_argument(running, takes_k):
    cost = ilqr.Cost(running, lambda x: 0.0)
    assert cost.time_indexed is takes_k
    assert repr(cost).startswith(f"Cost(running({'x, u, k' if takes_k else 'x, u'})")


def test_each_derivative_callable_is_read_on_its_own():
    seen = {}

    def gradient(x, u):
        seen["gradient"] = True
        return poly_gradient(x, u)

    def hessian(x, u, k):
        seen["hessian k"] = k
        return np.array([[1.0 + 3 * x[0] ** 2, 0.0], [0.0, 1.0]]), np.eye(1), [[0.0, 1.0]]

    cost = ilqr.Cost(poly_running, lambda x: 0.0, gradient=gradient, hessian=hessian)
    assert repr(cost) == "Cost(running(x, u), terminal(x), gradient(x, u), hessian(x, u, k))"
    ilqr.solve(poly_problem(cost), max_iter=2)
    assert seen["gradient"] and seen["hessian k"] in range(30)


def test_repr_names_the_forms():
    cost = ilqr.Cost(
        three,
        lambda x: 0.0,
        gradient=track_gradient_along,
        terminal_gradient=track_terminal_gradient,
        vectorized=True,
    )
    assert repr(cost) == (
        "Cost(running(x, u, k), terminal(x), gradient(xs, us, ks), terminal_gradient(x), "
        "vectorized=True)"
    )


# --- errors name the callable ----------------------------------------------


def _solve_with(**kw):
    cost = ilqr.Cost(poly_running, lambda x: 0.0, **kw)
    return ilqr.solve(poly_problem(cost), max_iter=3)


@pytest.mark.parametrize(
    "kw, exc, words",
    [
        (
            dict(gradient=lambda x, u: (np.zeros(3), np.zeros(1))),
            ValueError,
            ["cost gradient(x, u)[0] (l_x)", "(2,)", "(3,)"],
        ),
        (
            dict(gradient=lambda x, u, k: (np.zeros(2), np.zeros((1, 1)))),
            ValueError,
            ["cost gradient(x, u, k)[1] (l_u)", "(1,)", "(1, 1)"],
        ),
        (dict(gradient=lambda x, u: np.zeros(3)), TypeError, ["cost gradient(x, u)", "(l_x, l_u)"]),
        (
            dict(gradient=lambda x, u: (np.zeros(2, complex), np.zeros(1))),
            TypeError,
            ["cost gradient(x, u)[0] (l_x)", "complex"],
        ),
        (
            dict(gradient=poly_gradient, hessian=lambda x, u: (np.eye(2), np.eye(1))),
            TypeError,
            ["cost hessian(x, u)", "(l_xx, l_uu, l_ux)"],
        ),
        (
            dict(gradient=poly_gradient, hessian=lambda x, u: (np.eye(2), np.eye(1), np.eye(2))),
            ValueError,
            ["cost hessian(x, u)[2] (l_ux)", "(1, 2)", "(2, 2)"],
        ),
        (
            dict(gradient=lambda xs, us: (xs, us[0]), vectorized=True),
            ValueError,
            ["cost gradient(xs, us)[1] (l_u)", "(210, 1)"],
        ),
        (
            dict(
                gradient=poly_gradient_along,
                hessian=lambda xs, us: (np.eye(2), np.ones((len(xs), 1, 1)), None),
                vectorized=True,
            ),
            ValueError,
            ["cost hessian(xs, us)[0] (l_xx)", "(30, 2, 2)", "(2, 2)"],
        ),
        (
            dict(terminal_gradient=lambda x: np.zeros(3)),
            ValueError,
            ["cost terminal_gradient(x)", "(2,)"],
        ),
        (
            dict(terminal_gradient=lambda x: x, terminal_hessian=lambda x: "h"),
            TypeError,
            ["cost terminal_hessian(x)"],
        ),
    ],
)
def test_bad_derivative_results_name_the_callable_and_the_shape(kw, exc, words):
    with pytest.raises(exc) as info:
        _solve_with(**kw)
    for w in words:
        assert w in str(info.value)


def test_a_running_cost_with_k_that_returns_no_number_is_named():
    cost = ilqr.Cost(lambda x, u, k: "cheap", lambda x: 0.0)
    with pytest.raises(TypeError, match=r"cost running\(x, u, k\) must return a real number"):
        ilqr.solve(poly_problem(cost))


class Boom(Exception):
    pass


def boom(*args):
    raise Boom("from the callable")


@pytest.mark.parametrize(
    "kw",
    [
        dict(gradient=boom),
        dict(gradient=poly_gradient, hessian=boom),
        dict(gradient=boom, vectorized=True),
        dict(gradient=poly_gradient_along, hessian=boom, vectorized=True),
        dict(terminal_gradient=boom),
        dict(terminal_gradient=lambda x: x, terminal_hessian=boom),
    ],
)
def test_an_exception_in_a_derivative_callable_reaches_the_caller_unchanged(kw):
    with pytest.raises(Boom, match="from the callable") as info:
        _solve_with(**kw)
    assert type(info.value) is Boom


@pytest.mark.parametrize(
    "kw, exc, match",
    [
        (dict(gradient=3), TypeError, "gradient: expected a callable, got int"),
        (dict(gradient=two, hessian="h"), TypeError, "hessian: expected a callable"),
        (dict(hessian=two), ValueError, "hessian: needs a gradient"),
        (dict(terminal_hessian=two), ValueError, "terminal_hessian: needs a terminal_gradient"),
        (dict(vectorized=True), ValueError, "vectorized: True needs a gradient"),
        (dict(terminal_gradient=[1.0]), TypeError, "terminal_gradient: expected a callable"),
    ],
)
def test_bad_arguments_are_named(kw, exc, match):
    with pytest.raises(exc, match=match):
        ilqr.Cost(two, lambda x: 0.0, **kw)


def test_a_cost_with_derivatives_pickles_and_solves_bit_identically():
    cost = ilqr.Cost(
        swing_running,
        swing_terminal,
        gradient=swing_gradient_along,
        hessian=swing_hessian_along,
        terminal_gradient=swing_terminal_gradient,
        terminal_hessian=swing_terminal_hessian,
        vectorized=True,
    )
    again = pickle.loads(pickle.dumps(cost))
    assert repr(again) == repr(cost) and again.vectorized and again.time_indexed
    a, b = ilqr.solve(swing_problem(cost)), ilqr.solve(swing_problem(again))
    np.testing.assert_array_equal(a.u, b.u)
