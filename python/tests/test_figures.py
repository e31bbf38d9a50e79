"""The figure scripts (examples/figures) run at their tiny setting and write PNGs."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import pytest

pytest.importorskip("matplotlib")

FIGURES = pathlib.Path(__file__).resolve().parents[2] / "examples" / "figures"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

SCRIPTS = {
    "fig2.py": ["fig2a_torque_arm.png", "fig2b_muscle_arm.png", "fig2c_pendulum.png"],
    "fig3.py": ["fig3_muscle_iterations.png"],
    "fig4.py": ["fig4_muscle_cost_vs_iteration.png"],
    "fig5.py": ["fig5_muscle_random_starts.png", "fig5_muscle_random_starts.json"],
    "fig_ilqg.py": ["fig_ilqg_endpoints.png"],
    "fig_models.py": ["fig_models_from_data.png"],
    "fig_mpc.py": ["fig_mpc_push.png"],
    "fig_ioc.py": ["fig_ioc_muscle.png"],
}


@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_figure_script_writes_pngs(script: str, tmp_path: pathlib.Path) -> None:
    out = tmp_path / "figs"
    proc = subprocess.run(
        [sys.executable, str(FIGURES / script), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(SCRIPTS[script])
    for name in SCRIPTS[script]:
        if name.endswith(".json"):
            json.loads((out / name).read_text())
            continue
        data = (out / name).read_bytes()
        assert len(data) > 1000, name
        assert data.startswith(PNG_MAGIC), name


def test_every_script_is_tested() -> None:
    scripts = {p.name for p in FIGURES.glob("fig*.py")}
    assert scripts == set(SCRIPTS), "add the new script and its PNGs to SCRIPTS"
