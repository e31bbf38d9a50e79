"""Inverse optimal control (issue 31): recover cost weights and a model
parameter from noisy recorded reaches, by L-BFGS-B on the gradients of
``ilqr.vjp``.

Each case simulates a reach with known values, records its joint angles in
``trials`` repetitions, each with independent Gaussian noise of 0.01 rad, and
fits the values by minimising the squared error between the optimal reach's
angles and every recorded trial (their negative log-likelihood). Each
evaluation of the loss is one solve and one VJP (limited to the parameters
fitted, ``params=``). The optimum is invariant to the cost's scale, so one
weight is held at its true value in each case and the others are recovered
relative to it.

How well can any fit do? The example also prints the Cramér–Rao bound: the
standard deviation of an unbiased estimate of the values from that much noise,
``noise · sqrt(diag((JᵀJ)⁻¹))`` with ``J`` the derivative of the recorded angles
with respect to the (logs of the) values, one ``ilqr.jvp`` per value at the
truth. From one trial of the muscle arm's reach it is 1.8-2 % for the weights:
no fit can promise 2 % from a single noisy reach, and ten trials (a short
block of an experiment) bring it to 0.6 %.

- ``muscle`` (the default): the muscle arm (``ilqr.problems.muscle_arm_reach``)
  reaching from (0.2, 0.5) rad to (1.3, 1.0) rad in 0.5 s, 10 trials, with an
  effort weight of 3 on each muscle input, terminal velocity weights of 0.03,
  terminal position weights of 1 (the shoulder's held: the scale) and 1 (the
  elbow's, fitted), and a forearm mass of 1.0 kg. (With the paper's effort
  weight, 1e-4, the reach ends on its target whatever the weights, and they
  cannot be told apart.)
- ``torque``: the torque arm's reach to (1, 1.5), one trial, with an effort
  weight of 0.1, terminal velocity weights of 0.1 (position weights 1: the
  scale) and a forearm mass of 1.0 kg.
- ``chain``: the 3-segment arm of ``models/three_segment_arm.json`` (8
  muscles; ``ilqr.problems.chain_reach``) reaching its hand from rest at (0.2,
  0.5, 0) rad to (-0.1, 0.5) m, 10 trials, with the hand cost's effort weight
  of 30, terminal velocity weight of 1 (its hand weight, 100, the scale) and a
  forearm mass of 1.0 kg (the derivatives: the hand cost's exact, the model
  file's by differences).

``fit(case)`` returns what ``examples/figures/fig_ioc.py`` draws.

    python examples/inverse_optimal_control.py [--case muscle|torque|chain|all] [--seeds S]

``--seeds S`` repeats the fit for S noise draws and prints how many recover
every value to within 2 %.
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.optimize

import ilqr

NOISE = 0.01  # rad


@dataclass
class Case:
    """A fit: the values recovered (their names, true values, starts and
    bounds), the reach they make (``problem(values)``), the derivative of a
    loss with respect to the values from a VJP's gradients by parameter name
    (``grad(g, values)``), and the tangent of each value (``tangent(i,
    values)``, a change of the i-th value by itself, for ``ilqr.jvp``)."""

    title: str
    names: tuple[str, ...]
    truth: np.ndarray
    start: np.ndarray
    bounds: list[tuple[float, float]]
    problem: Callable[[np.ndarray], ilqr.Problem]
    grad: Callable[[dict[str, np.ndarray], np.ndarray], np.ndarray]
    tangent: Callable[[int, np.ndarray], dict[str, Any]]
    params: list[str]
    trials: int
    joints: int = 2


@dataclass
class Fit:
    """A fit's outcome: the recorded trials, the true and fitted angles, the
    values found and the fit's cost (L-BFGS-B iterations, solves, seconds)."""

    case: Case
    found: np.ndarray
    recorded: np.ndarray
    true_angles: np.ndarray
    fitted: np.ndarray
    iterations: int
    solves: int
    seconds: float
    message: str
    rms: float


