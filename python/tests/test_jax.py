"""Dynamics and costs written with jax.numpy (``ilqr.jax``): exact derivatives
from JAX, the same solves as hand-written callables and the built-in models."""

from __future__ import annotations

import copy
import math
import pickle
import subprocess
import sys

import numpy as np
import pytest

import ilqr

jax = pytest.importorskip("jax", reason="ilqr.jax needs JAX (pip install 'ilqr[jax]')")
import jax.numpy as jnp  # noqa: E402

import ilqr.jax  # noqa: E402

# --- the pendulum of ilqr.models.Pendulum (mass 1, length 1) ----------------
G_L, FRICTION = 9.8, 0.01


def pendulum_xdot(x, u):
    return jnp.array([x[1], G_L * jnp.sin(x[0]) - FRICTION * x[1] + u[0]])


def pendulum_xdot_np(x, u):
    return np.array([x[1], G_L * np.sin(x[0]) - FRICTION * x[1] + u[0]])


def pendulum_jacobian_np(x, u):
    return np.array([[0.0, 1.0], [G_L * np.cos(x[0]), -FRICTION]]), np.array([[0.0], [1.0]])


def pendulum_jacobian_along_np(xs, us):
    fx = np.zeros((len(xs), 2, 2))
    fx[:, 0, 1] = 1.0
    fx[:, 1, 0] = G_L * np.cos(xs[:, 0])
    fx[:, 1, 1] = -FRICTION
    return fx, np.broadcast_to(np.array([[0.0], [1.0]]), (len(xs), 2, 1))


def pendulum_step(x, u):
    return x + 0.01 * pendulum_xdot(x, u)


# the swing-up's objective (ilqr.problems.pendulum_swing_up: Q = 0, R = 1e-5,
# Qf = I, target 0, dt = 0.01) as functions
def pendulum_running(x, u):
    return 0.01 * 0.5 * 1e-5 * jnp.dot(u, u)


def pendulum_terminal(x):
    return 0.5 * jnp.dot(x, x)


# --- the torque arm of ilqr.models.TorqueArm (docs/models.md section 2) ------
A1, A2, A3 = 0.025 + 0.045 + 1.0 * 0.3**2, 1.0 * 0.3 * 0.16, 0.045
ARM_FRICTION = np.array([[0.05, 0.025], [0.025, 0.05]])


def arm_xdot(x, u):
    q2, w = x[1], x[2:]
    c2, s2 = jnp.cos(q2), jnp.sin(q2)
    mass = jnp.array([[A1 + 2 * A2 * c2, A3 + A2 * c2], [A3 + A2 * c2, A3]])
    coriolis = A2 * s2 * jnp.array([-w[1] * (2 * w[0] + w[1]), w[0] ** 2])
    acc = jnp.linalg.solve(mass, u - coriolis - ARM_FRICTION @ w)
    return jnp.concatenate([w, acc])


# --- a time-dependent cost: tracking a reference, as QuadraticCost's x_ref ---
N_TRACK = 30
X_REF = np.stack([np.linspace(0.0, 1.0, N_TRACK + 1), np.full(N_TRACK + 1, 0.5)], axis=1)
Q_TRACK, R_TRACK, QF_TRACK = np.array([1.0, 0.1]), 1e-2, np.array([10.0, 1.0])


def tracking_running(x, u, k):
    d = x - jnp.asarray(X_REF)[k]
    return 0.1 * 0.5 * (jnp.dot(Q_TRACK * d, d) + R_TRACK * jnp.dot(u, u))


def tracking_terminal(x):
    d = x - X_REF[-1]
    return 0.5 * jnp.dot(QF_TRACK * d, d)


def double_integrator_step(x, u):
    return jnp.array([x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]])


def callables_of(dynamics):
    """The callables the binding calls: ``f`` and the vectorized Jacobian."""
    f, _, _, jacobian = dynamics.__reduce__()[1][:4]
    return f, jacobian


def central_differences(f, x, u, h=1e-6):
    z = np.concatenate([x, u])
    n = len(x)
    columns = []
    for j in range(len(z)):
        e = np.zeros_like(z)
        e[j] = h
        zp, zm = z + e, z - e
        columns.append((f(zp[:n], zp[n:]) - f(zm[:n], zm[n:])) / (2 * h))
    jac = np.stack(columns, axis=1)
    return jac[:, :n], jac[:, n:]


