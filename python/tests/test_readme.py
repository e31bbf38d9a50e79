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
