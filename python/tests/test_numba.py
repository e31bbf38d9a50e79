"""ilqr.numba: plain functions compiled by numba give the solves of the
built-in models and of the same functions as Python callables, run without
the GIL, and fail as other callables do."""

from __future__ import annotations

import pickle
import sys
import threading
import time

import numpy as np
import pytest

import ilqr
import ilqr.numba as inb

numba = pytest.importorskip("numba", reason="numba is not installed (pip install ilqr[numba])")

import numba_models as nm  # noqa: E402  (after the skip: it needs no numba, the tests do)


def pendulum(dynamics, objective=None, **kw):
    problem = ilqr.problems.pendulum_swing_up(dynamics=dynamics, **kw)
    if objective is not None:
        problem.objective = objective
    return problem


def torque_arm(dynamics, **kw):
    return ilqr.problems.torque_arm_reach(dynamics=dynamics, **kw)


def assert_same_solve(a, b, atol=1e-9):
    assert a.status == b.status and a.nit == b.nit
    assert abs(a.cost - b.cost) <= atol * max(1.0, abs(b.cost))
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=atol)
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=atol)


PENDULUMS = {
    "returning": lambda: inb.ContinuousDynamics(nm.pendulum, 2, 1, jacobian=nm.pendulum_jacobian),
    "in place": lambda: inb.ContinuousDynamics(
        nm.pendulum_inplace, 2, 1, jacobian=nm.pendulum_jacobian_inplace, inplace=True
    ),
    "finite differences": lambda: inb.ContinuousDynamics(nm.pendulum, 2, 1),
}


@pytest.mark.parametrize("form", PENDULUMS)
@pytest.mark.parametrize("method", ["ilqr", "ddp", "ilqr_paper"])
def test_numba_pendulum_equals_the_built_in_and_the_python_callables(form, method):
    builtin = ilqr.solve(ilqr.problems.pendulum_swing_up(), method=method)
    compiled = ilqr.solve(pendulum(PENDULUMS[form]()), method=method)
    assert compiled.success, compiled.message
    assert_same_solve(compiled, builtin, atol=1e-8 if form == "finite differences" else 1e-9)
    python = ilqr.ContinuousDynamics(
        nm.pendulum, 2, 1, jacobian=None if form == "finite differences" else nm.pendulum_jacobian
    )
    assert_same_solve(compiled, ilqr.solve(pendulum(python), method=method), atol=1e-12)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_numba_torque_arm_equals_the_built_in(integrator):
    arm = inb.ContinuousDynamics(
        nm.torque_arm_inplace, 4, 2, jacobian=nm.torque_arm_jacobian_inplace, inplace=True
    )
    # the hand-written Jacobian is the exact one: it agrees with differences
    x, u = np.array([0.3, 1.1, 0.7, -0.4]), np.array([0.2, -0.5])
    exact = [np.zeros((4, 4)), np.zeros((4, 2))]
    nm.torque_arm_jacobian_inplace(x, u, *exact)
    h, z = 1e-6, np.concatenate([x, u])
    for j in range(6):
        dz = np.zeros(6)
        dz[j] = h
        plus, minus = np.zeros(4), np.zeros(4)
        nm.torque_arm_inplace((z + dz)[:4], (z + dz)[4:], plus)
        nm.torque_arm_inplace((z - dz)[:4], (z - dz)[4:], minus)
        column = exact[0][:, j] if j < 4 else exact[1][:, j - 4]
        np.testing.assert_allclose(column, (plus - minus) / (2 * h), atol=1e-7)
    builtin = ilqr.solve(ilqr.problems.torque_arm_reach(integrator=integrator))
    assert_same_solve(ilqr.solve(torque_arm(arm, integrator=integrator)), builtin)


