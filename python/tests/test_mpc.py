"""ilqr.MPC: receding-horizon control with warm starts, and its closed loop
under ilqr.simulate."""

from __future__ import annotations

import ast
import doctest
import inspect
import pathlib
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import ilqr
import ilqr._mpc
from ilqr import _ilqr


def kick(problem: ilqr.Problem, size: float = 1.0, at: int = 20) -> np.ndarray:
    """The elbow's velocity (state 3) jumps by ``size`` rad/s after step ``at``."""
    d = np.zeros((problem.horizon, problem.state_dim))
    d[at, 3] = size
    return d


@pytest.mark.parametrize("name", ["torque_arm_reach", "muscle_arm_reach"])
def test_without_disturbance_mpc_reproduces_the_open_loop_optimum(name: str) -> None:
    p = getattr(ilqr.problems, name)()
    r = ilqr.solve(p)
    assert r.success
    for resolve_every in (1, 4):
        mpc = ilqr.MPC(p, resolve_every=resolve_every)
        sim = ilqr.simulate(p, mpc)
        assert sim.trials == 1
        np.testing.assert_allclose(sim.x[0], r.x, rtol=0, atol=1e-6)
        np.testing.assert_allclose(sim.u[0], r.u, rtol=0, atol=1e-6)
        assert sim.cost[0] == pytest.approx(r.cost, rel=1e-9)
        # a warm re-solve from the optimum takes 0 or 1 iterations
        assert sim.step_iterations is not None and sim.step_time is not None
        assert sim.step_iterations.shape == (1, p.horizon)
        assert (sim.step_iterations[0, 1:] <= 1).all()
        assert np.isfinite(sim.step_time).all() and (sim.step_time > 0).all()


def test_stepping_by_hand_equals_the_simulation() -> None:
    p = ilqr.problems.torque_arm_reach()
    d = kick(p)
    sim = ilqr.simulate(p, ilqr.MPC(p), perturbation=d)
    mpc = ilqr.MPC(p)
    x = np.asarray(p.x0, dtype=float)
    for t in range(p.horizon):
        u = mpc.step(x, t)
        np.testing.assert_array_equal(u, sim.u[0, t])
        info = mpc.last_step
        assert info["t"] == t and info["resolved"]
        plan = mpc.plan
        assert plan is not None and plan["t"] == t
        assert plan["x"].shape == (p.horizon - t + 1, 4)  # shrinking window
        assert plan["K"].shape == (p.horizon - t, 2, 4)
        x = step_from(p, sim.x[0, t], u) + d[t]
        np.testing.assert_allclose(x, sim.x[0, t + 1], rtol=0, atol=1e-12)


