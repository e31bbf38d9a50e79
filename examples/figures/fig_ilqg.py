"""Feedback under motor noise: where the muscle arm's hand ends up at the final
time T under open-loop ILQR controls, under ILQR's feedback gains, under iLQG's
(issue 14) and under the sampled iLQG's (issue 33).

``fig_ilqg_endpoints.png``: for signal-dependent motor noise
``u' = u (1 + σ ξ)`` on all six neural inputs (``ilqr.noise.signal_dependent``),
at σ = 0.03 (left) and σ = 0.2 (right), the hand position at T relative to the
target (mm) of 200 seeded trials of each policy, all three on the same noise
draws (``ilqr.simulate(..., seed=0)``): open loop (ILQR's controls,
``open_loop=True``), ILQR's controls with its gains K, and iLQG's controls with
its gains (``method="ilqg"``, which plans for the noise), and the sampled
iLQG's (``noise_samples=100``, started from iLQG's controls: its objective is
the mean cost of 100 simulated trials). The legend gives each
policy's mean cost ± its standard error and the RMS distance (± SE) of the hand
to the target; the lower panels zoom on the three feedback policies, titled with
the iLQG − ILQR and sampled iLQG − ILQR cost differences on the paired draws
(± their paired standard errors), the share of the feedback correction ``K δx``
that the control bounds [0, 1] cut off (‖commanded law − clamped‖ / ‖K δx‖ over
all trials and steps: a clamp the linearised models ignore) and the expected
costs the two iLQGs report.

The script prints the same numbers as a table; ``--trials T`` (default 200;
``--quick``: 20) and ``--sigmas S1 S2 ...`` (one column of panels each) change
the setting, e.g. ``--trials 2000 --sigmas 0.01 0.02 0.03 0.05 0.1 0.2`` for
BENCHMARKS.md's table. About 1.5 s at the default setting.

``python examples/figures/fig_ilqg.py [--out DIR] [--quick] [--trials T] [--sigmas S ...]``
"""

from __future__ import annotations

import sys
from pathlib import Path

import common
import matplotlib.pyplot as plt
import numpy as np

import ilqr

SIGMAS = (0.03, 0.2)
TRIALS = 200
SEED = 0
#: policy name -> (colour, marker)
POLICIES = {
    "open loop": ("0.55", "x"),
    "ILQR gains": ("#1f77b4", "o"),
    "iLQG gains": ("#d62728", "^"),
    "sampled iLQG gains": ("#2ca02c", "s"),
}
#: the sampled iLQG's trials (``noise_samples``)
SAMPLES = 100


def solved(p: ilqr.Problem, method: str) -> ilqr.OptimizeResult:
    """``ilqr.solve(p, method=method)``, warning on stderr if not converged."""
    r = ilqr.solve(p, method=method)
    if not r.success:
        print(f"warning: {method} at noise {p.noise} ended {r.status}", file=sys.stderr)
    return r


