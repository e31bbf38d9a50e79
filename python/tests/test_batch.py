"""solve_many and random_initial_controls: a batch gives exactly the results of
solving its starts one by one, in 1 or 2 threads; seeded starts match an
independent splitmix64 and stay in range; the summary agrees with the
results; bad input is named; exceptions and Ctrl-C reach the caller."""

from __future__ import annotations

import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import ilqr

MASK = (1 << 64) - 1


def splitmix_units(seed: int, count: int) -> np.ndarray:
    """An independent splitmix64: uniform in [0, 1) from the top 53 bits."""
    state, out = seed, []
    for _ in range(count):
        state = (state + 0x9E3779B97F4A7C15) & MASK
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        z ^= z >> 31
        out.append((z >> 11) / float(1 << 53))
    return np.array(out)


def same(a: ilqr.OptimizeResult, b: ilqr.OptimizeResult) -> None:
    for key in ("x", "u", "K", "k", "cost_history"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    for key in ("cost", "nit", "status", "gradient_norm", "nfev", "njev", "nhev"):
        assert a[key] == b[key], key
    np.testing.assert_array_equal(a.trace["step"], b.trace["step"])


def test_random_starts_match_an_independent_splitmix64_in_the_bounds():
    p = ilqr.problems.muscle_arm_reach(horizon=10)
    u = ilqr.random_initial_controls(p, 3, seed=41)
    assert u.shape == (3, 10, 6) and u.dtype == np.float64
    for i in range(3):
        # bounds [0, 1]: lo + (hi - lo) * unit is the unit value itself
        np.testing.assert_array_equal(u[i].ravel(), splitmix_units(41 + i, 60))
    np.testing.assert_array_equal(u[:2], ilqr.random_initial_controls(p, 2, seed=41))
    assert not np.array_equal(u, ilqr.random_initial_controls(p, 3, seed=42))
    r = ilqr.random_initial_controls(p, 2, seed=5, range=(0.25, 0.5))
    np.testing.assert_array_equal(r[1].ravel(), 0.25 + 0.25 * splitmix_units(6, 60))
    # per-control bounds
    p.bounds = ([-1.0, 0, 0, 0, 0, 2.0], [0.0, 1, 1, 1, 1, 3.0])
    v = ilqr.random_initial_controls(p, 1, seed=0)[0]
    assert ((v[:, 0] >= -1) & (v[:, 0] < 0)).all() and ((v[:, 5] >= 2) & (v[:, 5] < 3)).all()
    assert ilqr.random_initial_controls(p, 0).shape == (0, 10, 6)


@pytest.mark.parametrize(
    "kwargs, exc, words",
    [
        ({}, ValueError, ["range", "no finite bounds"]),
        ({"range": (1.0, 0.0)}, ValueError, ["range", "lo <= hi"]),
        ({"range": (0.0, np.inf)}, ValueError, ["range", "finite"]),
        ({"range": 3.0}, TypeError, ["range", "pair"]),
        ({"seed": -1}, ValueError, ["seed", "non-negative"]),
        ({"seed": 1.5}, TypeError, ["seed", "integer"]),
    ],
)
def test_random_starts_name_bad_arguments(kwargs, exc, words):
    p = ilqr.problems.pendulum_swing_up()  # unbounded
    with pytest.raises(exc) as info:
        ilqr.random_initial_controls(p, 2, **kwargs)
    for w in words:
        assert w in str(info.value)
    with pytest.raises(TypeError, match="count"):
        ilqr.random_initial_controls(p, True, range=(0, 1))  # type: ignore[arg-type]


@pytest.mark.parametrize("threads", [1, 2])
def test_a_batch_equals_its_solves_one_by_one(threads):
    p = ilqr.problems.muscle_arm_reach()
    starts = ilqr.random_initial_controls(p, 4, seed=3)
    for method in ("ilqr", "ddp"):
        batch = ilqr.solve_many(p, starts, method=method, max_iter=40, threads=threads)
        assert len(batch) == 4
        for u, r in zip(starts, batch):
            same(r, ilqr.solve(p, u, method=method, max_iter=40))


def test_a_sweep_of_problems_solves_each_from_its_own_start():
    problems = [ilqr.problems.torque_arm_reach(R=[r, r]) for r in (1e-5, 1e-4, 1e-3)]
    batch = ilqr.solve_many(problems, threads=2)
    for p, r in zip(problems, batch):
        same(r, ilqr.solve(p))
    assert batch.costs[0] < batch.costs[1] < batch.costs[2]  # dearer control, dearer optimum
    # per-problem starts, None for the default
    u = np.full((50, 2), 0.5)
    batch = ilqr.solve_many(problems, [None, u, None])
    same(batch[1], ilqr.solve(problems[1], u))
    same(batch[2], ilqr.solve(problems[2]))


def test_the_summary_agrees_with_the_results():
    p = ilqr.problems.muscle_arm_reach()
    batch = ilqr.solve_many(p, ilqr.random_initial_controls(p, 6, seed=0))
    costs = np.array([r.cost for r in batch.results])
    np.testing.assert_array_equal(batch.costs, costs)
    np.testing.assert_array_equal(batch.sorted_costs, np.sort(costs))
    assert batch.best_index == int(np.argmin(costs)) and batch.best is batch[batch.best_index]
    assert batch.best_cost == costs.min()
    for rtol in (0.0, 1e-6, 1e-3, 0.5, 10.0):
        near = costs - costs.min() <= rtol * abs(costs.min())
        np.testing.assert_array_equal(batch.within(rtol), near)
        assert batch.fraction_within(rtol) == near.mean()
    np.testing.assert_array_equal(batch.nit, [r.nit for r in batch.results])
    assert batch.status == [r.status for r in batch.results]
    assert "6 results" in repr(batch) and batch.time > 0
    # joining batches and pickling keep everything
    again = pickle.loads(pickle.dumps(batch))
    np.testing.assert_array_equal(again.costs, batch.costs)
    joined = ilqr.MultiStartResult(batch.results[:2] + batch.results[2:])
    assert joined.best_index == batch.best_index
    empty = ilqr.MultiStartResult([])
    assert empty.best is None and empty.fraction_within() == 0.0 and "0 results" in repr(empty)


def test_a_non_finite_cost_is_never_the_best():
    p = ilqr.problems.torque_arm_reach()
    results = list(ilqr.solve_many([p, p]))
    results[0] = ilqr.OptimizeResult({**results[0], "cost": float("nan")})
    batch = ilqr.MultiStartResult(results)
    assert batch.best_index == 1
    assert not batch.within()[0] and np.isnan(batch.sorted_costs[-1])


def test_bad_batches_are_named():
    p = ilqr.problems.muscle_arm_reach()
    starts = list(ilqr.random_initial_controls(p, 3))
    with pytest.raises(TypeError, match="u_inits"):
        ilqr.solve_many(p)
    bad = [starts[0], starts[1], starts[2][:-1]]
    with pytest.raises(ValueError, match=r"u_inits\[2\].*\(50, 6\)"):
        ilqr.solve_many(p, bad)
    nan = [starts[0], np.full((50, 6), np.nan)]
    with pytest.raises(ValueError, match=r"^u_inits\[1\]: .*not finite"):
        ilqr.solve_many(p, nan)
    with pytest.raises(ValueError, match="one entry per problem"):
        ilqr.solve_many([p, p], starts)
    with pytest.raises(TypeError, match=r"problems\[1\]"):
        ilqr.solve_many([p, "p"])  # type: ignore[list-item]
    with pytest.raises(ValueError, match="threads"):
        ilqr.solve_many(p, starts, threads=0)
    with pytest.raises(TypeError, match="threads"):
        ilqr.solve_many(p, starts, threads=True)
    with pytest.raises(TypeError, match="mu_nope"):
        ilqr.solve_many(p, starts, mu_nope=1.0)
    with pytest.raises(ValueError, match="method"):
        ilqr.solve_many(p, starts, method="newton")
    assert len(ilqr.solve_many(p, starts[:0])) == 0


class Boom(Exception):
    pass


def test_an_exception_in_a_callable_reaches_the_caller_unchanged():
    calls = []

    def f(x, u):
        calls.append(1)
        if len(calls) > 30:
            raise Boom("from the dynamics")
        return np.array([x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]])

    p = ilqr.Problem(
        ilqr.DiscreteDynamics(f, 2, 1),
        ilqr.QuadraticCost(Q=[0.0, 0.0], R=[1e-2], Qf=[1.0, 1.0], x_target=[1.0, 0.0]),
        x0=[0.0, 0.0],
        horizon=10,
    )
    with pytest.raises(Boom, match="from the dynamics"):
        ilqr.solve_many(p, np.zeros((3, 10, 1)), threads=2)


CTRL_C = textwrap.dedent(
    """
    import os, signal, sys, threading, time
    import ilqr
    # Python's handler even if the test runs where SIGINT is ignored (a
    # background job of a non-interactive shell inherits it ignored)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    p = ilqr.problems.muscle_arm_reach(horizon=2000)
    starts = ilqr.random_initial_controls(p, 4, seed=0)
    def interrupt():
        time.sleep(0.5)
        global sent
        sent = time.perf_counter()
        os.kill(os.getpid(), signal.SIGINT)
    threading.Thread(target=interrupt, daemon=True).start()
    try:
        ilqr.solve_many(p, starts, threads=2, max_iter=10**6, tol=0.0, grad_tol=0.0)
    except KeyboardInterrupt:
        print(f"interrupted after {time.perf_counter() - sent:.3f}")
        sys.exit(0)
    print("not interrupted")
    sys.exit(1)
    """
)


def test_ctrl_c_stops_a_batch():
    out = subprocess.run(
        [sys.executable, "-c", CTRL_C], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stdout + out.stderr
    delay = float(out.stdout.split()[-1])
    assert delay < 2.0, delay