def step_from(p: ilqr.Problem, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """One step of ``p``'s dynamics from ``x`` under ``u``."""
    q = ilqr.Problem(p.dynamics, p.objective, x, 1, dt=p.dt, integrator=p.integrator)
    return q.rollout(np.asarray(u)[None, :]).x[1]


def test_after_a_kick_one_iteration_per_step_is_within_one_percent_of_converged_re_solves() -> None:
    p = ilqr.problems.muscle_arm_reach()
    r = ilqr.solve(p)
    d = kick(p)
    open_loop = ilqr.simulate(p, r, trials=1, open_loop=True, perturbation=d)
    fixed = ilqr.simulate(p, r, trials=1, perturbation=d)
    one = ilqr.simulate(p, ilqr.MPC(p), perturbation=d)
    three = ilqr.simulate(p, ilqr.MPC(p, max_iter=3), perturbation=d)
    full = ilqr.simulate(p, ilqr.MPC(p, max_iter=200), perturbation=d)
    c = {
        k: s.cost[0]
        for k, s in [
            ("open", open_loop),
            ("fixed", fixed),
            ("one", one),
            ("three", three),
            ("full", full),
        ]
    }
    assert c["full"] <= c["fixed"] * (1 + 1e-9)
    assert c["one"] < c["open"]
    assert c["one"] <= 1.01 * c["full"]
    assert c["three"] <= 1.01 * c["full"]
    assert one.step_iterations is not None
    assert (one.step_iterations[0, 1:] <= 1).all()


def test_model_mismatch_the_plant_differs_from_the_model() -> None:
    model = ilqr.problems.torque_arm_reach()
    heavy = ilqr.models.TorqueArm(mass=(1.6, 1.3))
    plant = ilqr.problems.torque_arm_reach(dynamics=heavy)
    r = ilqr.solve(model)
    fixed = ilqr.simulate(plant, r, trials=1)
    open_loop = ilqr.simulate(plant, r, trials=1, open_loop=True)
    mpc = ilqr.simulate(plant, ilqr.MPC(model))
    target = np.array([1.0, 1.5])
    err = {
        k: float(np.abs(s.x[0, -1, :2] - target).max())
        for k, s in [("open", open_loop), ("fixed", fixed), ("mpc", mpc)]
    }
    assert err["mpc"] < err["open"]
    assert mpc.cost[0] < open_loop.cost[0]


def test_noisy_trials_reset_the_controller_and_are_seeded() -> None:
    p = ilqr.problems.torque_arm_reach()
    p.noise = ilqr.noise.additive([1e-6, 1e-6, 1e-2, 1e-2], control_dim=2)
    mpc = ilqr.MPC(p)
    a = ilqr.simulate(p, mpc, trials=3, seed=5)
    b = ilqr.simulate(p, mpc, trials=3, seed=5)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.x.shape == (3, 51, 4) and a.step_time is not None
    assert a.step_time.shape == (3, 50)
    assert not np.array_equal(a.x[0], a.x[1])  # different noise per trial
    # the first trial equals a one-trial run: the controller was reset
    one = ilqr.simulate(p, mpc, trials=1, seed=5)
    np.testing.assert_array_equal(one.x[0], a.x[0])
    # the noise-free run of the same controller is the optimum
    np.testing.assert_allclose(a.nominal_x, ilqr.solve(p).x, atol=1e-6)


def test_bad_steps_raise_named_errors_and_leave_the_controller_usable() -> None:
    p = ilqr.problems.torque_arm_reach()
    clean = ilqr.MPC(p)
    mpc = ilqr.MPC(p)
    x = np.asarray(p.x0, dtype=float)
    for t in range(5):
        with pytest.raises(ValueError, match="x"):
            mpc.step(x[:3], t)
        with pytest.raises(ValueError, match="x"):
            mpc.step(np.array([np.nan, 0, 0, 0]), t)
        with pytest.raises(ValueError, match="t"):
            mpc.step(x, 50)
        if t >= 2:
            with pytest.raises(ValueError, match="t"):
                mpc.step(x, t - 2)
        with pytest.raises((TypeError, ValueError), match="t"):
            mpc.step(x, -1)
        u = mpc.step(x, t)
        np.testing.assert_array_equal(u, clean.step(x, t))
        x = step_from(p, x, u) + 0.01


def test_the_defaults_are_the_cores_and_stated_once() -> None:
    """``MPC_DEFAULTS`` is the core's ``MpcOptions::default()``; what the
    docstring and README.md state are those values, the signatures hold no
    second copy, and a controller given every default explicitly is the
    default controller."""
    defaults = _ilqr.MPC_DEFAULTS
    arguments = inspect.signature(ilqr.MPC.__init__).parameters
    for name, value in defaults.items():
        if name in arguments:
            assert arguments[name].default is None, name
            assert inspect.signature(_ilqr.MPC).parameters[name].default is None, name
        else:  # a keyword option with a default of its own under MPC
            assert name in _ilqr.OPTIONS and value != _ilqr.OPTION_DEFAULTS[name], name
    assert ilqr.MPC.__doc__ is not None
    doc = ilqr.MPC.__doc__.split("``ilqr._ilqr.MPC_DEFAULTS``):", 1)[1].split("\n\n", 1)[0]
    stated = {k: ast.literal_eval(v) for k, v in re.findall(r"``(\w+)=([^`]+)``", doc)}
    assert stated == defaults
    readme = (pathlib.Path(__file__).resolve().parents[2] / "README.md").read_text()
    call = re.search(r"`(ilqr\.MPC\(problem,[^`]*\))`", readme)
    assert call is not None
    node = ast.parse(call.group(1).replace("\n", " "), mode="eval").body
    assert isinstance(node, ast.Call) and node.keywords
    for k in node.keywords:
        assert k.arg is not None and ast.literal_eval(k.value) == defaults[k.arg], k.arg

    # (a keyword option given applies to every solve, also the first)
    given = {k: v for k, v in defaults.items() if k in arguments}
    p = ilqr.problems.torque_arm_reach()
    default, explicit = ilqr.MPC(p), ilqr.MPC(p, **given)
    assert repr(default) == repr(explicit)
    a = ilqr.simulate(p, default, perturbation=kick(p))
    b = ilqr.simulate(p, explicit, perturbation=kick(p))
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.step_iterations, b.step_iterations)
    assert a.step_iterations is not None and a.step_iterations[0, 0] > defaults["max_iter"]
    assert (a.step_iterations[0, 1:] <= defaults["max_iter"]).all()


