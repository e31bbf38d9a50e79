"""The paper's Fig. 2, optimal trajectories of its three problems
(docs/models.md), solved by ``ilqr.solve`` with the default method:

- ``fig2a_torque_arm.png``: (A) the torque-controlled arm's joint angles
  reaching θ* = (1, 1.5) rad, and its joint torques;
- ``fig2b_muscle_arm.png``: (B) the muscle-controlled arm's joint angles, its
  six muscle activations and six neural inputs;
- ``fig2c_pendulum.png``: (C) pendulum phase portraits of the optimal
  trajectories from a grid of starts to the upright target.

``python examples/figures/fig2.py [--out DIR] [--quick] [--grid ROWS COLS]``
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import common
import matplotlib.pyplot as plt
import numpy as np

import ilqr


def angle_panel(
    ax, t: np.ndarray, x: np.ndarray, target: np.ndarray, legend_loc: str = "upper left"
) -> None:
    """θ1(t), θ2(t), with the targets as dotted lines labelled on the right."""
    for j in range(2):
        c = common.JOINT_COLORS[j]
        ax.plot(t, x[:, j], color=c, label=common.JOINT_NAMES[j])
        ax.axhline(target[j], color=c, ls=":", lw=1.2)
    ax.plot([], [], ":", color="0.3", lw=1.2, label="target θ*")
    right = ax.secondary_yaxis("right")
    right.set_yticks(target[:2], [f"θ{'₁₂'[j]}* = {target[j]:g}" for j in range(2)])
    for j, label in enumerate(right.get_yticklabels()):
        label.set_color(common.JOINT_COLORS[j])
    right.tick_params(length=0)
    ax.set_ylabel("joint angle (rad)")
    ax.legend(loc=legend_loc, frameon=True, framealpha=0.95, edgecolor="none")


def steps(ax, t: np.ndarray, u: np.ndarray, **kw) -> None:
    """Controls held over each step (zero-order hold), as a staircase."""
    ax.step(t, np.append(u, u[-1]), where="post", **kw)


def fig2a(out: Path) -> Path:
    p = ilqr.problems.torque_arm_reach()
    r = common.solved(p)
    t = common.times(p)
    fig, (ax1, ax2) = plt.subplots(
        2, 1, figsize=(5.5, 4.6), sharex=True, height_ratios=(3, 2), layout="constrained"
    )
    angle_panel(ax1, t, r.x, np.asarray(p.target))
    ax1.set_title(f"Fig. 2A: torque-controlled arm, optimal reach (cost {r.cost:.3g})")
    for j in range(2):
        steps(ax2, t, r.u[:, j], color=common.JOINT_COLORS[j], label=f"τ{'₁₂'[j]}")
    ax2.axhline(0, color="0.5", lw=0.6)
    ax2.set_ylabel("joint torque (N·m)")
    ax2.set_xlabel("time (s)")
    ax2.legend(loc="upper right", ncols=2)
    ax2.set_xlim(t[0], t[-1])
    return common.save(fig, out, "fig2a_torque_arm.png")


def fig2b(out: Path) -> Path:
    p = ilqr.problems.muscle_arm_reach()
    r = common.solved(p)
    t = common.times(p)
    fig, axes = plt.subplots(
        3, 1, figsize=(6.4, 6.6), sharex=True, height_ratios=(3, 2, 2), layout="constrained"
    )
    angle_panel(axes[0], t, r.x, np.asarray(p.target), legend_loc="lower left")
    axes[0].set_title(f"Fig. 2B: muscle-controlled arm, optimal reach (cost {r.cost:.3g})")
    for i, name in enumerate(common.MUSCLE_LABELS):
        c = common.MUSCLE_COLORS[i]
        axes[1].plot(t, r.x[:, 4 + i], color=c, label=name)
        steps(axes[2], t, r.u[:, i], color=c, label=name)
    axes[1].set_ylabel("activation a")
    axes[2].set_ylabel("neural input u")
    for ax in axes[1:]:
        ax.set_ylim(-0.04, 1.04)
    axes[2].set_xlabel("time (s)")
    axes[2].set_xlim(t[0], t[-1])
    fig.legend(
        *axes[1].get_legend_handles_labels(),
        loc="outside lower center",
        ncols=3,
        title="muscle groups",
    )
    return common.save(fig, out, "fig2b_muscle_arm.png")


def start_grid(rows: int, cols: int) -> list[np.ndarray]:
    """Pendulum starts (θ, θ̇) on a rows × cols grid over θ ∈ [−π, π] rad,
    θ̇ ∈ [−4, 4] rad/s, row by row, as Rust's ``PendulumSwingUp::start_grid``
    (docs/models.md: the paper shows its starts but gives no values)."""

    def lin(n: int, lo: float, hi: float) -> np.ndarray:
        return np.linspace(lo, hi, n) if n > 1 else np.array([0.5 * (lo + hi)])

    return [
        np.array([th, om]) for om in lin(rows, -4.0, 4.0) for th in lin(cols, -math.pi, math.pi)
    ]


def fig2c(out: Path, rows: int, cols: int, horizon: int | None) -> Path:
    """Optimal trajectories from the starts of ``start_grid`` (less the target
    itself), each solved from zero controls over the horizon."""
    base = ilqr.problems.pendulum_swing_up()
    if horizon is not None:
        base.horizon = horizon
    hanging = np.asarray(base.x0, dtype=float)
    target = np.asarray(base.target, dtype=float)
    starts = [x0 for x0 in start_grid(rows, cols) if not np.allclose(x0, target)]
    fig, ax = plt.subplots(figsize=(6.4, 5.4), layout="constrained")
    # tab20's dark hues first, then its light ones: neighbouring starts differ
    tab20 = plt.get_cmap("tab20")
    colors = [tab20(2 * i % 20 + 2 * i // 20 % 2) for i in range(len(starts))]
    for i, x0 in enumerate(starts):
        p = ilqr.problems.pendulum_swing_up(x0=x0, horizon=base.horizon)
        r = common.solved(p)
        c = colors[i]
        ax.plot(r.x[:, 0], r.x[:, 1], color=c, lw=1.3)
        ax.plot(*x0, "o", color=c, ms=5, mec="k", mew=0.6)
        ax.annotate(
            f"S{i + 1}",
            x0,
            xytext=(4, 4),
            textcoords="offset points",
            fontsize=7,
            color="0.2",
        )
    # the legend's entries, drawn once each
    ax.plot([], [], "-", color="0.4", label="optimal trajectory")
    ax.plot([], [], "o", color="0.8", mec="k", mew=0.6, ms=5, label="start $S_i$")
    for th in (hanging[0], -hanging[0]):
        ax.plot(th, hanging[1], "s", ms=9, mfc="none", mec="k", mew=1.4)
    ax.plot([], [], "s", ms=9, mfc="none", mec="k", mew=1.4, label="hanging start (±π, 0)")
    ax.plot(*target, "*", ms=15, color="gold", mec="k", mew=0.8, label="target (upright, at rest)")
    common.pi_axis(ax.xaxis)
    ax.axhline(0, color="0.5", lw=0.6)
    ax.axvline(0, color="0.5", lw=0.6)
    ax.set_xlabel("θ (rad from upright)")
    ax.set_ylabel("θ̇ (rad/s)")
    T = base.horizon * base.dt
    ax.set_title(f"Fig. 2C: inverted pendulum, optimal swing-ups (T = {T:g} s)")
    fig.legend(loc="outside lower center", ncols=4)
    return common.save(fig, out, "fig2c_pendulum.png")


def main(argv: list[str] | None = None) -> list[Path]:
    ap = common.parser(__doc__.split("\n\n")[0])
    ap.add_argument(
        "--grid",
        nargs=2,
        type=int,
        metavar=("ROWS", "COLS"),
        help="pendulum starts: ROWS values of θ̇ by COLS values of θ (default 3 5; quick 2 2)",
    )
    args = ap.parse_args(argv)
    rows, cols = args.grid or ((2, 2) if args.quick else (3, 5))
    with plt.rc_context(common.STYLE):
        return [
            fig2a(args.out),
            fig2b(args.out),
            fig2c(args.out, rows, cols, 50 if args.quick else None),
        ]


if __name__ == "__main__":
    main(sys.argv[1:])
