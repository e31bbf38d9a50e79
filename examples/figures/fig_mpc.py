"""Receding-horizon control of the muscle arm's reach after a push (issue 15).

``fig_mpc_push.png``: the muscle arm reaches θ* = (1, 1.5) rad in 0.5 s; after
step 20 (t = 0.2 s) a push kicks the elbow's velocity by ``--kick`` rad/s
(default 1: a brief elbow torque pulse, as a state increment,
``ilqr.simulate(..., perturbation=...)``). Four policies on the same push:

- the open-loop optimal controls of the unpushed reach (``open_loop=True``);
- the fixed-gain feedback law ``u + K (x − x̄)`` of that solve;
- ``ilqr.MPC(problem)``: from every measured state, one warm-started ILQR
  iteration over the rest of the movement (the shrinking window);
- ``ilqr.MPC(problem, max_iter=200)``: re-solving to convergence at every step.

Panels: (A) the joint angles against time, (B) the hand path, (C) the six
muscle inputs of the one-iteration MPC against the unpushed optimum, (D) the
wall-clock time per MPC step (one and three iterations; the first step, a cold
solve, left out) over ``--repeats`` closed loops, with the medians. The
legend gives each policy's closed-loop cost. The script prints the same
numbers. About 2 s.

``python examples/figures/fig_mpc.py [--out DIR] [--quick] [--kick K] [--repeats R]``
"""

from __future__ import annotations

import sys
from pathlib import Path

import common
import matplotlib.pyplot as plt
import numpy as np

import ilqr

KICK = 1.0
AT = 20
REPEATS = 20

#: policy -> (colour, line style)
POLICIES = {
    "open loop": ("0.55", "--"),
    "fixed gains": ("#ff7f0e", ":"),
    "MPC, 1 iteration per step": ("#1f77b4", "-"),
    "MPC, converged every step": ("#2ca02c", (0, (1, 2))),
}


def push(problem: ilqr.Problem, kick: float) -> np.ndarray:
    """The perturbation: the elbow's velocity (state 3) jumps by ``kick`` after
    step ``AT``."""
    d = np.zeros((problem.horizon, problem.state_dim))
    d[AT, 3] = kick
    return d


def run(kick: float, repeats: int) -> dict:
    """The four closed loops on the push, and the MPC's step times."""
    p = ilqr.problems.muscle_arm_reach()
    r = common.solved(p)
    d = push(p, kick)
    sims = {
        "open loop": ilqr.simulate(p, r, trials=1, open_loop=True, perturbation=d),
        "fixed gains": ilqr.simulate(p, r, trials=1, perturbation=d),
        "MPC, 1 iteration per step": ilqr.simulate(p, ilqr.MPC(p), perturbation=d),
        "MPC, converged every step": ilqr.simulate(p, ilqr.MPC(p, max_iter=200), perturbation=d),
    }
    step_times = {}
    for iters in (1, 3):
        mpc = ilqr.MPC(p, max_iter=iters)
        # repeated closed loops (the controller is reset before each): the
        # steps after the first, in ms
        t = [ilqr.simulate(p, mpc, perturbation=d).step_time[0, 1:] for _ in range(repeats)]
        step_times[iters] = np.concatenate(t) * 1e3
    return {"problem": p, "optimum": r, "sims": sims, "step_times": step_times}


def table(res: dict, kick: float) -> None:
    p, r = res["problem"], res["optimum"]
    target = np.asarray(p.target, dtype=float)[:2]
    print(f"muscle arm, elbow kick {kick} rad/s after step {AT}; unpushed optimum {r.cost:.6e}")
    full = res["sims"]["MPC, converged every step"].cost[0]
    for name, s in res["sims"].items():
        err = np.abs(s.x[0, -1, :2] - target).max()
        print(
            f"  {name:<27} cost {s.cost[0]:.6e} ({s.cost[0] / full - 1:+.2%} vs converged)"
            f"   |θ(T) − θ*| {err:.2e} rad"
        )
    for iters, t in res["step_times"].items():
        print(
            f"  MPC step, {iters} iteration(s): median {np.median(t):.3f} ms, "
            f"90th percentile {np.percentile(t, 90):.3f} ms, max {t.max():.3f} ms ({len(t)} steps)"
        )