def speed_example():
    """examples/python_callables_speed.py, imported by its path."""
    import importlib.util
    import pathlib

    path = pathlib.Path(__file__).resolve().parents[2] / "examples" / "python_callables_speed.py"
    spec = importlib.util.spec_from_file_location("python_callables_speed", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # NamedTuple needs its module registered
    spec.loader.exec_module(module)
    return module


def test_the_speed_examples_hand_written_jacobians_are_exact():
    # the benchmark's "with its Jacobian" rows (BENCHMARKS.md): each hand-written
    # Jacobian agrees with central differences of its f at random points, and
    # compiled it gives the finite-difference solve (trajax's acrobot included)
    speed = speed_example()
    rng = np.random.default_rng(29)
    for model in speed.three_models():
        n, m = model.n, model.m
        for _ in range(5):
            x, u = rng.normal(size=n), rng.normal(size=m)
            exact = [np.zeros((n, n)), np.zeros((n, m))]
            model.jacobian_out(x, u, *exact)
            z, h = np.concatenate([x, u]), 1e-6
            for j in range(n + m):
                dz = np.zeros(n + m)
                dz[j] = h
                plus, minus = z + dz, z - dz
                diff = model.xdot(plus[:n], plus[n:]) - model.xdot(minus[:n], minus[n:])
                column = exact[0][:, j] if j < n else exact[1][:, j - n]
                np.testing.assert_allclose(column, diff / (2 * h), rtol=1e-6, atol=1e-6)
        with_jacobian = inb.ContinuousDynamics(
            model.xdot_out, n, m, jacobian=model.jacobian_out, inplace=True
        )
        differenced = inb.ContinuousDynamics(model.xdot_out, n, m, inplace=True)
        a = ilqr.solve(model.problem(with_jacobian))
        assert a.success
        assert_same_solve(a, ilqr.solve(model.problem(differenced)), atol=1e-7)
        if model.builtin is not None:
            assert_same_solve(a, ilqr.solve(model.builtin), atol=1e-9)
        else:  # trajax's test asserts its objective is at most 44.5133
            assert a.cost <= 44.5133


def linear_step(x, u, k):
    # time-varying: x_next = A_k x + B u with A_k = [[1, dt], [-w_k^2 dt, 1]]
    w2 = 1.0 + 0.1 * k
    return np.array([x[0] + 0.1 * x[1], x[1] - 0.1 * w2 * x[0] + 0.1 * u[0]])


def linear_jacobian(x, u, k):
    w2 = 1.0 + 0.1 * k
    return np.array([[1.0, 0.1], [-0.1 * w2, 1.0]]), np.array([[0.0], [0.1]])


def test_time_dependent_discrete_dynamics_equal_time_varying_linear_dynamics():
    horizon = 20
    A = np.array([[[1.0, 0.1], [-0.1 * (1.0 + 0.1 * k), 1.0]] for k in range(horizon)])
    B = np.tile([[0.0], [0.1]], (horizon, 1, 1))
    cost = ilqr.QuadraticCost(Q=[1, 1], R=[0.1], Qf=[10, 10], x_target=[1, 0])

    def solve(dynamics):
        return ilqr.solve(ilqr.Problem(dynamics, cost, x0=[0, 0], horizon=horizon))

    reference = solve(ilqr.LinearDynamics(A, B))
    for dynamics in [
        inb.DiscreteDynamics(linear_step, 2, 1),
        inb.DiscreteDynamics(linear_step, 2, 1, jacobian=linear_jacobian),
        ilqr.DiscreteDynamics(linear_step, 2, 1),
        ilqr.DiscreteDynamics(linear_step, 2, 1, jacobian=linear_jacobian),
    ]:
        r = solve(dynamics)
        assert r.success and r.nit <= 2
        np.testing.assert_allclose(r.u, reference.u, rtol=0, atol=1e-8)


def oscillator(x, u, k):
    # time-dependent continuous dynamics: xdot = (v, -w_k^2 p + u), w_k^2 = 1 + 0.1 k
    return np.array([x[1], -(1.0 + 0.1 * k) * x[0] + u[0]])


def oscillator_jacobian(x, u, k):
    return np.array([[0.0, 1.0], [-(1.0 + 0.1 * k), 0.0]]), np.array([[0.0], [1.0]])


def rk4_oscillator(x, u, k, dt=0.1):
    # RK4 with k held within the step
    k1 = oscillator(x, u, k)
    k2 = oscillator(x + dt / 2 * k1, u, k)
    k3 = oscillator(x + dt / 2 * k2, u, k)
    k4 = oscillator(x + dt * k3, u, k)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_time_dependent_continuous_dynamics_hold_k_within_a_step():
    horizon = 20
    cost = ilqr.QuadraticCost(Q=[1, 1], R=[0.1], Qf=[10, 10], x_target=[1, 0], dt=1.0)

    def solve(dynamics, **kw):
        return ilqr.solve(ilqr.Problem(dynamics, cost, x0=[0, 0], horizon=horizon, **kw))

    # explicit Euler with dt = 0.1 is linear_step: the time-varying linear optimum
    A = np.array([[[1.0, 0.1], [-0.1 * (1.0 + 0.1 * k), 1.0]] for k in range(horizon)])
    B = np.tile([[0.0], [0.1]], (horizon, 1, 1))
    reference = solve(ilqr.LinearDynamics(A, B))
    rk4 = solve(ilqr.DiscreteDynamics(rk4_oscillator, 2, 1))
    forms = [
        (inb.ContinuousDynamics, {}),
        (inb.ContinuousDynamics, {"jacobian": oscillator_jacobian}),
        (ilqr.ContinuousDynamics, {}),
        (ilqr.ContinuousDynamics, {"jacobian": oscillator_jacobian}),
    ]
    for cls, kw in forms:
        euler = solve(cls(oscillator, 2, 1, **kw), dt=0.1)
        assert euler.success and euler.nit <= 2
        np.testing.assert_allclose(euler.u, reference.u, rtol=0, atol=1e-8)
        r = solve(cls(oscillator, 2, 1, **kw), dt=0.1, integrator="rk4")
        assert r.success
        np.testing.assert_allclose(r.u, rk4.u, rtol=0, atol=1e-8)
    with pytest.raises(ValueError, match=r"vectorized: time-dependent continuous dynamics"):
        ilqr.ContinuousDynamics(oscillator, 2, 1, jacobian=oscillator_jacobian, vectorized=True)


# a cart-pole-like cost, non-quadratic, with a time index
def running(x, u, k):
    return 0.01 * (1.0 + np.cos(x[0])) * (1.0 + 0.01 * k) + 0.5e-2 * u[0] ** 2 + 1e-3 * x[1] ** 2


def terminal(x):
    return 10.0 * (1.0 + np.cos(x[0])) + x[1] ** 2


def gradient(x, u, k):
    lx = np.array([-0.01 * np.sin(x[0]) * (1.0 + 0.01 * k), 2e-3 * x[1]])
    return lx, np.array([1e-2 * u[0]])


def hessian(x, u, k):
    lxx = np.array([[-0.01 * np.cos(x[0]) * (1.0 + 0.01 * k), 0.0], [0.0, 2e-3]])
    return lxx, np.array([[1e-2]]), np.zeros((1, 2))


def gradient_inplace(x, u, k, lx, lu):
    lx[0] = -0.01 * np.sin(x[0]) * (1.0 + 0.01 * k)
    lx[1] = 2e-3 * x[1]
    lu[0] = 1e-2 * u[0]


def hessian_inplace(x, u, k, lxx, luu, lux):
    lxx[0, 0] = -0.01 * np.cos(x[0]) * (1.0 + 0.01 * k)
    lxx[1, 1] = 2e-3
    luu[0, 0] = 1e-2


def terminal_gradient(x):
    return np.array([-10.0 * np.sin(x[0]), 2.0 * x[1]])


def terminal_hessian(x):
    return np.array([[-10.0 * np.cos(x[0]), 0.0], [0.0, 2.0]])


COSTS = {
    "values only": (dict(), 1e-6),
    "derivatives": (
        dict(
            gradient=gradient,
            hessian=hessian,
            terminal_gradient=terminal_gradient,
            terminal_hessian=terminal_hessian,
        ),
        1e-9,
    ),
    "gradients only": (dict(gradient=gradient, terminal_gradient=terminal_gradient), 1e-7),
}


@pytest.mark.parametrize("form", COSTS)
def test_numba_cost_equals_the_python_cost(form):
    kw, atol = COSTS[form]
    dynamics = inb.ContinuousDynamics(nm.pendulum, 2, 1, jacobian=nm.pendulum_jacobian)
    problems = [
        pendulum(dynamics, objective=cost)
        for cost in (inb.Cost(running, terminal, **kw), ilqr.Cost(running, terminal, **kw))
    ]
    compiled, python = (ilqr.solve(p, max_iter=50) for p in problems)
    assert compiled.nit > 2
    # finite differences of the same functions: the same numbers in Rust as in Python
    assert_same_solve(compiled, python, atol=1e-12)
    if form != "derivatives":
        exact = ilqr.solve(
            pendulum(dynamics, objective=inb.Cost(running, terminal, **COSTS["derivatives"][0])),
            max_iter=50,
        )
        np.testing.assert_allclose(compiled.u, exact.u, rtol=0, atol=atol * 1e3)


def test_numba_cost_in_place_equals_returning():
    dynamics = inb.ContinuousDynamics(nm.pendulum, 2, 1)
    returning = inb.Cost(running, terminal, gradient=gradient, hessian=hessian)
    in_place = inb.Cost(
        running, terminal, gradient=gradient_inplace, hessian=hessian_inplace, inplace=True
    )
    assert in_place.time_indexed
    a, b = (ilqr.solve(pendulum(dynamics, objective=c)) for c in (returning, in_place))
    assert_same_solve(a, b, atol=0)


def interpreted():
    """True when run by the interpreter; False in numba-compiled code."""
    return True


@numba.extending.overload(interpreted)
def _compiled_interpreted():
    return lambda: False


pendulum_inplace = numba.njit(nm.pendulum_inplace)


def pendulum_never_interpreted(x, u, xdot):
    if interpreted():
        raise AssertionError("the compiled pendulum was run by the interpreter")
    pendulum_inplace(x, u, xdot)


def test_compiled_models_make_no_python_call():
    dynamics = inb.ContinuousDynamics(pendulum_never_interpreted, 2, 1, inplace=True)
    for method in ilqr.METHODS:
        if method != "ilqg":
            assert ilqr.solve(pendulum(dynamics), method=method, max_iter=5).nit >= 1
    # the check can fail: the same function run by the interpreter raises
    with pytest.raises(AssertionError, match="run by the interpreter"):
        pendulum_never_interpreted(np.zeros(2), np.zeros(1), np.zeros(2))


def test_compiled_models_run_without_the_gil():
    # a problem long enough that the solve takes a while, a thread counting meanwhile
    problem = pendulum(PENDULUMS["finite differences"](), horizon=4000, dt=0.0005)
    counts = []
    done = threading.Event()

    def count():
        n = 0
        while not done.is_set():
            n += 1
            if n % 1000 == 0:
                counts.append(time.perf_counter())

    t = threading.Thread(target=count)
    t.start()
    try:
        start = time.perf_counter()
        r = ilqr.solve(problem, max_iter=10)
        end = time.perf_counter()
    finally:
        done.set()
        t.join()
    assert r.nit >= 1
    during = [c for c in counts if start < c < end]
    # the counting thread held the GIL for most of the solve: it counted at
    # least a few thousand times while Rust ran the compiled model
    assert len(during) >= 5, (len(during), end - start)


def nan_beyond(x, u):
    if u[0] > 1.0:
        return np.array([np.nan, np.nan])
    return np.array([x[1], u[0]])


class Boom(Exception):
    pass


def raises_beyond(x, u):
    if x[0] > 1.0:
        raise Boom("x[0] is beyond 1")
    return np.array([x[1], u[0]])


def test_nan_from_a_compiled_model_ends_the_solve_as_non_finite():
    # NaN in the rollout of the initial controls, as from a Python callable
    cost = ilqr.QuadraticCost(Q=[0, 0], R=[1e-2], Qf=[10, 1], x_target=[3, 0])
    results = []
    for dynamics in (inb.ContinuousDynamics, ilqr.ContinuousDynamics):
        problem = ilqr.Problem(
            dynamics(nan_beyond, 2, 1), cost, x0=[0, 0], horizon=50, dt=0.05, initial_control=2.0
        )
        results.append(ilqr.solve(problem))
    compiled, python = results
    assert compiled.status == "non_finite" and not compiled.success
    assert (compiled.status, compiled.nit, compiled.message) == (
        python.status,
        python.nit,
        python.message,
    )


def test_an_exception_in_a_compiled_model_reaches_the_caller_unchanged():
    cost = ilqr.QuadraticCost(Q=[0, 0], R=[1e-2], Qf=[10, 1], x_target=[3, 0])
    problem = ilqr.Problem(
        inb.ContinuousDynamics(raises_beyond, 2, 1), cost, x0=[0, 0], horizon=50, dt=0.05
    )
    with pytest.raises(Boom, match="x\\[0\\] is beyond 1"):
        ilqr.solve(problem)


def three_values(x, u):
    return np.array([x[1], u[0], 0.0])


def returns_a_dict(x, u):
    return {"xdot": x}


def bad_jacobian(x, u):
    return np.zeros((2, 2)), np.zeros((2, 2))


def test_wrong_results_and_uncompilable_functions_name_the_function():
    cost = ilqr.QuadraticCost(Q=[0, 0], R=[1e-2], Qf=[10, 1], x_target=[3, 0])

    def solve(dynamics):
        return ilqr.solve(ilqr.Problem(dynamics, cost, x0=[0, 0], horizon=5, dt=0.05))

    with pytest.raises(ValueError, match=r"f\(x, u\) must return an array of shape \(n,\).*n = 2"):
        solve(inb.ContinuousDynamics(three_values, 2, 1))
    with pytest.raises(ValueError, match=r"jacobian\(x, u\) must return a tuple.*\(n, m\)"):
        solve(inb.ContinuousDynamics(nm.pendulum, 2, 1, jacobian=bad_jacobian))
    with pytest.raises(
        inb.CompilationError,
        match=r"f: numba cannot compile f\(x, u\) "
        r"\(returns_a_dict\)",
    ) as e:
        inb.ContinuousDynamics(returns_a_dict, 2, 1)
    assert isinstance(e.value.__cause__, numba.core.errors.NumbaError)
    with pytest.raises(TypeError, match="f: expected a callable, got int"):
        inb.DiscreteDynamics(3, 2, 1)
    with pytest.raises(TypeError, match="inplace: expected True or False"):
        inb.DiscreteDynamics(linear_step, 2, 1, inplace=1)
    with pytest.raises(ValueError, match="state_dim: must be at least 1"):
        inb.DiscreteDynamics(linear_step, 0, 1)
    with pytest.raises(TypeError, match=r"jacobian: expected a function jacobian\(x, u, out1"):
        inb.ContinuousDynamics(
            nm.pendulum_inplace, 2, 1, jacobian=nm.pendulum_jacobian, inplace=True
        )
    with pytest.raises(TypeError, match="f: expected a function compiled by ilqr.numba"):
        ilqr._ilqr.CompiledDiscreteDynamics((nm.pendulum, None, "f", False, ""), 2, 1)


def test_without_numba_the_error_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "numba", None)
    with pytest.raises(ImportError, match=r"pip install ilqr\[numba\]"):
        inb.ContinuousDynamics(nm.pendulum, 2, 1)


