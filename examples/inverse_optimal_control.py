"""Inverse optimal control on the torque arm (issue 31): recover the effort
weight, the terminal velocity weight and the forearm's mass from a noisy
recorded reach, by L-BFGS-B on the gradients of ``ilqr.vjp``.

The reach of ``ilqr.problems.torque_arm_reach()`` is simulated with known
weights (terminal position weights 1 and 1 — they fix the cost's scale, to
which the optimum is invariant — terminal velocity weights 0.1 on both joints,
effort weight 0.1 on each torque) and the forearm's mass of 1.0 kg; the joint
angles are recorded with Gaussian noise of 0.01 rad. The fit minimises the
squared error between the optimal reach's angles and the recorded ones over
the logs of the effort and velocity weights and the mass. Each evaluation is
one warm-started solve and one VJP.

(The default reach's effort weight, 1e-4, leaves the weights unidentifiable
from the angles: a factor of 3 on any of them moves the optimal angles by at
most 5e-4 rad, a twentieth of the noise; at 0.1 the reach undershoots and its
shape depends on the weights.)

    python examples/inverse_optimal_control.py
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.optimize

import ilqr

TRUE = {"effort": 0.1, "velocity": 0.1, "mass_2": 1.0}
NOISE = 0.01  # rad


def problem_at(theta: np.ndarray) -> ilqr.Problem:
    """The reach of the parameters ``theta``: the logs of the two weights, the mass."""
    effort, velocity = np.exp(theta[:2])
    problem = ilqr.problems.torque_arm_reach()
    cost = problem.objective
    problem.objective = ilqr.QuadraticCost(
        Q=cost.Q,
        R=effort * np.eye(2),
        Qf=np.diag([1.0, 1.0, velocity, velocity]),
        x_target=cost.x_target,
    )
    params = problem.dynamics.params
    params["mass"] = [params["mass"][0], float(theta[2])]
    problem.dynamics = ilqr.models.TorqueArm(**params)
    return problem


def main() -> None:
    truth = np.array([np.log(TRUE["effort"]), np.log(TRUE["velocity"]), TRUE["mass_2"]])
    recorded = ilqr.solve(problem_at(truth)).x[:, :2]
    recorded = recorded + np.random.default_rng(0).normal(0.0, NOISE, recorded.shape)
    stats: dict[str, Any] = {"solves": 0, "warm": None}

    def loss(theta: np.ndarray) -> tuple[float, np.ndarray]:
        problem = problem_at(theta)
        result = ilqr.solve(problem, u_init=stats["warm"])
        stats["solves"] += 1
        if not result.success:  # a trial point far off: try again from rest
            result = ilqr.solve(problem)
            stats["solves"] += 1
        stats["warm"] = result.u
        residual = result.x[:, :2] - recorded
        x_bar = np.zeros_like(result.x)
        x_bar[:, :2] = residual
        g = ilqr.vjp(problem, result, x_bar=x_bar)
        qf, r = g["cost.Qf"], g["cost.R"]
        effort, velocity = np.exp(theta[:2])
        grad = np.array(
            [
                np.trace(r) * effort,  # R = effort I
                (qf[2, 2] + qf[3, 3]) * velocity,
                g["dynamics.mass"][1],
            ]
        )
        return 0.5 * float(np.sum(residual**2)), grad

    start = np.array([np.log(0.03), np.log(0.5), 1.3])
    t0 = time.perf_counter()
    fit = scipy.optimize.minimize(
        loss,
        start,
        jac=True,
        method="L-BFGS-B",
        bounds=[(-10, 3), (-10, 3), (0.3, 3.0)],
        options={"ftol": 1e-14, "gtol": 1e-10},
    )
    seconds = time.perf_counter() - t0
    found = [*np.exp(fit.x[:2]), fit.x[2]]
    solves = stats["solves"]
    print(f"L-BFGS-B: {fit.message}; {fit.nit} iterations, {solves} solves, {seconds:.2f} s")
    print(f"{'':12s} {'true':>10s} {'start':>10s} {'fitted':>10s} {'error':>8s}")
    starts = [*np.exp(start[:2]), start[2]]
    for (name, true), s, f in zip(TRUE.items(), starts, found):
        print(f"{name:12s} {true:10.4g} {s:10.4g} {f:10.4g} {100 * (f / true - 1):7.2f} %")
    rms = np.sqrt(2 * fit.fun / recorded.size)
    print(f"rms angle error of the fit {rms:.4f} rad (noise {NOISE})")


if __name__ == "__main__":
    main()