def run(sigma: float, trials: int) -> dict:
    """Solve ILQR and iLQG at motor noise ``sigma`` and simulate the three
    policies on the same draws: their hand offsets at T (mm), costs and
    statistics."""
    p = ilqr.problems.muscle_arm_reach()
    p.noise = ilqr.noise.signal_dependent([sigma] * 6, state_dim=len(p.x0))
    r_ilqr = solved(p, "ilqr")
    r_ilqg = solved(p, "ilqg")
    # never "converged" (its stopping tests are the linearised model's)
    r_sampled = ilqr.solve(p, r_ilqg.u, method="ilqg", noise_samples=SAMPLES)
    results = {
        "open loop": r_ilqr,
        "ILQR gains": r_ilqr,
        "iLQG gains": r_ilqg,
        "sampled iLQG gains": r_sampled,
    }
    sims = {
        "open loop": ilqr.simulate(p, r_ilqr, trials=trials, seed=SEED, open_loop=True),
        "ILQR gains": ilqr.simulate(p, r_ilqr, trials=trials, seed=SEED),
        "iLQG gains": ilqr.simulate(p, r_ilqg, trials=trials, seed=SEED),
        "sampled iLQG gains": ilqr.simulate(p, r_sampled, trials=trials, seed=SEED),
    }
    lengths = common.arm_lengths()
    target = common.hand(np.asarray(p.target, dtype=float)[:2], lengths)
    lo, hi = (np.asarray(b, dtype=float) for b in p.bounds)
    out: dict = {
        "sigma": sigma,
        "ilqr": r_ilqr,
        "ilqg": r_ilqg,
        "sampled": r_sampled,
        "policies": {},
    }
    for name, s in sims.items():
        r = results[name]
        # the share of the feedback correction K (x - x_plan) that the bounds
        # cut off the commanded control (its norm over all trials and steps)
        feedback = np.einsum("kmn,tkn->tkm", r.K, s.x[:, :-1] - r.x[None, :-1])
        law = r.u[None] + feedback
        cut = law - np.clip(law, lo, hi)
        fb_norm = float(np.linalg.norm(feedback))
        clamped = float(np.linalg.norm(cut)) / fb_norm if name != "open loop" else 0.0
        offset = (common.hand(s.x[:, -1, :2], lengths) - target) * 1e3  # mm
        d2 = np.sum(offset**2, axis=1)
        rms = float(np.sqrt(d2.mean()))
        # standard error of the RMS distance (delta method on the mean of d²)
        rms_se = float(d2.std(ddof=1) / np.sqrt(len(d2)) / (2 * rms)) if rms > 0 else 0.0
        out["policies"][name] = {
            "offset": offset,
            "cost": s.cost,
            "mean": s.mean_cost,
            "sem": s.cost_sem,
            "rms": rms,
            "rms_se": rms_se,
            "clamped": clamped,
        }
    for key, name in (("diff", "iLQG gains"), ("diff_sampled", "sampled iLQG gains")):
        diff = sims[name].cost - sims["ILQR gains"].cost
        out[key] = float(diff.mean())
        out[key + "_se"] = float(diff.std(ddof=1) / np.sqrt(len(diff)))
    return out


def table(runs: list[dict], trials: int) -> None:
    """Print the numbers of each run (BENCHMARKS.md's table)."""
    print(f"muscle arm, signal-dependent motor noise, {trials} trials, seed {SEED}")
    for run_ in runs:
        r_ilqr, r_ilqg = run_["ilqr"], run_["ilqg"]
        print(
            f"sigma = {run_['sigma']}: ILQR {r_ilqr.nit} it (cost {r_ilqr.cost:.4e}), "
            f"iLQG {r_ilqg.nit} it ({r_ilqg.status}, cost {r_ilqg.cost:.4e}, "
            f"expected {r_ilqg.expected_cost:.4e})"
        )
        for name, s in run_["policies"].items():
            print(
                f"  {name:<11} cost {s['mean']:.4e} ± {s['sem']:.1e}   "
                f"RMS hand-target {s['rms']:.4g} ± {s['rms_se']:.2g} mm   "
                f"feedback cut by the bounds {100 * s['clamped']:.1f}%"
            )
        r_s = run_["sampled"]
        print(
            f"  sampled iLQG: {r_s.nit} it ({r_s.status}), expected {r_s.expected_cost:.4e}"
            f" ± {r_s.expected_cost_std_error:.1e}"
        )
        for key, label in (("diff", "iLQG"), ("diff_sampled", "sampled iLQG")):
            d, se = run_[key], run_[key + "_se"]
            z = d / se if se > 0 else float("nan")
            print(f"  {label} - ILQR (paired): {d:.3e} ± {se:.1e} ({z:+.1f} SE)")


def pm(mean: float, sem: float, scale: float = 1.0) -> str:
    """``mean ± sem`` (both divided by ``scale``), the error to two significant
    figures and the mean to the same decimals."""
    mean, sem = mean / scale, sem / scale
    decimals = max(0, 1 - int(np.floor(np.log10(sem)))) if sem > 0 else 3
    return f"{mean:.{decimals}f} ± {sem:.{decimals}f}"


