"""The paper's three problems with every setting of ``docs/models.md``, as the Rust
builders (``PendulumSwingUp``, ``TorqueArmReach``, ``MuscleArmReach``) make them.

Each helper returns an :class:`ilqr.Problem`; keyword arguments replace any of
its settings (``dynamics``, ``x0``, ``horizon``, ``dt``, ``integrator``,
``bounds``, ``initial_control``, ``noise``, ``target``, ``Q``, ``R``, ``Qf``), and the
attributes can be changed afterwards too. ``target`` is the full target state
(only the entries weighted by ``Qf``/``Q`` matter).
"""

from __future__ import annotations

from typing import Any

from . import _ilqr
from ._problem import Problem

__all__ = ["muscle_arm_reach", "pendulum_swing_up", "torque_arm_reach"]


def _make(name: str, changes: dict[str, Any]) -> Problem:
    s = _ilqr.paper_problem(name)
    cost = _ilqr.QuadraticCost(s["Q"], s["R"], s["Qf"], s["x_target"])
    p = Problem(
        s["dynamics"],
        cost,
        s["x0"],
        s["horizon"],
        dt=s["dt"],
        integrator=s["integrator"],
        bounds=s["bounds"],
        initial_control=s["initial_control"],
    )
    for key, value in changes.items():
        if key not in _SETTINGS:
            raise TypeError(
                f"{name}() got an unexpected keyword argument {key!r}; "
                f"settings are {', '.join(_SETTINGS)}"
            )
        setattr(p, key, value)
    return p


_SETTINGS = (
    "dynamics",
    "x0",
    "horizon",
    "dt",
    "integrator",
    "bounds",
    "initial_control",
    "noise",
    "target",
    "Q",
    "R",
    "Qf",
)


def pendulum_swing_up(**changes: Any) -> Problem:
    """Swing the pendulum up (section 3.3, eq. 35): x0 = (pi, 0), target (0, 0),
    Qf = I, R = 1e-5, dt = 0.01 (explicit Euler), N = 200, unbounded, u_init = 0."""
    return _make("pendulum_swing_up", changes)


def torque_arm_reach(**changes: Any) -> Problem:
    """Reach with the torque arm (section 3.1, eq. 29): from rest at (0.2, 0.5) to
    th* = (1, 1.5), R = 1e-4 I, dt = 0.01 (explicit Euler), N = 50, unbounded."""
    return _make("torque_arm_reach", changes)


def muscle_arm_reach(**changes: Any) -> Problem:
    """Reach with the muscle arm (section 3.2, eq. 32): from rest with zero
    activation at (0.2, 0.5) to th* = (1, 1.5), R = 1e-4 I, controls in [0, 1]^6,
    dt = 0.01 (explicit Euler), N = 50, initial control 0.1 (Fig. 3)."""
    return _make("muscle_arm_reach", changes)
