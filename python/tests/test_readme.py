"""The README's Python examples run as written."""

import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[2] / "README.md"


def run_block(needle: str | None, prelude: str = "") -> dict:
    """Runs the README's first Python block that contains ``needle`` (None:
    the first block), after ``prelude``; returns its namespace."""
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    found = [b for b in blocks if needle is None or needle in b]
    assert found, f"README has no Python example{'' if needle is None else ' of ' + needle}"
    namespace: dict = {}
    exec(compile(prelude + found[0], "README.md", "exec"), namespace)  # noqa: S102
    return namespace


def test_readme_python_example_runs():
    namespace = run_block(None)
    res = namespace["res"]
    assert res.success
    assert res.x.shape == (51, 10) and res.u.shape == (50, 6) and res.K.shape == (50, 6, 10)
    assert abs(namespace["ilqr"].solve(namespace["pend"]).cost - 3.1498296920e-4) < 1e-12


def test_readme_mpc_example_runs():
    namespace = run_block("ilqr.MPC", prelude="import numpy as np\nimport ilqr\n")
    sim = namespace["sim"]
    assert sim.cost[0] < 2e-3  # the open loop costs 4.4e-3 after this push
    assert namespace["u"].shape == (6,)


def test_readme_cost_example_runs():
    namespace = run_block("ilqr.Cost(")
    res, ilqr = namespace["res"], namespace["ilqr"]
    assert res.success and namespace["cost"].vectorized and namespace["cost"].time_indexed
    # the same problem with finite differences of the values reaches the same optimum
    swing = namespace["swing"]
    swing.objective = ilqr.Cost(namespace["running"], namespace["terminal"])
    fd = ilqr.solve(swing)
    assert fd.success and abs(fd.cost - res.cost) < 1e-9 * res.cost
    assert abs(fd.u - res.u).max() < 1e-6


def test_readme_numba_example_runs():
    import pytest

    pytest.importorskip("numba", reason="numba is not installed (pip install ilqr[numba])")
    namespace = run_block("ilqr.numba")
    res, ilqr = namespace["res"], namespace["ilqr"]
    fast = namespace["fast"]
    # the same problem with the built-in pendulum: the same solve
    fast.dynamics = ilqr.models.Pendulum()
    builtin = ilqr.solve(fast)
    assert res.success and res.nit == builtin.nit
    assert abs(res.u - builtin.u).max() < 1e-9


def test_readme_constraints_example_runs():
    namespace = run_block("ilqr.constraints")
    res, np = namespace["res"], namespace["np"]
    assert res.success and res.constraint_violation <= 1e-8
    assert res.outer_iterations > 1
    assert res.x[:, :2].min() >= -1e-8 and np.abs(res.x[-1, :4] - [1.0, 1.5, 0, 0]).max() <= 1e-8