def scatter(ax: plt.Axes, run_: dict, names: tuple[str, ...], legend: bool) -> None:
    """The hand offsets at T of the policies ``names``, the target at 0."""
    for name in names:
        s = run_["policies"][name]
        color, marker = POLICIES[name]
        label = (
            f"{name}: cost ({pm(s['mean'], s['sem'], 1e-6)})·10⁻⁶,\n"
            f"    RMS hand–target {pm(s['rms'], s['rms_se'])} mm"
        )
        ax.scatter(
            s["offset"][:, 0],
            s["offset"][:, 1],
            s=16 if marker == "x" else 12,
            marker=marker,
            color=color,
            alpha=0.55,
            lw=0.8 if marker == "x" else 0,
            label=label,
            zorder=2,
        )
    ax.plot(0, 0, "*", ms=15, color="gold", mec="k", mew=0.8, label="target", zorder=1.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("hand x − target x (mm)")
    ax.set_ylabel("hand y − target y (mm)")
    if legend:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.17), ncols=1)


def fig_ilqg(out: Path, trials: int, sigmas: tuple[float, ...]) -> Path:
    runs = [run(sigma, trials) for sigma in sigmas]
    table(runs, trials)
    fig, axes = plt.subplots(
        2, len(runs), figsize=(5.0 * len(runs), 10.0), layout="constrained", squeeze=False
    )
    for col, run_ in enumerate(runs):
        top, bottom = axes[0, col], axes[1, col]
        scatter(top, run_, tuple(POLICIES), legend=True)
        top.set_title(f"σ = {run_['sigma']}: all four policies")
        feedback = ("ILQR gains", "iLQG gains", "sampled iLQG gains")
        fb = max(run_["policies"][n]["rms"] for n in feedback)
        top.annotate(
            f"feedback: RMS ≤ {fb:.2g} mm\n(zoomed below)",
            (0, 0),
            xytext=(12, -30),
            textcoords="offset points",
            fontsize=7.5,
            arrowprops={"arrowstyle": "-", "color": "0.3", "lw": 0.8},
        )
        scatter(bottom, run_, feedback, legend=False)
        r_ilqg, r_s = run_["ilqg"], run_["sampled"]
        bottom.set_title(
            f"σ = {run_['sigma']}, zoomed: the three feedback policies\n"
            f"iLQG − ILQR cost (paired): {run_['diff']:+.2e} ± {run_['diff_se']:.1e}"
            f" ({run_['diff'] / run_['diff_se']:+.1f} SE)\n"
            f"sampled iLQG − ILQR: {run_['diff_sampled']:+.2e} ± "
            f"{run_['diff_sampled_se']:.1e}"
            f" ({run_['diff_sampled'] / run_['diff_sampled_se']:+.1f} SE)\n"
            f"feedback K δx cut off by the bounds: ILQR "
            f"{100 * run_['policies']['ILQR gains']['clamped']:.0f}%, iLQG "
            f"{100 * run_['policies']['iLQG gains']['clamped']:.0f}%\n"
            f"iLQG expects {r_ilqg.expected_cost * 1e6:.4g}·10⁻⁶ "
            f"({r_ilqg.nit} iterations; ILQR {run_['ilqr'].nit})\nsampled iLQG expects "
            f"({pm(r_s.expected_cost, r_s.expected_cost_std_error, 1e-6)})·10⁻⁶"
        )
    fig.suptitle(
        "Muscle arm under motor noise u′ = u(1 + σξ): the hand at the final time, "
        f"{trials} trials per policy on the same noise draws",
        fontsize=11,
    )
    return common.save(fig, out, "fig_ilqg_endpoints.png")


def main(argv: list[str] | None = None) -> list[Path]:
    parser = common.parser(__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=None, help=f"trials (default {TRIALS})")
    parser.add_argument(
        "--sigmas",
        type=float,
        nargs="+",
        default=SIGMAS,
        help=f"the noise levels, one panel column each (default {' '.join(map(str, SIGMAS))})",
    )
    args = parser.parse_args(argv)
    trials = args.trials or (20 if args.quick else TRIALS)
    with plt.rc_context(common.STYLE):
        return [fig_ilqg(args.out, trials, tuple(args.sigmas))]


if __name__ == "__main__":
    main(sys.argv[1:])
