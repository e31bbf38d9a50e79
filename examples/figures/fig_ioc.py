"""Inverse optimal control of the muscle arm's reach (issue 31).

``fig_ioc_muscle.png``, from ``examples/inverse_optimal_control.py``'s muscle
case: the muscle arm's reach from (0.2, 0.5) to (1.3, 1.0) rad with an effort
weight of 3, terminal velocity weights of 0.03, the elbow's terminal position
weight 1 and a forearm mass of 1.0 kg, recorded in 10 trials with noise of
0.01 rad on the joint angles; L-BFGS-B on the gradients of ``ilqr.vjp``
recovers the four values. Panels: (A) the recorded trials (dots), the true
optimal angles and the fitted reach's; (B) the relative error of each value
over ``--seeds`` noise draws (dots; the first draw's, the one of panel A,
circled), the Cramér–Rao bound (±1 and ±2 standard deviations: what any
unbiased fit can do) and the ±2 % of issue 31's target. About 8 s (20 draws).

``python examples/figures/fig_ioc.py [--out DIR] [--quick] [--seeds S]``
"""

from __future__ import annotations

import sys
from pathlib import Path

import common
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import inverse_optimal_control as ioc  # noqa: E402

SEEDS = 20


def fig_ioc(out: Path, seeds: int) -> Path:
    case = ioc.MUSCLE
    first = ioc.fit(case, seed=0)
    bound = ioc.cramer_rao(case)
    errors, failed = [], 0
    for seed in range(seeds):
        try:
            f = first if seed == 0 else ioc.fit(case, seed=seed)
        except (RuntimeError, ValueError):
            failed += 1
            continue
        errors.append(100 * (f.found / case.truth - 1))
    ioc.report(first, bound)

    fig, (ax_q, ax_e) = plt.subplots(
        1, 2, figsize=(10.5, 4.0), gridspec_kw={"width_ratios": [1.25, 1]}, layout="constrained"
    )
    t = common.times(case.problem(case.truth))
    for j, name in enumerate(common.JOINT_NAMES):
        color = common.JOINT_COLORS[j]
        for trial in first.recorded:
            ax_q.plot(t, trial[:, j], ".", color=color, ms=1.5, alpha=0.35)
        ax_q.plot(t, first.true_angles[:, j], color=color, label=f"{name}: true")
        ax_q.plot(t, first.fitted[:, j], color="k", lw=0.9, ls="--")
    ax_q.plot([], [], "k--", lw=0.9, label="fitted")
    ax_q.plot([], [], ".", color="0.4", label=f"{case.trials} recorded trials")
    ax_q.set_xlabel("time (s)")
    ax_q.set_ylabel("joint angle (rad)")
    ax_q.set_title(
        f"A. Recorded, true and fitted reach ({first.solves} solves, {first.seconds:.2f} s)"
    )
    ax_q.legend(loc="lower right")

    labels = [
        f"{name}\ntrue {v:g}, fit {f:.4g}"
        for name, v, f in zip(case.names, case.truth, first.found)
    ]
    x = np.arange(len(case.names))
    for k, b in ((2, 0.12), (1, 0.25)):
        ax_e.bar(
            x,
            2 * k * 100 * bound,
            bottom=-k * 100 * bound,
            width=0.5,
            color="#1f77b4",
            alpha=b,
            label=f"Cramér–Rao ±{k} sd",
        )
    e = np.array(errors)
    jitter = np.linspace(-0.12, 0.12, len(e))
    for i in x:
        ax_e.plot(i + jitter, e[:, i], "o", color="k", ms=2.5)
        ax_e.plot(i + jitter[0], e[0, i], "o", mfc="none", mec="#d62728", ms=7)
    for s in (-2, 2):
        ax_e.axhline(s, color="#d62728", lw=0.8, ls=":")
    ax_e.plot([], [], ":", color="#d62728", label="±2 % (target)")
    ax_e.set_xticks(x, labels, fontsize=7)
    ax_e.set_ylabel("error of the fitted value (%)")
    note = f"; {failed} failed" if failed else ""
    ax_e.set_title(f"B. Errors over {len(e)} noise draws{note}")
    ax_e.legend(loc="upper right", fontsize=7)
    return common.save(fig, out, "fig_ioc_muscle.png")


def main(argv: list[str] | None = None) -> list[Path]:
    parser = common.parser(__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=None, help=f"noise draws (default {SEEDS})")
    args = parser.parse_args(argv)
    seeds = args.seeds or (2 if args.quick else SEEDS)
    with plt.rc_context(common.STYLE):
        return [fig_ioc(args.out, seeds)]


if __name__ == "__main__":
    main(sys.argv[1:])