def _with_forearm_mass(problem: ilqr.Problem, model: Any, mass: float) -> ilqr.Problem:
    params = problem.dynamics.params
    params["mass"] = [params["mass"][0], float(mass)]
    problem.dynamics = model(**params)
    return problem


def _muscle_problem(v: np.ndarray) -> ilqr.Problem:
    effort, velocity, elbow, mass = v
    p = ilqr.problems.muscle_arm_reach(
        R=effort * np.eye(6),
        Qf=np.diag([1.0, elbow, velocity, velocity] + [0.0] * 6),
        target=[1.3, 1.0] + [0.0] * 8,
    )
    return _with_forearm_mass(p, ilqr.models.MuscleArm, mass)


def _muscle_grad(g: dict[str, np.ndarray], v: np.ndarray) -> np.ndarray:
    qf = g["cost.Qf"]
    return np.array([np.trace(g["cost.R"]), qf[2, 2] + qf[3, 3], qf[1, 1], g["dynamics.mass"][1]])


def _muscle_tangent(i: int, v: np.ndarray) -> dict[str, Any]:
    qf = np.zeros((10, 10))
    if i == 1:
        qf[2, 2] = qf[3, 3] = v[1]
    if i == 2:
        qf[1, 1] = v[2]
    return [
        {"cost.R": v[0] * np.eye(6)},
        {"cost.Qf": qf},
        {"cost.Qf": qf},
        {"dynamics.mass": [0.0, v[3]]},
    ][i]


MUSCLE = Case(
    title="muscle arm, reach to (1.3, 1.0) rad, 10 trials",
    names=("effort weight", "velocity weight", "elbow position weight", "forearm mass (kg)"),
    truth=np.array([3.0, 0.03, 1.0, 1.0]),
    start=np.array([2.2, 0.045, 0.75, 1.15]),
    bounds=[(0.3, 30.0), (3e-3, 0.3), (0.1, 10.0), (0.5, 1.3)],
    problem=_muscle_problem,
    grad=_muscle_grad,
    tangent=_muscle_tangent,
    params=["cost.R", "cost.Qf", "dynamics.mass"],
    trials=10,
)


def _torque_problem(v: np.ndarray) -> ilqr.Problem:
    effort, velocity, mass = v
    p = ilqr.problems.torque_arm_reach(
        R=effort * np.eye(2), Qf=np.diag([1.0, 1.0, velocity, velocity])
    )
    return _with_forearm_mass(p, ilqr.models.TorqueArm, mass)


def _torque_grad(g: dict[str, np.ndarray], v: np.ndarray) -> np.ndarray:
    qf = g["cost.Qf"]
    return np.array([np.trace(g["cost.R"]), qf[2, 2] + qf[3, 3], g["dynamics.mass"][1]])


def _torque_tangent(i: int, v: np.ndarray) -> dict[str, Any]:
    return [
        {"cost.R": v[0] * np.eye(2)},
        {"cost.Qf": np.diag([0.0, 0.0, v[1], v[1]])},
        {"dynamics.mass": [0.0, v[2]]},
    ][i]


TORQUE = Case(
    title="torque arm, reach to (1, 1.5) rad, 1 trial",
    names=("effort weight", "velocity weight", "forearm mass (kg)"),
    truth=np.array([0.1, 0.1, 1.0]),
    start=np.array([0.03, 0.5, 1.3]),
    bounds=[(1e-3, 3.0), (1e-3, 3.0), (0.5, 1.3)],
    problem=_torque_problem,
    grad=_torque_grad,
    tangent=_torque_tangent,
    params=["cost.R", "cost.Qf", "dynamics.mass"],
    trials=1,
)

#: The 3-segment arm's model file, read once
CHAIN_FILE = Path(__file__).resolve().parents[1] / "models" / "three_segment_arm.json"
CHAIN_SPEC = json.loads(CHAIN_FILE.read_text())