def assert_same_solve(r, ref, tol=1e-9):
    assert r.status == ref.status and r.nit == ref.nit
    assert r.cost == pytest.approx(ref.cost, rel=tol, abs=tol)
    scale = max(1.0, float(np.abs(ref.u).max()))
    np.testing.assert_allclose(r.u, ref.u, rtol=0, atol=tol * scale)
    np.testing.assert_allclose(r.x, ref.x, rtol=0, atol=tol * max(1.0, np.abs(ref.x).max()))


def test_jacobians_equal_hand_written_ones_and_finite_differences():
    rng = np.random.default_rng(0)
    f, jacobian = callables_of(ilqr.jax.ContinuousDynamics(pendulum_xdot, 2, 1))
    xs, us = rng.uniform(-3, 3, (20, 2)), rng.uniform(-3, 3, (20, 1))
    a, b = jacobian(xs, us)
    assert a.shape == (20, 2, 2) and b.shape == (20, 2, 1) and a.dtype == np.float64
    ha, hb = pendulum_jacobian_along_np(xs, us)
    np.testing.assert_allclose(a, ha, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b, hb, rtol=0, atol=1e-12)
    for k in range(len(xs)):
        np.testing.assert_allclose(f(xs[k], us[k]), pendulum_xdot_np(xs[k], us[k]), atol=1e-14)
        fa, fb = central_differences(f, xs[k], us[k])
        np.testing.assert_allclose(a[k], fa, rtol=0, atol=1e-6)
        np.testing.assert_allclose(b[k], fb, rtol=0, atol=1e-6)


def test_torque_arm_jacobians_equal_finite_differences():
    rng = np.random.default_rng(1)
    f, jacobian = callables_of(ilqr.jax.ContinuousDynamics(arm_xdot, 4, 2))
    xs, us = rng.uniform(-2, 2, (10, 4)), rng.uniform(-2, 2, (10, 2))
    a, b = jacobian(xs, us)
    for k in range(len(xs)):
        fa, fb = central_differences(f, xs[k], us[k])
        np.testing.assert_allclose(a[k], fa, rtol=0, atol=1e-6)
        np.testing.assert_allclose(b[k], fb, rtol=0, atol=1e-6)