def fig_mpc(out: Path, kick: float, repeats: int) -> Path:
    res = run(kick, repeats)
    table(res, kick)
    p, r, sims = res["problem"], res["optimum"], res["sims"]
    t = common.times(p)
    fig, axes = plt.subplots(2, 2, figsize=(10.0, 8.0), layout="constrained")
    ax_theta, ax_hand, ax_u, ax_time = axes.ravel()
    t_push = AT * p.dt + p.dt
    for j in range(2):
        ax_theta.plot(t, r.x[:, j], color="k", lw=0.8, alpha=0.35)
        ax_theta.axhline(p.target[j], color=common.JOINT_COLORS[j], lw=0.8, ls="-", alpha=0.5)
    for name, s in sims.items():
        color, ls = POLICIES[name]
        for j in range(2):
            ax_theta.plot(
                t,
                s.x[0, :, j],
                color=color,
                ls=ls,
                label=f"{name}: cost {s.cost[0]:.3e}" if j == 0 else None,
            )
    ax_theta.plot([], [], color="k", lw=0.8, alpha=0.35, label=f"unpushed optimum: {r.cost:.3e}")
    ax_theta.axvline(t_push, color="0.3", lw=0.8, ls="-.")
    ax_theta.annotate(
        f"push: Δθ̇₂ = {kick:g} rad/s",
        (t_push, 1.5),
        xytext=(-4, -4),
        textcoords="offset points",
        ha="right",
        va="top",
        fontsize=7.5,
    )
    for j, name in enumerate(common.JOINT_NAMES):
        ax_theta.annotate(
            name,
            (t[0], r.x[0, j]),
            xytext=(2, -11 if j == 0 else 5),
            textcoords="offset points",
            fontsize=7.5,
            color=common.JOINT_COLORS[j],
        )
    ax_theta.set_xlabel("time (s)")
    ax_theta.set_ylabel("joint angle (rad); targets as lines")
    ax_theta.set_title("A. Joint angles")

    lengths = common.arm_lengths()
    ax_hand.plot(*common.hand(r.x[:, :2], lengths).T, color="k", lw=0.8, alpha=0.35)
    for name, s in sims.items():
        color, ls = POLICIES[name]
        path = common.hand(s.x[0, :, :2], lengths)
        ax_hand.plot(*path.T, color=color, ls=ls)
        ax_hand.plot(*path[AT + 1], "o", color=color, ms=3)
    goal = common.hand(np.asarray(p.target, dtype=float)[:2], lengths)
    ax_hand.plot(*goal, "*", ms=14, color="gold", mec="k", mew=0.8)
    ax_hand.plot(*common.hand(np.asarray(p.x0, dtype=float)[:2], lengths), "ks", ms=4)
    ax_hand.set_aspect("equal", adjustable="datalim")
    handles, labels = ax_theta.get_legend_handles_labels()
    ax_hand.legend(handles, labels, loc="lower left", title="closed-loop cost", fontsize=7.5)
    ax_hand.set_xlabel("hand x (m)")
    ax_hand.set_ylabel("hand y (m)")
    ax_hand.set_title("B. Hand path (dots: just after the push; star: target)")

    mpc = sims["MPC, 1 iteration per step"]
    for i, (name, color) in enumerate(zip(common.MUSCLES, common.MUSCLE_COLORS)):
        ax_u.plot(t[:-1], mpc.u[0, :, i], color=color, label=name)
        ax_u.plot(t[:-1], r.u[:, i], color=color, lw=0.8, ls="--", alpha=0.6)
    ax_u.axvline(t_push, color="0.3", lw=0.8, ls="-.")
    ax_u.set_xlabel("time (s)")
    ax_u.set_ylabel("neural input u (bounds [0, 1])")
    ax_u.set_title("C. Muscle inputs: MPC (solid) against the unpushed optimum (dashed)")
    ax_u.legend(loc="center right", ncols=2, fontsize=7)

    # the slowest 1 % (the machine's hiccups) beyond the last bin, counted there
    top = max(np.percentile(v, 99) for v in res["step_times"].values())
    bins = np.linspace(0, top, 40)
    for iters, color in ((1, "#1f77b4"), (3, "#9467bd")):
        v = res["step_times"][iters]
        med = float(np.median(v))
        ax_time.hist(
            np.minimum(v, top),
            bins=bins,
            color=color,
            alpha=0.55,
            label=(
                f"{iters} iteration{'s' if iters > 1 else ''} per step: median {med:.3f} ms, "
                f"max {v.max():.2f} ms"
            ),
        )
        ax_time.axvline(med, color=color, lw=1.2)
    ax_time.set_xlabel("wall-clock time per MPC step (ms; the last bin holds the slowest 1 %)")
    ax_time.set_ylabel("steps")
    ax_time.set_title(
        f"D. Time per step ({len(res['step_times'][1])} steps of {repeats} closed loops; "
        "first step left out)"
    )
    ax_time.legend(loc="upper right")
    fig.suptitle(
        "Muscle arm reach, pushed mid-movement: re-planning from every measured state (ilqr.MPC)",
        fontsize=11,
    )
    return common.save(fig, out, "fig_mpc_push.png")


def main(argv: list[str] | None = None) -> list[Path]:
    parser = common.parser(__doc__.split("\n\n")[0])
    parser.add_argument("--kick", type=float, default=KICK, help=f"rad/s (default {KICK})")
    parser.add_argument(
        "--repeats", type=int, default=None, help=f"closed loops timed (default {REPEATS})"
    )
    args = parser.parse_args(argv)
    repeats = args.repeats or (2 if args.quick else REPEATS)
    with plt.rc_context(common.STYLE):
        return [fig_mpc(args.out, args.kick, repeats)]


if __name__ == "__main__":
    main(sys.argv[1:])
