"""The paper's Fig. 5: the muscle-controlled arm solved by ILQR from 100 random
initial control sequences, and the local minima they end in.

``fig5_muscle_random_starts.png``: the converged joint angles against time
(θ1, θ2) and the hand paths, the runs whose final cost is within ``RTOL``
(relative) of the best drawn dark, the rest light; beside them the final
costs, sorted, as their excess over the best (cost / best − 1, on a scale
linear below 1e-5 and logarithmic above: the steps are the local minima). The
starts are ``ilqr.random_initial_controls(p, 100, seed=0)`` (uniform in the
muscles' bounds [0, 1], start i seeded with 0 + i), solved by
``ilqr.solve_many`` with the default method and options.

``fig5_muscle_random_starts.json``: the numbers: seed, count, method, rtol,
best cost, the fraction within rtol of it, the sorted final costs, the
status counts, the iterations.

``python examples/figures/fig5.py [--out DIR] [--quick]``
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import common
import matplotlib.pyplot as plt
import numpy as np

import ilqr

SEED = 0
STARTS = 100
METHOD = "ilqr"
#: "Near the best": final cost − best ≤ RTOL · best.
RTOL = 1e-3
#: Sorted final costs of converged runs closer than this (relative) count as
#: one minimum (within a minimum they agree to about 1e-12 on this problem).
MINIMUM_GAP = 1e-6


def minima(sorted_costs: np.ndarray, gap: float) -> list[tuple[float, int]]:
    """Groups of the sorted finite costs, a new group where a cost exceeds the
    previous by more than ``gap`` relative: (lowest cost, count) per group."""
    groups: list[tuple[float, int]] = []
    prev = None
    for c in sorted_costs[np.isfinite(sorted_costs)]:
        if prev is None or c - prev > gap * abs(prev):
            groups.append((float(c), 0))
        groups[-1] = (groups[-1][0], groups[-1][1] + 1)
        prev = c
    return groups


def fig5(out: Path, starts: int, max_iter: int | None, horizon: int | None) -> list[Path]:
    p = ilqr.problems.muscle_arm_reach()
    if horizon is not None:
        p.horizon = horizon
    u_inits = ilqr.random_initial_controls(p, starts, seed=SEED)
    batch = ilqr.solve_many(p, u_inits, method=METHOD, max_iter=max_iter)
    near = batch.within(RTOL)
    fraction = batch.fraction_within(RTOL)
    # the minima: the final costs of the converged runs, grouped
    converged = np.sort(batch.costs[batch.success])
    groups = minima(converged, MINIMUM_GAP)
    lengths = common.arm_lengths()
    t = common.times(p)
    x0 = np.asarray(p.x0, dtype=float)
    target = np.asarray(p.target, dtype=float)

    fig = plt.figure(figsize=(11.0, 5.4), layout="constrained")
    grid = fig.add_gridspec(2, 3, width_ratios=(1.25, 1, 1))
    ax_t1 = fig.add_subplot(grid[0, 0])
    ax_t2 = fig.add_subplot(grid[1, 0], sharex=ax_t1)
    ax_h = fig.add_subplot(grid[:, 1])
    ax_c = fig.add_subplot(grid[:, 2])

    # the rest first (light), those near the best on top (dark)
    order = sorted(range(starts), key=lambda i: bool(near[i]))
    for i in order:
        r = batch.results[i]
        dark = bool(near[i])
        lw, alpha = (1.3, 0.9) if dark else (0.9, 0.35)
        for a, j in ((ax_t1, 0), (ax_t2, 1)):
            a.plot(t, r.x[:, j], color="k" if dark else "0.7", lw=lw, alpha=alpha)
        h = common.hand(r.x[:, :2], lengths)
        ax_h.plot(h[:, 0], h[:, 1], color="k" if dark else "0.7", lw=lw, alpha=alpha)

    for a, j in ((ax_t1, 0), (ax_t2, 1)):
        a.axhline(target[j], color=common.JOINT_COLORS[j], ls=":", lw=1.4)
        a.set_ylabel(f"{common.JOINT_NAMES[j]} (rad)")
    ax_t1.set_title("joint angles (dotted: target)")
    ax_t1.tick_params(labelbottom=False)
    ax_t2.set_xlabel("time (s)")
    ax_t2.set_xlim(t[0], t[-1])

    # the arm drawn at its start and target postures (as in Fig. 3)
    for th, ls, label in ((x0, "--", "arm at start"), (target, "-", "arm at target")):
        h = common.hand(th[:2], lengths)
        elbow = lengths[0] * np.array([np.cos(th[0]), np.sin(th[0])])
        ax_h.plot([0, elbow[0], h[0]], [0, elbow[1], h[1]], ls, color="0.8", lw=2.5, label=label)
        ax_h.plot([0, elbow[0]], [0, elbow[1]], "o", color="0.8", ms=4)
    ax_h.plot(0, 0, "o", color="k", ms=5)
    h0, h1 = common.hand(x0[:2], lengths), common.hand(target[:2], lengths)
    ax_h.plot(*h0, "o", ms=9, mfc="white", mec="k", mew=1.5, label="start", zorder=5)
    ax_h.plot(*h1, "*", ms=15, color="gold", mec="k", mew=0.8, label="target", zorder=5)
    ax_h.set_aspect("equal")
    ax_h.set_xlabel("hand x (m)")
    ax_h.set_ylabel("hand y (m)")
    ax_h.set_title("hand paths (shoulder at the origin)")

    # the final costs as their excess over the best, relative (they lie within
    # 2% of each other, too close for a log scale of the costs themselves)
    rank = np.arange(1, starts + 1)
    excess = batch.sorted_costs / batch.best_cost - 1.0
    sorted_near = excess <= RTOL
    ax_c.plot(rank[sorted_near], excess[sorted_near], "o", color="k", ms=3)
    ax_c.plot(rank[~sorted_near], excess[~sorted_near], "o", color="0.65", ms=3)
    ax_c.axhline(RTOL, color="k", ls=":", lw=1.0)
    ax_c.set_yscale("symlog", linthresh=1e-5, linscale=0.5)
    ax_c.set_ylim(-1e-6, max(0.1, 2 * float(np.nanmax(excess[np.isfinite(excess)]))))
    ax_c.set_xlabel("run, by final cost")
    ax_c.set_ylabel("final cost / best − 1")
    ax_c.set_title(f"final costs, sorted (dotted: {RTOL:g})")
    ax_c.set_xlim(0, starts + 1)

    # legend entries, drawn once each
    ax_h.plot([], [], color="k", lw=1.3, label=f"within {RTOL:g} of the best ({near.sum()})")
    ax_h.plot([], [], color="0.7", lw=0.9, label=f"the rest ({starts - near.sum()})")
    fig.legend(*ax_h.get_legend_handles_labels(), loc="outside lower center", ncols=6)
    fig.suptitle(
        f"Fig. 5: muscle-controlled arm, ILQR from {starts} random initial controls "
        f"(seed {SEED}); {near.sum()}/{starts} end within {RTOL:g} of the best cost, "
        f"{batch.best_cost:.6g}",
        fontsize=11,
    )

    status = Counter(batch.status)
    summary = {
        "problem": "muscle_arm_reach",
        "method": METHOD,
        "options": {},
        "max_iter": max_iter,
        "horizon": p.horizon,
        "seed": SEED,
        "count": starts,
        "rtol": RTOL,
        "best_cost": batch.best_cost,
        "best_index": batch.best_index,
        "within": int(near.sum()),
        "fraction_within": fraction,
        "minimum_gap": MINIMUM_GAP,
        "minima_of_converged_runs": [{"cost": c, "count": k} for c, k in groups],
        "not_converged": int(np.count_nonzero(~batch.success)),
        "status_counts": dict(sorted(status.items())),
        "nit_median": float(np.median(batch.nit)),
        "nit_max": int(batch.nit.max()),
        "nit": batch.nit.tolist(),
        "costs": batch.costs.tolist(),
        "sorted_costs": batch.sorted_costs.tolist(),
    }
    print(
        f"{near.sum()}/{starts} within {RTOL:g} of the best {batch.best_cost:.8g} "
        f"(fraction {fraction:g}); {len(groups)} minima (gap {MINIMUM_GAP:g}); "
        f"status {dict(status)}; nit median {np.median(batch.nit):g}, max {batch.nit.max()}; "
        f"{batch.time:.2f} s"
    )
    png = common.save(fig, out, "fig5_muscle_random_starts.png")
    path = out / "fig5_muscle_random_starts.json"
    # a key a line, each value compact
    lines = (f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in summary.items())
    path.write_text("{\n" + ",\n".join(lines) + "\n}\n")
    print(f"wrote {path}")
    return [png, path]


def main(argv: list[str] | None = None) -> list[Path]:
    args = common.parser(__doc__.split("\n\n")[0]).parse_args(argv)
    with plt.rc_context(common.STYLE):
        if args.quick:
            return fig5(args.out, 2, 5, 20)
        return fig5(args.out, STARTS, None, None)


if __name__ == "__main__":
    main(sys.argv[1:])
