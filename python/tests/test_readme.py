"""The README's Python example runs as written."""

import pathlib
import re


def test_readme_python_example_runs():
    readme = pathlib.Path(__file__).resolve().parents[2] / "README.md"
    blocks = re.findall(r"```python\n(.*?)```", readme.read_text(), flags=re.S)
    assert blocks, "README has no Python example"
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)  # noqa: S102
    res = namespace["res"]
    assert res.success
    assert res.x.shape == (51, 10) and res.u.shape == (50, 6) and res.K.shape == (50, 6, 10)
    assert abs(namespace["ilqr"].solve(namespace["pend"]).cost - 3.1498296920e-4) < 1e-12


def test_readme_mpc_example_runs():
    readme = pathlib.Path(__file__).resolve().parents[2] / "README.md"
    blocks = re.findall(r"```python\n(.*?)```", readme.read_text(), flags=re.S)
    mpc = [b for b in blocks if "ilqr.MPC" in b]
    assert mpc, "README has no MPC example"
    namespace: dict = {}
    exec(compile("import numpy as np\nimport ilqr\n" + mpc[0], "README.md", "exec"), namespace)  # noqa: S102
    sim = namespace["sim"]
    assert sim.cost[0] < 2e-3  # the open loop costs 4.4e-3 after this push
    assert namespace["u"].shape == (6,)


def test_readme_cost_example_runs():
    readme = pathlib.Path(__file__).resolve().parents[2] / "README.md"
    blocks = re.findall(r"```python\n(.*?)```", readme.read_text(), flags=re.S)
    costs = [b for b in blocks if "ilqr.Cost(" in b]
    assert costs, "README has no example of ilqr.Cost"
    namespace: dict = {}
    exec(compile(costs[0], "README.md", "exec"), namespace)  # noqa: S102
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
    readme = pathlib.Path(__file__).resolve().parents[2] / "README.md"
    blocks = re.findall(r"```python\n(.*?)```", readme.read_text(), flags=re.S)
    compiled = [b for b in blocks if "ilqr.numba" in b]
    assert compiled, "README has no example of ilqr.numba"
    namespace: dict = {}
    exec(compile(compiled[0], "README.md", "exec"), namespace)  # noqa: S102
    res, ilqr = namespace["res"], namespace["ilqr"]
    fast = namespace["fast"]
    # the same problem with the built-in pendulum: the same solve
    fast.dynamics = ilqr.models.Pendulum()
    builtin = ilqr.solve(fast)
    assert res.success and res.nit == builtin.nit
    assert abs(res.u - builtin.u).max() < 1e-9


def test_readme_constraints_example_runs():
    readme = pathlib.Path(__file__).resolve().parents[2] / "README.md"
    blocks = re.findall(r"```python\n(.*?)```", readme.read_text(), flags=re.S)
    examples = [b for b in blocks if "ilqr.constraints" in b]
    assert examples, "README has no example of ilqr.constraints"
    namespace: dict = {}
    exec(compile(examples[0], "README.md", "exec"), namespace)  # noqa: S102
    res, np = namespace["res"], namespace["np"]
    assert res.success and res.constraint_violation <= 1e-8
    assert res.outer_iterations > 1
    assert res.x[:, :2].min() >= -1e-8 and np.abs(res.x[-1, :4] - [1.0, 1.5, 0, 0]).max() <= 1e-8