def test_compiled_models_pickle_and_work_everywhere():
    dynamics = PENDULUMS["in place"]()
    cost = inb.Cost(running, terminal, gradient=gradient, hessian=hessian)
    problem = pendulum(dynamics, objective=cost, horizon=60, dt=0.02)
    again = pickle.loads(pickle.dumps(problem))
    assert isinstance(again.dynamics, inb.ContinuousDynamics)
    assert isinstance(again.objective, inb.Cost)
    a, b = ilqr.solve(problem), ilqr.solve(again)
    assert_same_solve(a, b, atol=0)
    assert "ilqr.numba.Cost(running, terminal, gradient, hessian)" == repr(cost)
    # solve_many on two threads, simulate, MPC
    starts = [np.zeros((60, 1)), np.full((60, 1), 0.1)]
    batch = ilqr.solve_many(problem, starts, threads=2)
    for start, r in zip(starts, batch):
        assert_same_solve(r, ilqr.solve(problem, u_init=start), atol=0)
    problem.noise = ilqr.noise.additive([1e-3, 1e-3], control_dim=1)
    sim = ilqr.simulate(problem, a, trials=20, seed=0)
    assert np.all(np.isfinite(sim.x))
    problem.objective = ilqr.problems.pendulum_swing_up().objective
    mpc = ilqr.MPC(problem)
    u = mpc.step(np.array([0.01, 0.0]), 0)
    assert np.all(np.isfinite(u))
