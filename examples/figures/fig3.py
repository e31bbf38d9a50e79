"""The paper's Fig. 3: how the muscle-controlled arm's trajectory converges with
the iterations, from the poor initial control u = 0.1 (it 0).

``fig3_muscle_iterations.png``: the hand path in the plane (shoulder at the
origin) after 0, 1, 2, 4, 8 iterations and at convergence, with the start and
the target; beside it the joint angles against time for the same iterates.
An iteration here is a step taken (as in the paper's ILQR, which takes
every step): the default method checks its first step against the predicted
reduction and, if it falls short, repeats it with more regularisation, an
iteration of ``nit`` that leaves the controls unchanged. The iterate after k
steps is the solve stopped by a callback after its k-th accepted iteration
(the solver is deterministic, so it is the full solve's; the script checks
the cost against the full solve's ``cost_history``).

``python examples/figures/fig3.py [--out DIR] [--quick]``
"""

from __future__ import annotations

import sys
from pathlib import Path

import common
import matplotlib.pyplot as plt
import numpy as np

import ilqr

ITERATIONS = (0, 1, 2, 4, 8)


def stop_after(k: int):
    """A callback that stops the solve after its k-th accepted step."""
    taken = 0

    def callback(record: dict) -> bool:
        nonlocal taken
        taken += bool(record["accepted"])
        return taken >= k

    return callback


def iterates(p: ilqr.Problem, ks: tuple[int, ...]) -> tuple[list, ilqr.OptimizeResult]:
    """The solves stopped after each k of ``ks`` steps, and the full solve."""
    full = common.solved(p)
    accepted = np.flatnonzero(full.trace["accepted"])  # iterations (0-based) that took a step
    out = []
    for k in ks:
        if k > len(accepted):
            break
        r = ilqr.solve(p, max_iter=0) if k == 0 else ilqr.solve(p, callback=stop_after(k))
        # the same iterate as the full solve's after its k-th step
        expected = full.cost_history[accepted[k - 1] + 1 if k else 0]
        if not np.isclose(r.cost, expected, rtol=1e-12, atol=0.0):
            raise RuntimeError(f"{k} steps gave cost {r.cost}, the full solve {expected}")
        out.append((k, r))
    return out, full


def fig3(out: Path, ks: tuple[int, ...], horizon: int | None) -> Path:
    p = ilqr.problems.muscle_arm_reach()
    if horizon is not None:
        p.horizon = horizon
    its, full = iterates(p, ks)
    lengths = common.arm_lengths()
    t = common.times(p)
    x0 = np.asarray(p.x0, dtype=float)
    target = np.asarray(p.target, dtype=float)

    fig = plt.figure(figsize=(9.0, 4.6), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=(1.25, 1))
    ax = fig.add_subplot(grid[:, 0])
    ax_t1 = fig.add_subplot(grid[0, 1])
    ax_t2 = fig.add_subplot(grid[1, 1], sharex=ax_t1)

    # the arm drawn at its start and target postures
    for th, ls, label in ((x0, "--", "arm at start"), (target, "-", "arm at target")):
        h = common.hand(th[:2], lengths)
        elbow = lengths[0] * np.array([np.cos(th[0]), np.sin(th[0])])
        ax.plot([0, elbow[0], h[0]], [0, elbow[1], h[1]], ls, color="0.65", lw=2.5, label=label)
        ax.plot([0, elbow[0]], [0, elbow[1]], "o", color="0.65", ms=4)
    ax.plot(0, 0, "o", color="k", ms=5)
    ax.annotate(
        "shoulder", (0, 0), xytext=(-7, 0), textcoords="offset points", ha="right", va="center"
    )

    colors = plt.get_cmap("viridis")(np.linspace(0.0, 0.85, len(its)))
    curves = [(f"it {k}", r, c, "-") for (k, r), c in zip(its, colors)]
    steps = int(np.count_nonzero(full.trace["accepted"]))
    curves.append((f"it {steps} (converged)", full, "k", "-"))
    for label, r, c, ls in curves:
        h = common.hand(r.x[:, :2], lengths)
        lw = 2.2 if r is full else 1.5
        ax.plot(h[:, 0], h[:, 1], ls, color=c, lw=lw, label=label)
        ax.plot(h[-1, 0], h[-1, 1], "o", color=c, ms=3.5)
        ax_t1.plot(t, r.x[:, 0], ls, color=c, lw=lw)
        ax_t2.plot(t, r.x[:, 1], ls, color=c, lw=lw)
    h0, h1 = common.hand(x0[:2], lengths), common.hand(target[:2], lengths)
    ax.plot(*h0, "o", ms=9, mfc="white", mec="k", mew=1.5, label="start", zorder=5)
    ax.plot(*h1, "*", ms=15, color="gold", mec="k", mew=0.8, label="target", zorder=5)
    ax.set_aspect("equal")
    ax.set_xlabel("hand x (m)")
    ax.set_ylabel("hand y (m)")
    ax.set_title("hand path (dots: the hand at the final time)")
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncols=5)

    for a, j in ((ax_t1, 0), (ax_t2, 1)):
        a.axhline(target[j], color=common.JOINT_COLORS[j], ls=":", lw=1.2)
        a.set_ylabel(f"{common.JOINT_NAMES[j]} (rad)")
    ax_t1.set_title("joint angles (dotted: target)")
    ax_t1.tick_params(labelbottom=False)
    ax_t2.set_xlabel("time (s)")
    ax_t2.set_xlim(t[0], t[-1])
    fig.suptitle(
        "Fig. 3: muscle-controlled arm, trajectories by iteration from u = 0.1", fontsize=11
    )
    return common.save(fig, out, "fig3_muscle_iterations.png")


def main(argv: list[str] | None = None) -> list[Path]:
    args = common.parser(__doc__.split("\n\n")[0]).parse_args(argv)
    ks = ITERATIONS[:3] if args.quick else ITERATIONS
    with plt.rc_context(common.STYLE):
        return [fig3(args.out, ks, 20 if args.quick else None)]


if __name__ == "__main__":
    main(sys.argv[1:])
