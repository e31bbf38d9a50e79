"""Musculoskeletal models from data files reaching (issue 16).

``fig_models_from_data.png``: the three model files of ``models/``, loaded with
``ilqr.models.from_file`` and solved with ``ilqr.problems.chain_reach``:

- (A) the 3-segment arm (``three_segment_arm.json``: upper arm, forearm and
  hand, 8 muscles) reaching the joint angles θ* = (1, 1.5, 0.3) rad from
  (0.2, 0.5, 0) in 0.5 s — the chain drawn every 5 steps, darker as time goes
  on — and (B) its eight muscle activations;
- (C) the paper's arm from ``paper_arm.json`` reaching with the hand to a point
  (a hand target leaves the posture free: the solve picks one), with
  ``mu_init = 1, first_step_ratio = 0`` (the musculoskeletal setting of
  BENCHMARKS.md: on the hand reach measured there 37 iterations where the
  defaults take 331);
- (D) the 1-joint elbow (``elbow.json``, De Groote et al.'s 2016 muscle curves)
  flexing from 0.5 to 1.5 rad: the angle and its antagonist pair's activations.

The script prints each solve's status, iterations and cost. About 1 s.

``python examples/figures/fig_models.py [--out DIR] [--quick]``
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import common
import matplotlib.pyplot as plt
import numpy as np

import ilqr

MODELS = Path(__file__).resolve().parents[2] / "models"
#: The paper arm's hand target (m): where θ = (0.6, 1.9) rad puts the hand.
HAND_ANGLES = (0.6, 1.9)


def segment_lengths(path: Path) -> list[float]:
    """The segment lengths (m) of a model file."""
    return [float(s["length"]) for s in json.loads(path.read_text())["segments"]]


def joints_xy(theta: np.ndarray, lengths: list[float]) -> np.ndarray:
    """The chain's joint positions (..., k + 1, 2), shoulder at the origin."""
    phi = np.cumsum(theta, axis=-1)
    steps = np.stack([np.cos(phi), np.sin(phi)], -1) * np.asarray(lengths)[:, None]
    zero = np.zeros(theta.shape[:-1] + (1, 2))
    return np.concatenate([zero, np.cumsum(steps, axis=-2)], axis=-2)


def report(name: str, r: ilqr.OptimizeResult) -> None:
    print(f"{name}: {r.status} in {r.nit} iterations, cost {r.cost:.6e}")


def draw_chain(ax: plt.Axes, theta: np.ndarray, lengths: list[float], every: int) -> None:
    """Stick figures of the chain at every ``every``-th knot, darker later."""
    frames = list(range(0, len(theta), every))
    if frames[-1] != len(theta) - 1:
        frames.append(len(theta) - 1)
    for i, k in enumerate(frames):
        xy = joints_xy(theta[k], lengths)
        shade = 0.85 - 0.75 * i / max(1, len(frames) - 1)
        ax.plot(xy[:, 0], xy[:, 1], "-o", color=str(shade), ms=2.5, lw=1.2)
    hand = joints_xy(theta, lengths)[:, -1]
    ax.plot(hand[:, 0], hand[:, 1], color="#1f77b4", lw=1.0, label="hand path")
    ax.plot(0, 0, "ks", ms=5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def fig_models(out: Path, quick: bool) -> Path:
    fig, axes = plt.subplots(2, 2, figsize=(10.0, 8.0), layout="constrained")
    (a, b), (c, d) = axes

    path = MODELS / "three_segment_arm.json"
    three = ilqr.models.from_file(path)
    p3 = ilqr.problems.chain_reach(three, [0.2, 0.5, 0.0], target=[1.0, 1.5, 0.3])
    r3 = ilqr.solve(p3, max_iter=10 if quick else 200)
    report("3-segment arm, angle target", r3)
    lengths = segment_lengths(path)
    draw_chain(a, r3.x[:, :3], lengths, every=5)
    goal = joints_xy(np.array([1.0, 1.5, 0.3]), lengths)
    a.plot(goal[:, 0], goal[:, 1], "--", color="#d62728", lw=1.0, label="target posture")
    a.legend(loc="lower left")
    a.set_title(f"(A) 3-segment arm to θ* = (1, 1.5, 0.3) rad: {r3.nit} iterations")

    t = common.times(p3)
    colors = plt.get_cmap("tab10").colors
    for i, name in enumerate(three.muscles):
        style = "-" if name.endswith("F") else "--"
        b.plot(t, r3.x[:, 6 + i], style, color=colors[i // 2], label=name)
    b.set_xlabel("time (s)")
    b.set_ylabel("activation")
    b.set_ylim(-0.02, 1.02)
    b.legend(ncol=4, loc="upper right")
    b.set_title("(B) its muscle activations (flexors solid, extensors dashed)")

    path = MODELS / "paper_arm.json"
    arm = ilqr.models.from_file(path)
    lengths = segment_lengths(path)
    target = joints_xy(np.array(HAND_ANGLES), lengths)[-1]
    ph = ilqr.problems.chain_reach(arm, [0.2, 0.5], hand=target)
    rh = ilqr.solve(ph, max_iter=10 if quick else 200, mu_init=1.0, first_step_ratio=0.0)
    report("paper arm, hand target", rh)
    draw_chain(c, rh.x[:, :2], lengths, every=5)
    c.plot(*target, "*", color="#d62728", ms=11, label="hand target")
    c.legend(loc="lower left")
    miss = np.linalg.norm(joints_xy(rh.x[-1, :2], lengths)[-1] - target)
    c.set_title(
        f"(C) the paper's arm, hand to a point: {rh.nit} iterations, miss {1e3 * miss:.2f} mm"
    )

    elbow = ilqr.models.from_file(MODELS / "elbow.json")
    pe = ilqr.problems.chain_reach(elbow, [0.5], target=[1.5])
    re = ilqr.solve(pe, max_iter=10 if quick else 200)
    report("elbow, angle target", re)
    te = common.times(pe)
    d.plot(te, re.x[:, 0], color="k", label="elbow angle θ")
    d.axhline(1.5, color="#d62728", ls="--", lw=1.0, label="target")
    d.set_xlabel("time (s)")
    d.set_ylabel("angle (rad)")
    act = d.twinx()
    act.plot(te, re.x[:, 2], color="#1f77b4", label="flexor activation")
    act.plot(te, re.x[:, 3], color="#6baed6", ls="--", label="extensor activation")
    act.set_ylabel("activation")
    act.grid(False)
    lines = d.get_lines() + act.get_lines()
    d.legend(lines, [line.get_label() for line in lines], loc="upper left")
    d.set_title(f"(D) elbow with De Groote's curves, 0.5 → 1.5 rad: {re.nit} iterations")

    fig.suptitle("Models from data files (models/*.json): reaches built by chain_reach")
    return common.save(fig, out, "fig_models_from_data.png")


def main(argv: list[str] | None = None) -> list[Path]:
    args = common.parser(__doc__.split("\n\n")[0]).parse_args(argv)
    with plt.rc_context(common.STYLE):
        return [fig_models(args.out, args.quick)]


if __name__ == "__main__":
    main(sys.argv[1:])
