"""What the figure scripts share: the command line, the look, the arm's hand
position and writing a PNG.

Every script takes ``--out DIR`` (default ``docs/figures`` of the repository)
and ``--quick`` (a tiny setting, for the tests), and draws with matplotlib's
Agg backend, so no display is needed.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import FuncFormatter, MultipleLocator  # noqa: E402

import ilqr  # noqa: E402

#: Where the committed PNGs live.
DEFAULT_OUT = Path(__file__).resolve().parents[2] / "docs" / "figures"

DPI = 150

#: Joint colours, used for θ1/θ2 (and their torques) in every figure.
JOINT_COLORS = ("#1f77b4", "#d62728")
JOINT_NAMES = ("shoulder θ₁", "elbow θ₂")
#: The muscle arm's six muscle groups (python/ilqr/models.py), in state order.
MUSCLES = ("EF", "EE", "SF", "SE", "BF", "BE")
MUSCLE_LABELS = (
    "EF: elbow flexors",
    "EE: elbow extensors",
    "SF: shoulder flexors",
    "SE: shoulder extensors",
    "BF: biarticulate flexors",
    "BE: biarticulate extensors",
)
#: Flexor/extensor pairs share a hue: flexors solid-dark, extensors light.
MUSCLE_COLORS = ("#1f77b4", "#6baed6", "#d62728", "#fc9272", "#2ca02c", "#98df8a")

STYLE = {
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "lines.linewidth": 1.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
}


def parser(description: str) -> argparse.ArgumentParser:
    """The arguments every script takes: ``--out`` and ``--quick``."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT,
        help=f"directory for the PNGs (default {DEFAULT_OUT})",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="a tiny setting (fewer starts, shorter horizons), for the tests",
    )
    return p


def save(fig: Figure, out: Path, name: str) -> Path:
    """Write ``fig`` as ``out/name`` (PNG, without a software stamp so that the
    committed files change only when the picture does) and close it."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / name
    fig.savefig(path, format="png", metadata={"Software": None})
    plt.close(fig)
    print(f"wrote {path}")
    return path


def solved(problem: ilqr.Problem) -> ilqr.OptimizeResult:
    """``ilqr.solve(problem)`` (the default method and options), warning on
    stderr when it did not converge: a figure of an unconverged solve should
    not pass unnoticed."""
    r = ilqr.solve(problem)
    if not r.success:
        print(f"warning: solve from x0 = {problem.x0} ended {r.status}", file=sys.stderr)
    return r


def times(problem: ilqr.Problem) -> np.ndarray:
    """The N + 1 knot times (s) of ``problem``."""
    return np.arange(problem.horizon + 1) * problem.dt


def hand(theta: np.ndarray, lengths: Sequence[float]) -> np.ndarray:
    """Hand positions (m), shoulder at the origin, of joint angles ``theta``
    (..., 2): ``(l1 cos θ1 + l2 cos(θ1 + θ2), l1 sin θ1 + l2 sin(θ1 + θ2))``."""
    l1, l2 = lengths
    t1, t12 = theta[..., 0], theta[..., 0] + theta[..., 1]
    return np.stack([l1 * np.cos(t1) + l2 * np.cos(t12), l1 * np.sin(t1) + l2 * np.sin(t12)], -1)


def arm_lengths() -> tuple[float, float]:
    """The muscle arm's segment lengths (m), from the model's parameters."""
    l1, l2 = ilqr.models.MuscleArm().params["length"]
    return float(l1), float(l2)


def _pi_label(v: float, _pos: object = None) -> str:
    k = round(2 * v / math.pi)  # in halves of π
    if abs(v - k * math.pi / 2) > 1e-9:
        return f"{v:.2f}"
    if k == 0:
        return "0"
    sign = "−" if k < 0 else ""
    k = abs(k)
    if k % 2 == 0:
        n = k // 2
        return f"{sign}π" if n == 1 else f"{sign}{n}π"
    return f"{sign}π/2" if k == 1 else f"{sign}{k}π/2"


def pi_axis(axis: object) -> None:
    """Ticks at multiples of π/2, labelled 0, π/2, π, ... (``axis``: ax.xaxis or
    ax.yaxis)."""
    axis.set_major_locator(MultipleLocator(math.pi / 2))  # type: ignore[attr-defined]
    axis.set_major_formatter(FuncFormatter(_pi_label))  # type: ignore[attr-defined]
