"""Memory limits of the process (issue 34, items 2 and 7): under an address-space
limit (``RLIMIT_AS``, ``ulimit -v``; a container's cgroup ``memory.max`` alike) a
request too large for it is a ValueError naming the argument, never an abort in the
allocator. Each case runs in a subprocess under the limit: an abort (SIGABRT) or a
panic there fails the test with the child's output."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

resource = pytest.importorskip("resource")
if not sys.platform.startswith("linux"):
    pytest.skip("the memory check reads Linux's /proc", allow_module_level=True)

MIB = 1 << 20

PRELUDE = """
import random, resource, sys
import numpy as np
import ilqr

def report(what, f, *args, **kw):
    try:
        out = f(*args, **kw)
    except (MemoryError, ValueError) as e:
        name = type(e).__name__
        print(f"{what}: {name}: {e}", flush=True)
        return None
    print(f"{what}: ok", flush=True)
    return out

def limit(mib):
    resource.setrlimit(resource.RLIMIT_AS, (mib << 20,) * 2)
"""


def run_limited(code: str) -> list[str]:
    """Runs ``code`` after PRELUDE in a fresh interpreter; returns its lines of
    output, failing on any exit but a clean one (an abort is -6)."""
    child = subprocess.run(
        [sys.executable, "-c", PRELUDE + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert child.returncode == 0, (
        f"exit {child.returncode}\nstdout:\n{child.stdout}\nstderr:\n{child.stderr[-3000:]}"
    )
    return child.stdout.splitlines()


def test_random_starts_beyond_an_address_space_limit_are_a_value_error_naming_count():
    # 300,000 starts of 50 x 6 controls: 720 MB under a limit of 600 MiB
    (line,) = run_limited(
        """
        problem = ilqr.problems.muscle_arm_reach()
        limit(600)
        report("starts", ilqr.random_initial_controls, problem, 300_000)
        """
    )
    assert line.startswith("starts: ValueError: count:"), line
    assert "memory" in line, line


def test_a_simulation_beyond_an_address_space_limit_is_a_value_error_naming_trials():
    # 700,000 trials of the muscle arm: 4.5 GB under a limit of 1.2 GiB
    (line,) = run_limited(
        """
        problem = ilqr.problems.muscle_arm_reach()
        result = ilqr.solve(problem, max_iter=1)
        limit(1200)
        report("simulate", ilqr.simulate, problem, result, trials=700_000)
        """
    )
    assert line.startswith("simulate: ValueError: trials:"), line


def test_a_horizon_beyond_an_address_space_limit_is_a_value_error_naming_horizon():
    lines = run_limited(
        """
        A, B = np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.0], [0.1]])
        cost = ilqr.QuadraticCost(Q=[0.0, 0.0], R=[1e-2], Qf=[1.0, 1.0], x_target=[1.0, 0.0])
        dynamics = ilqr.LinearDynamics(A, B)
        limit(600)
        problem = report("problem", ilqr.Problem, dynamics, cost, x0=[0.0, 0.0],
                         horizon=3_000_000)
        if problem is not None:
            report("solve", ilqr.solve, problem, max_iter=1)
        """
    )
    assert any(": ValueError: horizon:" in line for line in lines), lines


@pytest.mark.parametrize("seed", [0, 1])
def test_requests_around_an_address_space_limit_never_abort(seed):
    """A property over random sizes from well inside to far beyond a 600 MiB
    limit: every request either succeeds with the shape asked for or is a
    ValueError naming its argument; the process never aborts, and once the
    large requests are refused, small ones still work."""
    lines = run_limited(
        f"""
        rng = random.Random({seed})
        problem = ilqr.problems.muscle_arm_reach()
        result = ilqr.solve(problem, max_iter=1)
        limit(600)
        for _ in range(6):
            count = int(10 ** rng.uniform(4, 5.7))   # 10k .. 500k starts: 24 MB .. 1.2 GB
            out = report(f"starts {{count}}", ilqr.random_initial_controls, problem, count)
            assert out is None or out.shape == (count, 50, 6)
            del out
            trials = int(10 ** rng.uniform(3.5, 5.3))  # 3k .. 200k trials: 20 MB .. 1.3 GB
            out = report(f"simulate {{trials}}", ilqr.simulate, problem, result, trials=trials)
            assert out is None or out.x.shape == (trials, 51, 10)
            del out
        out = report("small", ilqr.random_initial_controls, problem, 10)
        assert out.shape == (10, 50, 6)
        """
    )
    assert lines[-1] == "small: ok", lines
    for line in lines[:-1]:
        what, outcome = line.split(": ", 1)
        argument = "count" if what.startswith("starts") else "trials"
        assert outcome == "ok" or outcome.startswith(f"ValueError: {argument}:"), line