def test_options_are_checked() -> None:
    p = ilqr.problems.torque_arm_reach()
    for kwargs, err, what in [
        ({"window": "sliding"}, ValueError, "window|horizon"),
        ({"fill": "last"}, ValueError, "fill"),
        ({"fill": [0.0, 0.0, 0.0]}, ValueError, "fill"),
        ({"resolve_every": 0}, ValueError, "resolve_every"),
        ({"max_time": 0.0}, ValueError, "max_time"),
        ({"max_time": float("nan")}, ValueError, "max_time"),
        ({"method": "newton"}, ValueError, "newton"),
        ({"bogus": 1.0}, TypeError, "bogus"),
        ({"u_init": np.zeros((3, 2))}, ValueError, "u_init"),
    ]:
        with pytest.raises(err, match=what):
            ilqr.MPC(p, **kwargs)
    with pytest.raises(TypeError, match="problem"):
        ilqr.MPC("arm")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="open_loop"):
        ilqr.simulate(p, ilqr.MPC(p), open_loop=True)
    with pytest.raises(ValueError, match="mpc"):
        ilqr.simulate(ilqr.problems.pendulum_swing_up(), ilqr.MPC(p))


def test_fill_zero_and_constant_and_receding_window() -> None:
    p = ilqr.problems.pendulum_swing_up(horizon=60)
    x = np.asarray(p.x0, dtype=float)
    for fill, tail in [("zero", 0.0), (0.5, 0.5), ([0.25], 0.25)]:
        mpc = ilqr.MPC(p, max_iter=0, window="receding", fill=fill)
        mpc.step(x, 0)
        plan = mpc.plan
        assert plan is not None
        x2 = plan["x"][2]
        mpc.step(x2, 2)
        after = mpc.plan
        assert after is not None and after["t"] == 2
        assert after["u"].shape == (60, 1)  # receding: the window keeps its length
        np.testing.assert_array_equal(after["u"][:58], plan["u"][2:])
        assert after["u"][58, 0] == tail
    assert "receding" in repr(mpc)

    seen = []

    def policy(x_last: np.ndarray, t: int) -> np.ndarray:
        seen.append((x_last.copy(), t))
        return -x_last[:1]

    mpc = ilqr.MPC(p, max_iter=0, window="receding", fill=policy)
    mpc.step(x, 0)
    plan = mpc.plan
    assert plan is not None
    mpc.step(plan["x"][2], 2)
    after = mpc.plan
    assert after is not None
    assert len(seen) == 1 and seen[0][1] == 60
    np.testing.assert_array_equal(seen[0][0], plan["x"][-1])
    assert after["u"][58, 0] == -plan["x"][-1, 0]

    class Nope(Exception):
        pass

    def broken(x_last: np.ndarray, t: int) -> np.ndarray:
        raise Nope

    mpc = ilqr.MPC(p, window="receding", fill=broken)
    mpc.step(x, 0)
    with pytest.raises(Nope):
        mpc.step(x, 1)
    wrong = ilqr.MPC(p, window="receding", fill=lambda x_last, t: [1.0, 2.0])
    wrong.step(x, 0)
    with pytest.raises(ValueError, match="fill"):
        wrong.step(x, 1)