def test_cost_derivatives_equal_hand_written_ones():
    cost = ilqr.jax.Cost(tracking_running, tracking_terminal)
    parts = cost.__reduce__()[1]
    running, terminal, gradient, hessian, t_gradient, t_hessian, vectorized, total = parts
    assert vectorized and cost.time_indexed
    rng = np.random.default_rng(2)
    xs, us, ks = rng.normal(size=(N_TRACK, 2)), rng.normal(size=(N_TRACK, 1)), np.arange(N_TRACK)
    gx, gu = gradient(xs, us, ks)
    np.testing.assert_allclose(gx, 0.1 * Q_TRACK * (xs - X_REF[:-1]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(gu, 0.1 * R_TRACK * us, rtol=0, atol=1e-12)
    hxx, huu, hux = hessian(xs, us, ks)
    np.testing.assert_allclose(hxx, np.broadcast_to(np.diag(0.1 * Q_TRACK), (N_TRACK, 2, 2)))
    np.testing.assert_allclose(huu, np.full((N_TRACK, 1, 1), 0.1 * R_TRACK), rtol=1e-15)
    np.testing.assert_array_equal(hux, np.zeros((N_TRACK, 1, 2)))
    x = np.array([0.3, -0.2])
    np.testing.assert_allclose(t_gradient(x), QF_TRACK * (x - X_REF[-1]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(t_hessian(x), np.diag(QF_TRACK), rtol=0, atol=1e-12)
    assert running(xs[3], us[3], 3) == pytest.approx(
        0.05 * (Q_TRACK @ (xs[3] - X_REF[3]) ** 2 + R_TRACK * us[3, 0] ** 2), rel=1e-14
    )
    assert isinstance(terminal(x), float)
    # the whole trajectory's cost in one call, from step `first` on
    states = rng.normal(size=(11, 2))
    expected = sum(running(states[k], us[k], 5 + k) for k in range(10)) + terminal(states[10])
    assert total(states, us[:10], 5) == pytest.approx(expected, rel=1e-13)


@pytest.mark.parametrize(
    "integrator, method",
    [
        ("euler", "ilqr"),
        ("semi-implicit-euler", "ilqr"),
        ("rk4", "ilqr"),
        ("euler", "ddp"),
        ("euler", "ode"),
    ],
)
def test_pendulum_solves_as_plain_callables_and_the_builtin_model(integrator, method):
    def problem(dynamics):
        return ilqr.problems.pendulum_swing_up(dynamics=dynamics, integrator=integrator)

    plain = ilqr.ContinuousDynamics(
        pendulum_xdot_np, 2, 1, jacobian=pendulum_jacobian_along_np, nq=1, vectorized=True
    )
    with_jax = ilqr.jax.ContinuousDynamics(pendulum_xdot, 2, 1, nq=1)
    assert isinstance(with_jax, ilqr.ContinuousDynamics) and with_jax.vectorized
    r = ilqr.solve(problem(with_jax), method=method)
    assert r.success, r.message
    assert_same_solve(r, ilqr.solve(problem(plain), method=method))
    assert_same_solve(r, ilqr.solve(problem(ilqr.models.Pendulum()), method=method))


def test_pendulum_with_a_jax_cost_solves_as_the_quadratic_cost():
    builtin = ilqr.solve(ilqr.problems.pendulum_swing_up())
    p = ilqr.problems.pendulum_swing_up(dynamics=ilqr.jax.ContinuousDynamics(pendulum_xdot, 2, 1))
    p.objective = ilqr.jax.Cost(pendulum_running, pendulum_terminal)
    assert_same_solve(ilqr.solve(p), builtin)


def test_discrete_dynamics_solve_as_the_builtin_model_under_euler():
    builtin = ilqr.solve(ilqr.problems.pendulum_swing_up())
    p = ilqr.problems.pendulum_swing_up(
        dynamics=ilqr.jax.DiscreteDynamics(pendulum_step, 2, 1), dt=None, integrator=None
    )
    p.objective = ilqr.QuadraticCost(Q=[0, 0], R=[1e-5], Qf=[1, 1], dt=0.01)
    assert isinstance(p.dynamics, ilqr.DiscreteDynamics)
    assert_same_solve(ilqr.solve(p), builtin)


def test_torque_arm_solves_as_the_builtin_model():
    builtin = ilqr.solve(ilqr.problems.torque_arm_reach())
    p = ilqr.problems.torque_arm_reach(dynamics=ilqr.jax.ContinuousDynamics(arm_xdot, 4, 2, nq=2))
    r = ilqr.solve(p)
    assert r.success, r.message
    assert_same_solve(r, builtin)


def test_a_time_dependent_cost_solves_as_quadratic_tracking():
    dynamics = ilqr.LinearDynamics([[1.0, 0.1], [0.0, 1.0]], [[0.0], [0.1]])
    reference = ilqr.QuadraticCost(Q=Q_TRACK, R=[R_TRACK], Qf=QF_TRACK, dt=0.1, x_ref=X_REF)
    ref = ilqr.solve(ilqr.Problem(dynamics, reference, x0=[0.0, 0.0], horizon=N_TRACK))
    cost = ilqr.jax.Cost(tracking_running, tracking_terminal)
    for d in (dynamics, ilqr.jax.DiscreteDynamics(double_integrator_step, 2, 1)):
        r = ilqr.solve(ilqr.Problem(d, cost, x0=[0.0, 0.0], horizon=N_TRACK))
        assert_same_solve(r, ref)


C_STEPS = np.stack([0.01 * np.arange(N_TRACK), np.zeros(N_TRACK)], axis=1)


def drifting_double_integrator(x, u, k):
    # x_next = A x + B u + c[k]: time-varying LinearDynamics with c of shape (N, n)
    return double_integrator_step(x, u) + jnp.asarray(C_STEPS)[k]


def test_time_dependent_dynamics_solve_as_linear_dynamics_or_raise_a_clear_error():
    with pytest.raises(TypeError, match=r"f\(x, u, k\).*continuous dynamics are f\(x, u\)"):
        ilqr.jax.ContinuousDynamics(drifting_double_integrator, 2, 1)
    if not ilqr.jax._discrete_steps_supported():
        with pytest.raises(TypeError, match=r"f\(x, u, k\).*does not support"):
            ilqr.jax.DiscreteDynamics(drifting_double_integrator, 2, 1)
        return
    a = np.broadcast_to([[1.0, 0.1], [0.0, 1.0]], (N_TRACK, 2, 2))
    b = np.broadcast_to([[0.0], [0.1]], (N_TRACK, 2, 1))
    cost = ilqr.QuadraticCost(Q=Q_TRACK, R=[R_TRACK], Qf=QF_TRACK, dt=0.1, x_ref=X_REF)
    ref = ilqr.solve(ilqr.Problem(ilqr.LinearDynamics(a, b, C_STEPS), cost, [0, 0], N_TRACK))
    d = ilqr.jax.DiscreteDynamics(drifting_double_integrator, 2, 1)
    assert_same_solve(ilqr.solve(ilqr.Problem(d, cost, [0, 0], N_TRACK)), ref)


def nan_beyond_one(x, u):
    # the double integrator, NaN where the control exceeds 1
    return jnp.where(u[0] > 1.0, jnp.nan, double_integrator_step(x, u))


def log_barrier_running(x, u):
    return -jnp.log(1.0 - u[0] ** 2)


@pytest.mark.parametrize("where", ["dynamics", "cost"])
def test_nan_from_a_jax_function_ends_the_solve_non_finite(where):
    cost = ilqr.QuadraticCost(Q=[0, 0], R=[1e-2], Qf=[1, 1], x_target=[1, 0])
    if where == "dynamics":
        p = ilqr.Problem(ilqr.jax.DiscreteDynamics(nan_beyond_one, 2, 1), cost, [0, 0], 20)
    else:
        p = ilqr.Problem(
            ilqr.jax.DiscreteDynamics(double_integrator_step, 2, 1),
            ilqr.jax.Cost(log_barrier_running, pendulum_terminal),
            [0, 0],
            20,
        )
    u = np.zeros((20, 1))
    u[7] = 1.5
    r = ilqr.solve(p, u_init=u)
    assert r.status == "non_finite" and not r.success and r.nit == 0
    function = "the dynamics" if where == "dynamics" else "the running cost"
    assert r.message.endswith(f"{function} at knot 7"), r.message


class Boom(Exception):
    pass


def raise_boom(*args):
    raise Boom("from the function")


def test_an_exception_in_a_user_function_propagates_unchanged():
    # dynamics are traced at construction (their output shape is checked)
    with pytest.raises(Boom, match="from the function"):
        ilqr.jax.ContinuousDynamics(raise_boom, 2, 1)
    # a cost at its first call, inside the solve
    p = ilqr.problems.pendulum_swing_up()
    p.objective = ilqr.jax.Cost(raise_boom, pendulum_terminal)
    with pytest.raises(Boom, match="from the function") as info:
        ilqr.solve(p)
    assert type(info.value) is Boom


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match=r"f\(x, u\).*shape \(3,\).*\(2,\) \(state_dim\)"):
        ilqr.jax.ContinuousDynamics(lambda x, u: jnp.zeros(3), 2, 1)
    with pytest.raises(TypeError, match="f must be callable"):
        ilqr.jax.DiscreteDynamics("f", 2, 1)
    with pytest.raises(TypeError, match="state_dim"):
        ilqr.jax.DiscreteDynamics(pendulum_step, 2.0, 1)
    with pytest.raises(ValueError, match="control_dim"):
        ilqr.jax.DiscreteDynamics(pendulum_step, 2, 0)
    with pytest.raises(TypeError, match="terminal must be callable"):
        ilqr.jax.Cost(pendulum_running, None)
    p = ilqr.problems.pendulum_swing_up()
    p.objective = ilqr.jax.Cost(lambda x, u: jnp.concatenate([x, u]), pendulum_terminal)
    with pytest.raises(ValueError, match=r"running\(x, u\) must return a scalar.*\(3,\)"):
        ilqr.solve(p)


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_problem_round_trips_and_solves_identically(how):
    p = ilqr.problems.pendulum_swing_up(dynamics=ilqr.jax.ContinuousDynamics(pendulum_xdot, 2, 1))
    p.objective = ilqr.jax.Cost(pendulum_running, pendulum_terminal)
    q = pickle.loads(pickle.dumps(p)) if how == "pickle" else copy.deepcopy(p)
    assert isinstance(q.dynamics, ilqr.ContinuousDynamics) and isinstance(q.objective, ilqr.Cost)
    a, b = ilqr.solve(p), ilqr.solve(q)
    assert a.cost == b.cost and a.nit == b.nit
    np.testing.assert_array_equal(a.u, b.u)


def test_lambdas_raise_the_usual_pickling_error():
    d = ilqr.jax.DiscreteDynamics(lambda x, u: x + u[0], 2, 1)
    with pytest.raises((pickle.PicklingError, AttributeError, TypeError)):
        pickle.dumps(d)


def test_solve_many_with_threads_equals_single_solves():
    p = ilqr.problems.torque_arm_reach(dynamics=ilqr.jax.ContinuousDynamics(arm_xdot, 4, 2))
    starts = ilqr.random_initial_controls(p, 6, seed=3, range=(-0.5, 0.5))
    many = ilqr.solve_many(p, starts, threads=2)
    # not always bit-identical: XLA's results on the solver's worker threads
    # can differ from the main thread's in the last bits
    for u0, r in zip(starts, many.results):
        assert_same_solve(r, ilqr.solve(p, u_init=u0), tol=1e-12)


def test_simulate_and_mpc_run_with_jax_callables():
    p = ilqr.problems.pendulum_swing_up(dynamics=ilqr.jax.ContinuousDynamics(pendulum_xdot, 2, 1))
    builtin = ilqr.problems.pendulum_swing_up()
    r, rb = ilqr.solve(p), ilqr.solve(builtin)
    p.noise = builtin.noise = ilqr.noise.additive([1e-4, 1e-4], control_dim=1)
    sim, simb = (ilqr.simulate(q, s, trials=4, seed=1) for q, s in ((p, r), (builtin, rb)))
    # the closed loops of solves equal to 1e-11, an unstable plant between
    np.testing.assert_allclose(sim.x, simb.x, rtol=0, atol=1e-7)
    mpc, mpcb = ilqr.MPC(p), ilqr.MPC(builtin)
    x = np.array([math.pi, 0.0])
    for t in range(3):
        u, ub = mpc.step(x, t), mpcb.step(x, t)
        np.testing.assert_allclose(u, ub, rtol=0, atol=1e-9)
        x = x + 0.01 * pendulum_xdot_np(x, u)


def test_without_jax_import_works_and_construction_says_what_to_install():
    code = (
        "import sys; sys.modules['jax'] = None\n"
        "import ilqr, ilqr.jax\n"
        "for make, args in ((ilqr.jax.ContinuousDynamics, (lambda x, u: x, 2, 1)),\n"
        "                   (ilqr.jax.DiscreteDynamics, (lambda x, u: x, 2, 1)),\n"
        "                   (ilqr.jax.Cost, (lambda x, u: 0.0, lambda x: 0.0))):\n"
        "    try:\n"
        "        make(*args)\n"
        "    except ImportError as e:\n"
        "        assert \"pip install 'ilqr[jax]'\" in str(e) and e.name == 'jax', e\n"
        "    else:\n"
        "        raise AssertionError(make)\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def test_float64_is_enabled_and_required():
    assert jax.config.jax_enable_x64
    jax.config.update("jax_enable_x64", False)
    try:
        with pytest.raises(RuntimeError, match="jax_enable_x64"):
            ilqr.jax.Cost(pendulum_running, pendulum_terminal)
    finally:
        jax.config.update("jax_enable_x64", True)


def clamped_tracking_running(x, u, k):
    d = x - jnp.asarray(X_REF)[jnp.minimum(k, N_TRACK)]
    return 0.1 * 0.5 * (jnp.dot(Q_TRACK * d, d) + R_TRACK * jnp.dot(u, u))


def clamped_tracking_running_np(x, u, k):
    d = x - X_REF[min(k, N_TRACK)]
    return 0.1 * 0.5 * (np.dot(Q_TRACK * d, d) + R_TRACK * np.dot(u, u))


def clamped_tracking_gradient_np(x, u, k):
    return 0.1 * Q_TRACK * (x - X_REF[min(k, N_TRACK)]), 0.1 * R_TRACK * u


def tracking_hessian_np(x, u, k):
    return np.diag(0.1 * Q_TRACK), np.array([[0.1 * R_TRACK]]), None


def tracking_terminal_np(x):
    d = x - X_REF[-1]
    return 0.5 * np.dot(QF_TRACK * d, d)


@pytest.mark.parametrize("window", ["receding", "shrinking"])
def test_mpc_gives_a_time_dependent_cost_the_absolute_step(window):
    # the JAX cost against the same cost with hand-written derivatives
    plain = ilqr.Cost(
        clamped_tracking_running_np,
        tracking_terminal_np,
        gradient=clamped_tracking_gradient_np,
        hessian=tracking_hessian_np,
        terminal_gradient=lambda x: QF_TRACK * (x - X_REF[-1]),
        terminal_hessian=lambda x: np.diag(QF_TRACK),
    )
    with_jax = ilqr.jax.Cost(clamped_tracking_running, tracking_terminal)
    dynamics = ilqr.jax.DiscreteDynamics(double_integrator_step, 2, 1)
    mpcs = [
        ilqr.MPC(ilqr.Problem(dynamics, c, [0.0, 0.0], 10), window=window)
        for c in (plain, with_jax)
    ]
    x = np.zeros(2)
    for t in range(4):
        u_plain, u_jax = (mpc.step(x, t) for mpc in mpcs)
        np.testing.assert_allclose(u_jax, u_plain, rtol=0, atol=1e-9)
        x = np.array([x[0] + 0.1 * x[1], x[1] + 0.1 * u_plain[0]])


@pytest.mark.parametrize("method", ["ddp", "ode"])
def test_a_jax_cost_solves_as_the_quadratic_cost_with_other_methods(method):
    builtin = ilqr.solve(ilqr.problems.pendulum_swing_up(), method=method)
    p = ilqr.problems.pendulum_swing_up(dynamics=ilqr.jax.ContinuousDynamics(pendulum_xdot, 2, 1))
    p.objective = ilqr.jax.Cost(pendulum_running, pendulum_terminal)
    assert_same_solve(ilqr.solve(p, method=method), builtin)


# --- the closed loop of a line-search trial in one call (rollout=) ----------


def test_jax_dynamics_roll_out_each_trial_in_one_call():
    # ilqr.jax hands the classes a rollout: f is called per knot only by the
    # open-loop rollouts, not by the line search
    calls = {"f": 0, "rollout": 0}
    dynamics = ilqr.jax.ContinuousDynamics(pendulum_xdot, 2, 1)
    f, _, _, jacobian, _, vectorized, rollout, _, _ = dynamics.__reduce__()[1]
    assert rollout is not None

    def counted_f(x, u):
        calls["f"] += 1
        return f(x, u)

    def counted_rollout(*args, **kw):
        calls["rollout"] += 1
        return rollout(*args, **kw)

    counted = ilqr.ContinuousDynamics(
        counted_f, 2, 1, jacobian=jacobian, vectorized=vectorized, rollout=counted_rollout
    )
    r = ilqr.solve(ilqr.problems.pendulum_swing_up(dynamics=counted))
    ref = ilqr.solve(ilqr.problems.pendulum_swing_up(dynamics=dynamics))
    assert_same_solve(r, ref, tol=0)
    assert calls["rollout"] >= r.nit
    assert calls["f"] <= 2 * 200  # the initial open-loop rollout (and no trial)


@pytest.mark.parametrize("integrator", ["euler", "rk4", "semi-implicit-euler"])
def test_a_bounded_jax_solve_equals_the_plain_callables(integrator):
    # controls on their bounds for much of the swing-up: the rollout's clamp
    # is the solver's
    def problem(dynamics):
        return ilqr.problems.pendulum_swing_up(
            dynamics=dynamics, integrator=integrator, bounds=([-2.0], [2.0])
        )

    plain = ilqr.ContinuousDynamics(
        pendulum_xdot_np, 2, 1, jacobian=pendulum_jacobian_along_np, nq=1, vectorized=True
    )
    r = ilqr.solve(problem(ilqr.jax.ContinuousDynamics(pendulum_xdot, 2, 1, nq=1)))
    ref = ilqr.solve(problem(plain))
    assert r.success, r.message
    assert np.sum(np.isclose(np.abs(ref.u), 2.0)) >= 10
    assert np.all(np.abs(r.u) <= 2.0)
    assert_same_solve(r, ref)


def stepped_rollout(x0, xs, us, feedforward, gains, alpha, lower, upper, *, first, dt,
                    integrator, nq):  # fmt: skip
    """The closed loop in numpy, Euler only: what a rollout must compute."""
    assert integrator == "euler" and first == 0 and dt == 0.01
    states, controls = [np.asarray(x0, dtype=float)], []
    for k in range(len(us)):
        u = us[k] + alpha * feedforward[k] + gains[k] @ (states[-1] - xs[k])
        if lower is not None:
            u = np.clip(u, lower, upper)
        controls.append(u)
        states.append(states[-1] + dt * pendulum_xdot_np(states[-1], u))
    return np.array(states), np.array(controls)


def test_a_rollout_callable_fails_as_other_callables_do():
    def dynamics(rollout):
        return ilqr.ContinuousDynamics(
            pendulum_xdot_np, 2, 1, jacobian=pendulum_jacobian_np, rollout=rollout
        )

    ref = ilqr.solve(ilqr.problems.pendulum_swing_up(dynamics=dynamics(None)))
    r = ilqr.solve(ilqr.problems.pendulum_swing_up(dynamics=dynamics(stepped_rollout)))
    assert_same_solve(r, ref)
    # wrong shapes name the rollout and what it returned
    with pytest.raises(ValueError, match=r"rollout\(.*\)\[0\] \(the states\): expected shape"):
        ilqr.solve(
            ilqr.problems.pendulum_swing_up(
                dynamics=dynamics(lambda *a, **kw: (np.zeros((3, 2)), np.zeros((200, 1))))
            )
        )
    with pytest.raises(TypeError, match=r"rollout\(.*\) must return a pair"):
        ilqr.solve(ilqr.problems.pendulum_swing_up(dynamics=dynamics(lambda *a, **kw: 1.0)))

    # an exception reaches the caller unchanged
    def boom(*args, **kw):
        raise Boom("from the function")

    with pytest.raises(Boom, match="from the function") as info:
        ilqr.solve(ilqr.problems.pendulum_swing_up(dynamics=dynamics(boom)))
    assert type(info.value) is Boom
    with pytest.raises(TypeError, match="rollout: expected a callable"):
        dynamics(3)

    # NaN in a trial's states rejects that trial only
    trials = []

    def nan_first_trials(*args, **kw):
        xs, us = stepped_rollout(*args, **kw)
        trials.append(args[5])
        if len(trials) <= 2:
            xs[-1] = np.nan
        return xs, us

    r = ilqr.solve(ilqr.problems.pendulum_swing_up(dynamics=dynamics(nan_first_trials)))
    assert r.success and r.status != "non_finite", r.message
    assert trials[:3] == [1.0, 0.5, 0.25]
    assert r.cost == pytest.approx(ref.cost, rel=1e-9)
    assert np.all(np.diff(r.cost_history) <= 0)


def swing_up_running_np(x, u):
    return 0.01 * 0.5 * 1e-5 * float(u @ u)


def swing_up_terminal_np(x):
    return 0.5 * float(x @ x)


def test_a_rolled_out_trial_takes_its_cost_in_one_call():
    # after a trial rolled out in one call, a cost with total= is one call too
    calls = []

    def total(xs, us, first):
        calls.append(first)
        run = sum(swing_up_running_np(x, u) for x, u in zip(xs[:-1], us))
        return run + swing_up_terminal_np(xs[-1])

    def solve(cost):
        p = ilqr.problems.pendulum_swing_up(
            dynamics=ilqr.jax.ContinuousDynamics(pendulum_xdot, 2, 1)
        )
        p.objective = cost
        return ilqr.solve(p)

    plain = solve(ilqr.Cost(swing_up_running_np, swing_up_terminal_np))
    r = solve(ilqr.Cost(swing_up_running_np, swing_up_terminal_np, total=total))
    assert_same_solve(r, plain, tol=1e-12)
    assert len(calls) >= r.nit and set(calls) == {0}
    # NaN: the knots are evaluated one by one instead (the same solve)
    nan = solve(ilqr.Cost(swing_up_running_np, swing_up_terminal_np, total=lambda *a: np.nan))
    assert_same_solve(nan, plain, tol=1e-12)
    with pytest.raises(TypeError, match=r"cost total\(xs, us, first\) must return a real"):
        solve(ilqr.Cost(swing_up_running_np, swing_up_terminal_np, total=lambda *a: "x"))
    with pytest.raises(Boom, match="from the function"):
        solve(ilqr.Cost(swing_up_running_np, swing_up_terminal_np, total=raise_boom))
    with pytest.raises(TypeError, match="total: expected a callable"):
        ilqr.Cost(swing_up_running_np, swing_up_terminal_np, total=1)


def curved_running(x, u):
    return jnp.sum(jnp.sin(x)) + x[0] ** 2 * jnp.dot(u, u)


def curved_terminal(x):
    return jnp.sum(jnp.cos(x) * x)


def test_hessians_kept_from_the_gradient_call_are_those_of_the_same_points():
    # the gradient call computes the Hessians too and keeps them for a Hessian
    # call at the same points; at other points they are computed afresh
    def parts():
        p = ilqr.jax.Cost(curved_running, curved_terminal).__reduce__()[1]
        return p[2], p[3], p[4], p[5]

    rng = np.random.default_rng(3)
    xs, us = rng.normal(size=(7, 2)), rng.normal(size=(7, 1))
    xs2 = xs + 0.5
    _, fresh_hessian, _, fresh_terminal_hessian = parts()
    gradient, hessian, terminal_gradient, terminal_hessian = parts()
    gradient(xs, us)
    for a, b in zip(hessian(xs2, us), fresh_hessian(xs2, us), strict=True):
        np.testing.assert_array_equal(a, b)
    gradient(xs, us)
    for a, b in zip(hessian(xs, us), fresh_hessian(xs, us), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-14)
    terminal_gradient(xs[0])
    np.testing.assert_array_equal(terminal_hessian(xs2[0]), fresh_terminal_hessian(xs2[0]))
    np.testing.assert_allclose(
        terminal_hessian(xs[0]), fresh_terminal_hessian(xs[0]), rtol=1e-14, atol=1e-14
    )


def test_the_readme_example_runs_and_solves_as_the_builtin_model():
    import pathlib
    import re

    readme = (pathlib.Path(__file__).resolve().parents[2] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, flags=re.S)
    example = [b for b in blocks if "ilqr.jax.ContinuousDynamics(xdot" in b]
    assert len(example) == 1, "README has no ilqr.jax example"
    namespace: dict = {}
    exec(compile("import ilqr\n" + example[0], "README.md", "exec"), namespace)  # noqa: S102
    assert_same_solve(namespace["res"], ilqr.solve(ilqr.problems.pendulum_swing_up()))


# --- ilqr.jax.solve: jax.grad through the solve (ilqr.vjp as a custom_vjp) ----


def lq_build(p):
    """A double integrator to x_target from x0, its effort weight R a parameter."""
    cost = ilqr.QuadraticCost(Q=[0.0, 0.0], R=p["cost.R"], Qf=[10.0, 1.0], x_target=[1.0, 0.0])
    dynamics = ilqr.LinearDynamics([[1.0, 0.1], [0.0, 1.0]], [[0.0], [0.1]])
    return ilqr.Problem(dynamics, cost, x0=p["x0"], horizon=20, dt=0.1)


def test_jax_grad_through_the_solve_equals_differences_of_re_solves():
    params = {"x0": jnp.array([0.2, -0.1]), "cost.R": jnp.array([0.05])}
    weights = np.linspace(-1.0, 1.0, 21 * 2).reshape(21, 2)

    def loss(p):
        x, u, cost = ilqr.jax.solve(lq_build, p)
        return jnp.sum(weights * x) + 3.0 * jnp.sum(u**2) + cost

    grad = jax.grad(loss)(params)
    assert set(grad) == set(params) and grad["cost.R"].shape == (1,)
    # against central differences of full re-solves
    for name, size in (("x0", 2), ("cost.R", 1)):
        for i in range(size):
            h = 1e-6 * max(1.0, abs(float(params[name][i])))
            plus = {k: np.array(v) for k, v in params.items()}
            minus = {k: np.array(v) for k, v in params.items()}
            plus[name][i] += h
            minus[name][i] -= h
            fd = (float(loss(plus)) - float(loss(minus))) / (2 * h)
            assert float(grad[name][i]) == pytest.approx(fd, rel=1e-6, abs=1e-9), (name, i)
    # the forward values are the solve's
    x, u, cost = ilqr.jax.solve(lq_build, params)
    ref = ilqr.solve(lq_build({k: np.asarray(v) for k, v in params.items()}))
    np.testing.assert_array_equal(np.asarray(x), ref.x)
    assert float(cost) == ref.cost


def test_jax_solve_fails_clearly():
    params = {"x0": jnp.array([0.2, -0.1]), "cost.R": jnp.array([0.05])}
    with pytest.raises(ValueError, match=r"no parameter 'dynamics.mass'.*'cost.R'"):
        jax.grad(lambda p: ilqr.jax.solve(lq_build, p)[2])({**params, "dynamics.mass": 1.0})
    with pytest.raises(TypeError, match="outside jax.jit"):
        jax.jit(lambda p: ilqr.jax.solve(lq_build, p)[2])(params)
    with pytest.raises(TypeError, match="params must be a dict"):
        ilqr.jax.solve(lq_build, [1.0])
    # a solve that did not converge cannot be differentiated
    with pytest.raises(ValueError, match="converged"):
        jax.grad(lambda p: ilqr.jax.solve(lq_build, p, max_iter=1, method="cgd")[2])(params)


def test_the_docstring_examples_run():
    import doctest

    result = doctest.testmod(ilqr.jax)
    assert result.attempted >= 4 and result.failed == 0