def _chain_problem(v: np.ndarray) -> ilqr.Problem:
    effort, velocity, mass = v
    spec = copy.deepcopy(CHAIN_SPEC)
    spec["segments"][1]["mass"] = float(mass)
    return ilqr.problems.chain_reach(
        ilqr.models.from_dict(spec),
        [0.2, 0.5, 0.0],
        hand=[-0.1, 0.5],
        r=float(effort),
        terminal_velocity_weight=float(velocity),
    )


def _chain_grad(g: dict[str, np.ndarray], v: np.ndarray) -> np.ndarray:
    return np.array(
        [float(g["cost.r"]), float(g["cost.terminal_velocity_weight"]), g["dynamics.mass"][1]]
    )


def _chain_tangent(i: int, v: np.ndarray) -> dict[str, Any]:
    return [
        {"cost.r": v[0]},
        {"cost.terminal_velocity_weight": v[1]},
        {"dynamics.mass": [0.0, v[2], 0.0]},
    ][i]


CHAIN = Case(
    title="3-segment arm (8 muscles), hand to (-0.1, 0.5) m, 10 trials",
    names=("effort weight", "velocity weight", "forearm mass (kg)"),
    truth=np.array([30.0, 1.0, 1.0]),
    start=np.array([15.0, 1.6, 1.2]),
    bounds=[(3.0, 300.0), (0.1, 10.0), (0.6, 1.5)],
    problem=_chain_problem,
    grad=_chain_grad,
    tangent=_chain_tangent,
    params=["cost.r", "cost.terminal_velocity_weight", "dynamics.mass"],
    trials=10,
    joints=3,
)

CASES = {"muscle": MUSCLE, "torque": TORQUE, "chain": CHAIN}


def cramer_rao(case: Case, noise: float = NOISE) -> np.ndarray:
    """The Cramér–Rao bound of ``case``'s values, relative: the standard
    deviation of an unbiased estimate from ``case.trials`` trials with
    Gaussian noise ``noise`` on every recorded angle, over the value."""
    problem = case.problem(case.truth)
    result = ilqr.solve(problem)
    jac = np.column_stack(
        [
            ilqr.jvp(problem, result, case.tangent(i, case.truth))["x"][:, : case.joints].ravel()
            for i in range(len(case.truth))
        ]
    )
    information = case.trials * jac.T @ jac / noise**2
    return np.sqrt(np.diag(np.linalg.inv(information)))


