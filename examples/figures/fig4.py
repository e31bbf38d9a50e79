"""The paper's Fig. 4: the cost against the iterations on the muscle-controlled
arm from 8 random initial control sequences, for ILQR, DDP and CGD.

``fig4_muscle_cost_vs_iteration.png``: three panels sharing the (log) cost
axis, one per method, a line per start. The starts are
``ilqr.random_initial_controls(p, 8, seed=0)`` (uniform in the muscles'
bounds [0, 1]; start i seeded with 0 + i, the same for every method), each
solved by ``ilqr.solve_many`` with the method's default options and at most
``MAX_ITER`` iterations. The cost at iteration k is ``cost_history[k]`` (k = 0:
the start's), so an iteration that took no step (a rejected step repeated with
more regularisation) is a flat segment. The iteration axis is linear up to 1
and logarithmic above, so that ILQR's first iterations and CGD's long tail
both show. The dotted line is the lowest final cost of the 24 runs; a dot
marks where a solve stopped converged. The panel titles count the converged
solves and those ending within ``RTOL`` (relative) of that lowest cost.

``python examples/figures/fig4.py [--out DIR] [--quick]``
"""

from __future__ import annotations

import sys
from pathlib import Path

import common
import matplotlib.pyplot as plt
import numpy as np

import ilqr

METHODS = (("ilqr", "ILQR"), ("ddp", "DDP"), ("cgd", "CGD"))
SEED = 0
STARTS = 8
#: Enough for every method to converge from these starts (CGD needs 1000–1600
#: iterations on this problem, ILQR and DDP tens to about a hundred and fifty).
MAX_ITER = 2000
#: "Near the best" in the panel titles: final cost − best ≤ RTOL · best.
RTOL = 1e-3


def fig4(out: Path, starts: int, max_iter: int, horizon: int | None) -> Path:
    p = ilqr.problems.muscle_arm_reach()
    if horizon is not None:
        p.horizon = horizon
    u_inits = ilqr.random_initial_controls(p, starts, seed=SEED)
    batches = {m: ilqr.solve_many(p, u_inits, method=m, max_iter=max_iter) for m, _ in METHODS}
    best = min(b.best_cost for b in batches.values())

    fig, axes = plt.subplots(
        1, len(METHODS), figsize=(10.0, 4.2), sharey=True, sharex=True, layout="constrained"
    )
    colors = plt.get_cmap("tab10")(np.arange(starts) % 10)
    for ax, (method, name) in zip(axes, METHODS):
        b = batches[method]
        for i, r in enumerate(b.results):
            h = np.asarray(r.cost_history, dtype=float)
            ax.plot(np.arange(len(h)), h, color=colors[i], lw=1.2, label=f"start {SEED + i}")
            if r.success:
                ax.plot(len(h) - 1, h[-1], "o", color=colors[i], ms=3.5)
        ax.axhline(best, color="k", ls=":", lw=1.0)
        nit = np.median(b.nit)
        converged = int(np.count_nonzero(b.success))
        near = int(np.count_nonzero(b.costs - best <= RTOL * abs(best)))
        ax.set_title(
            f"{name}: {converged}/{starts} converged, median {nit:g} iterations\n"
            f"{near}/{starts} end within {RTOL:g} of the best",
            fontsize=9,
        )
        ax.set_xlabel("iteration (log scale above 1)")
        ax.set_yscale("log")
        ax.set_xscale("symlog", linthresh=1.0, linscale=0.4)
        ax.set_xlim(0, max_iter)
        ticks = [0] + [10**k for k in range(int(np.log10(max_iter)) + 1)]
        ax.set_xticks(ticks, [f"{k:d}" for k in ticks])
    axes[0].set_ylabel("cost")
    axes[0].plot([], [], ":", color="k", lw=1.0, label=f"best final cost {best:.4g}")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=5)
    fig.suptitle(
        f"Fig. 4: muscle-controlled arm, cost vs iteration from {starts} random initial "
        f"controls (seed {SEED}; at most {max_iter} iterations)",
        fontsize=11,
    )
    for method, name in METHODS:
        b = batches[method]
        print(
            f"{name}: best {b.best_cost:.8g}, nit {b.nit.tolist()}, "
            f"status {sorted(set(b.status))}, {b.time:.2f} s"
        )
    return common.save(fig, out, "fig4_muscle_cost_vs_iteration.png")


def main(argv: list[str] | None = None) -> list[Path]:
    args = common.parser(__doc__.split("\n\n")[0]).parse_args(argv)
    with plt.rc_context(common.STYLE):
        if args.quick:
            return [fig4(args.out, 2, 5, 20)]
        return [fig4(args.out, STARTS, MAX_ITER, None)]


if __name__ == "__main__":
    main(sys.argv[1:])