def test_a_callable_model_error_propagates_unchanged_and_resets() -> None:
    class Boom(Exception):
        pass

    def f(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        if x[0] > 0.5:
            raise Boom("x left the model's range")
        return np.array([x[0] + 0.1 * u[0]])

    p = ilqr.Problem(
        ilqr.DiscreteDynamics(f, state_dim=1, control_dim=1),
        ilqr.QuadraticCost(Q=[0.0], R=[1.0], Qf=[1.0], x_target=[0.2]),
        x0=[0.0],
        horizon=10,
    )
    mpc = ilqr.MPC(p)
    mpc.step([0.0], 0)
    with pytest.raises(Boom):
        mpc.step([0.9], 1)
    assert mpc.plan is None  # reset: the next step solves from scratch
    mpc.step([0.1], 2)
    assert mpc.last_step["iterations"] >= 1


def test_the_docstring_examples_run() -> None:
    result = doctest.testmod(ilqr._mpc)
    assert result.attempted > 0 and result.failed == 0


def test_a_receding_window_follows_a_tracking_reference_in_time() -> None:
    rng = np.random.default_rng(3)
    n, m, horizon = 2, 1, 12
    x_ref = rng.uniform(-1, 1, (horizon + 1, n))
    u_ref = rng.uniform(-0.5, 0.5, (horizon, m))
    cost = ilqr.QuadraticCost(
        Q=[1.0, 0.5], R=[0.1], Qf=[2.0, 1.0], dt=0.1, x_ref=x_ref, u_ref=u_ref
    )
    dynamics = ilqr.LinearDynamics([[1.0, 0.1], [0.0, 1.0]], [[0.0], [0.1]])
    p = ilqr.Problem(dynamics, cost, x0=[0.0, 0.0], horizon=horizon)
    mpc = ilqr.MPC(p, window="receding")
    x = np.zeros(n)
    for t in range(6):
        u = mpc.step(x, t)
        # the cold solve of the window: the reference shifted by t, from x
        shifted = ilqr.QuadraticCost(
            Q=[1.0, 0.5], R=[0.1], Qf=[2.0, 1.0], dt=0.1, x_ref=x_ref, u_ref=u_ref
        )
        shifted.shift_reference(t)
        cold = ilqr.solve(ilqr.Problem(dynamics, shifted, x0=x, horizon=horizon))
        np.testing.assert_allclose(u, cold.u[0], rtol=0, atol=1e-9)
        x = dynamics_step(x, u) + rng.uniform(-0.05, 0.05, n)


def dynamics_step(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The double integrator of the tracking test."""
    return np.array([x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]])


CTRL_C = textwrap.dedent(
    """
    import os, signal, sys, threading, time
    import ilqr
    signal.signal(signal.SIGINT, signal.default_int_handler)
    p = ilqr.problems.muscle_arm_reach()
    mpc = ilqr.MPC(p, max_iter=3)
    def interrupt():
        time.sleep(0.5)
        global sent
        sent = time.perf_counter()
        os.kill(os.getpid(), signal.SIGINT)
    threading.Thread(target=interrupt, daemon=True).start()
    try:
        ilqr.simulate(p, mpc, trials=100000)
    except KeyboardInterrupt:
        print(f"interrupted after {time.perf_counter() - sent:.3f}")
        # the controller is usable afterwards
        mpc.step(p.x0, 0)
        sys.exit(0)
    print("not interrupted")
    sys.exit(1)
    """
)


def test_ctrl_c_stops_a_closed_loop_simulation() -> None:
    out = subprocess.run(
        [sys.executable, "-c", CTRL_C], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stdout + out.stderr
    delay = float(out.stdout.split()[-1])
    assert delay < 2.0, delay


def test_a_controller_pickles_with_its_settings_and_starts_afresh() -> None:
    import pickle

    p = ilqr.problems.muscle_arm_reach()
    mpc = ilqr.MPC(p, max_iter=2, resolve_every=2, fill="zero", max_time=1.0, mu_init=1.0)
    mpc.step(p.x0, 0)
    p.horizon = 10  # later changes to the problem reach neither the controller nor its copy
    copy = pickle.loads(pickle.dumps(mpc))
    assert copy.plan is None and mpc.plan is not None
    plant = ilqr.problems.muscle_arm_reach()
    a = ilqr.simulate(plant, mpc, perturbation=kick(plant))
    b = ilqr.simulate(plant, copy, perturbation=kick(plant))
    np.testing.assert_array_equal(a.x, b.x)
    # the settings came along: 2 iterations per re-solve, every second step
    assert a.step_iterations[0, 1:].max() == 2
    np.testing.assert_array_equal(a.step_iterations[0, 1::2], 0)
    with pytest.raises((pickle.PicklingError, AttributeError, TypeError)):  # a lambda fill
        pickle.dumps(ilqr.MPC(plant, fill=lambda x, t: np.zeros(6)))


def test_a_bad_measurement_never_gives_a_bad_control() -> None:
    """Issue 34, item 1: one measured state whose plan overflows (1e200, or
    a velocity of 1000 rad/s on the arm) made every later step non_finite
    and the controls [nan, nan] — outside the bounds — even back at x0."""
    p = ilqr.problems.torque_arm_reach(bounds=(-10, 10))
    x0 = np.asarray(p.x0, dtype=float)
    lo, hi = -10.0, 10.0

    def in_bounds(u: np.ndarray) -> bool:
        return bool(np.isfinite(u).all() and (u >= lo).all() and (u <= hi).all())

    # the example: a glitch on the first step, then x0
    m = ilqr.MPC(p)
    assert in_bounds(m.step(np.full(4, 1e200), 0))
    assert m.last_step["status"] == "non_finite" and m.plan is None
    u = m.step(x0, 1)
    assert in_bounds(u)
    assert m.last_step["status"] != "non_finite" and m.last_step["cold_start"]
    np.testing.assert_array_equal(u, ilqr.MPC(p).step(x0, 1))  # as a fresh controller
    for t in range(2, 6):
        assert in_bounds(m.step(x0, t))
        assert m.last_step["status"] != "non_finite" and not m.last_step["cold_start"]

    # glitches in a closed loop: every control finite and within the bounds,
    # and after each the controller is back on a fresh controller's control
    for glitch in [np.full(4, 1e200), x0 + [0, 0, 1000.0, 0], np.array([0, 0, 1e300, -1e300])]:
        for resolve_every in [1, 2]:
            m = ilqr.MPC(p, resolve_every=resolve_every)
            x = x0.copy()
            us = []
            for t in range(p.horizon):
                bad = t in (5, 6, 20)
                u = m.step(glitch if bad else x, t)
                assert in_bounds(u), (glitch, t, u)
                if not bad and m.last_step["resolved"]:
                    assert m.last_step["status"] != "non_finite", (glitch, t)
                us.append(u)
                x = p.rollout(us + [np.zeros(2)] * (p.horizon - t - 1)).x[t + 1]
            # the final state is as near the target as without the glitches
            assert np.abs(x[:2] - ilqr.solve(p).x[-1, :2]).max() < 0.05

    # a state that is not finite is an error that changes nothing
    m = ilqr.MPC(p)
    m.step(x0, 0)
    plan, last = m.plan, m.last_step
    for bad in [np.full(4, np.nan), np.array([0, 0, np.inf, 0])]:
        with pytest.raises(ValueError, match="x"):
            m.step(bad, 1)
        after = m.plan
        assert after is not None and plan is not None
        for key in plan:
            np.testing.assert_array_equal(after[key], plan[key])
        assert m.last_step == last


def test_boolean_arguments_take_booleans_only() -> None:
    """Issue 34, item 6: keep_gains="no" (and open_loop="no") were silently
    true; a window's error names the window."""
    p = ilqr.problems.pendulum_swing_up(horizon=30)
    r = ilqr.solve(p)
    for bad in ["no", "yes", 0, 1, 1.0, [True]]:
        with pytest.raises(TypeError, match="keep_gains"):
            ilqr.MPC(p, keep_gains=bad)  # type: ignore[arg-type]
        with pytest.raises(TypeError, match="open_loop"):
            ilqr.simulate(p, r, open_loop=bad)  # type: ignore[arg-type]
        with pytest.raises(TypeError, match="verbose"):
            ilqr.solve(p, verbose="no")
    for good in [True, False, np.bool_(False)]:
        ilqr.MPC(p, keep_gains=good)  # type: ignore[arg-type]
        ilqr.simulate(p, r, open_loop=good)  # type: ignore[arg-type]
    # keep_gains=False is False: the warm steps differ from keeping them
    x = np.asarray(p.x0, dtype=float) + [0.1, 0.0]
    a, b = ilqr.MPC(p, keep_gains=True), ilqr.MPC(p, keep_gains=False)
    a.step(p.x0, 0)
    b.step(p.x0, 0)
    assert not np.array_equal(a.step(x, 1), b.step(x, 1))
    with pytest.raises(ValueError, match="window") as e:
        ilqr.MPC(p, window="foo")
    assert "horizon" not in str(e.value)


def test_a_fill_callback_may_not_call_its_own_controller() -> None:
    """Issue 34, item 6: a fill that called back into its own MPC got "in use
    by another thread", on the same thread."""
    p = ilqr.problems.pendulum_swing_up(horizon=30)
    x = np.asarray(p.x0, dtype=float)
    other = ilqr.MPC(p)
    other.step(x, 0)
    calls = []

    def fill(x_last: np.ndarray, t: int) -> np.ndarray:
        calls.append(t)
        if len(calls) == 1:
            return np.zeros(1) + (other.plan or {"u": np.zeros((1, 1))})["u"][-1]
        if len(calls) == 2:
            return mpc.last_step  # type: ignore[return-value]
        return mpc.plan["u"][-1]  # type: ignore[index]

    mpc = ilqr.MPC(p, window="receding", fill=fill)
    mpc.step(x, 0)
    mpc.step(x, 1)  # another controller may be called
    for t in (2, 3):
        with pytest.raises(RuntimeError, match="fill callback may not call its own controller"):
            mpc.step(x, t)
        # the controller is left usable: its plan is still the step-1 plan
        assert mpc.plan is not None and mpc.plan["t"] == 1