def fit(case: Case, noise: float = NOISE, seed: int = 0) -> Fit:
    """Records ``case``'s reach at its true values in ``case.trials`` trials with
    ``noise`` (rad) and recovers the values from ``case.start`` (L-BFGS-B over
    their logs).

    Every solve starts from the problem's default initial controls, as the
    recording's did: it finds the same local minimum (the muscle arm's reach
    has others), and it ends as precisely; one that does not converge (ILQR
    ``stalled`` at a trial point of the 3-segment arm's fit) is repeated by
    DDP. (A solve warm-started from the last
    one stops as soon as its model's decrement says the cost is within 1e-12
    of the minimum, which leaves the angles 5e-5 rad from it here: enough to
    stall L-BFGS-B's line search short of the fit.)"""
    rng = np.random.default_rng(seed)
    true_angles = ilqr.solve(case.problem(case.truth)).x[:, : case.joints]
    recorded = true_angles + rng.normal(0.0, noise, (case.trials, *true_angles.shape))
    mean = recorded.mean(axis=0)
    spread = float(np.sum((recorded - mean) ** 2))
    stats = {"solves": 0}

    def solve(problem: ilqr.Problem) -> Any:
        result = ilqr.solve(problem)
        stats["solves"] += 1
        if not result.success:  # ILQR stalled: DDP's exact expansion, from the same start
            result = ilqr.solve(problem, method="ddp")
            stats["solves"] += 1
        if not result.success:
            raise RuntimeError(f"the reach did not converge: {result.status}")
        return result

    def loss(theta: np.ndarray) -> tuple[float, np.ndarray]:
        # the negative log-likelihood: the sum over the trials of
        # 1/2 |x - recorded|^2 / noise^2 = (trials/2 |x - mean|^2 + spread/2) / noise^2
        values = np.exp(theta)
        problem = case.problem(values)
        result = solve(problem)
        residual = result.x[:, : case.joints] - mean
        x_bar = np.zeros_like(result.x)
        x_bar[:, : case.joints] = case.trials * residual / noise**2
        g = ilqr.vjp(problem, result, x_bar=x_bar, params=case.params)
        total = 0.5 * (case.trials * float(np.sum(residual**2)) + spread) / noise**2
        return total, case.grad(g, values) * values  # d/d log v = v d/dv

    t0 = time.perf_counter()
    out = scipy.optimize.minimize(
        loss,
        np.log(case.start),
        jac=True,
        method="L-BFGS-B",
        bounds=[(np.log(lo), np.log(hi)) for lo, hi in case.bounds],
        options={"ftol": 1e-12, "gtol": 1e-9},
    )
    seconds = time.perf_counter() - t0
    found = np.exp(out.x)
    return Fit(
        case=case,
        found=found,
        recorded=recorded,
        true_angles=true_angles,
        fitted=ilqr.solve(case.problem(found)).x[:, : case.joints],
        iterations=int(out.nit),
        solves=stats["solves"],
        seconds=seconds,
        message=str(out.message),
        rms=float(noise * np.sqrt(2 * out.fun / recorded.size)),
    )


def report(f: Fit, bound: np.ndarray) -> None:
    """Prints the fit's values against the truth, the bound, and its cost."""
    c = f.case
    print(f"{c.title}: L-BFGS-B {f.iterations} iterations, {f.solves} solves, {f.seconds:.2f} s")
    print(f"  {'':24s} {'true':>9s} {'start':>9s} {'fitted':>9s} {'error':>8s} {'CR bound':>9s}")
    for name, true, s, v, b in zip(c.names, c.truth, c.start, f.found, bound):
        error = 100 * (v / true - 1)
        print(f"  {name:24s} {true:9.4g} {s:9.4g} {v:9.4g} {error:7.2f} % {100 * b:7.2f} %")
    print(f"  rms angle error of the fit {f.rms:.4f} rad (noise {NOISE}); {f.message}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=[*CASES, "all"], default="muscle")
    parser.add_argument("--seeds", type=int, default=1, help="noise draws to fit")
    args = parser.parse_args()
    for name in CASES if args.case == "all" else [args.case]:
        case = CASES[name]
        bound = cramer_rao(case)
        report(fit(case), bound)
        if args.seeds <= 1:
            continue
        fits, failed = [], []
        for seed in range(args.seeds):
            try:
                fits.append(fit(case, seed=seed))
            except (RuntimeError, ValueError) as e:  # a trial point's solve or VJP
                failed.append(f"seed {seed}: {e}")
        errors = np.array([np.abs(f.found / case.truth - 1) for f in fits])
        within = int(np.sum(np.all(errors <= 0.02, axis=1)))
        seconds = [f.seconds for f in fits]
        solves = [f.solves for f in fits]
        print(
            f"  {args.seeds} noise draws: {len(fits)} fits, every value within 2 % in {within}; "
            + "worst errors "
            + ", ".join(f"{100 * w:.2f} %" for w in errors.max(axis=0))
            + f"; {min(seconds):.2f}-{max(seconds):.2f} s per fit, "
            + f"{min(solves)}-{max(solves)} solves"
        )
        for line in failed:
            print(f"  failed: {line}")


if __name__ == "__main__":
    main()
