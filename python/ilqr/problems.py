"""The paper's three problems with every setting of ``docs/models.md``, as the Rust
builders (``PendulumSwingUp``, ``TorqueArmReach``, ``MuscleArmReach``) make them,
and reaches of models from data files (:func:`chain_reach`, the Rust ``ChainReach``).

Each paper helper returns an :class:`ilqr.Problem`; keyword arguments replace any of
its settings (``dynamics``, ``x0``, ``horizon``, ``dt``, ``integrator``,
``bounds``, ``initial_control``, ``noise``, ``target``, ``Q``, ``R``, ``Qf``), and the
attributes can be changed afterwards too. ``target`` is the full target state
(only the entries weighted by ``Qf``/``Q`` matter).
"""

from __future__ import annotations

from typing import Any

from numpy.typing import ArrayLike

from . import _ilqr
from ._problem import SETTINGS, Problem

__all__ = ["chain_reach", "muscle_arm_reach", "pendulum_swing_up", "torque_arm_reach"]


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


#: What a builder's keywords may change: the problem's settings but its
#: objective, and the parts of its quadratic objective.
_SETTINGS = tuple(s for s in SETTINGS if s != "objective") + ("target", "Q", "R", "Qf")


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


_REACH_SETTINGS = (
    "dt",
    "horizon",
    "r",
    "hand_weight",
    "terminal_velocity_weight",
    "integrator",
    "initial_control",
)


def chain_reach(
    model: _ilqr.ChainModel,
    theta0: ArrayLike,
    *,
    target: ArrayLike | None = None,
    hand: ArrayLike | None = None,
    **settings: Any,
) -> Problem:
    """A reach of a model from data (:func:`ilqr.models.from_file` /
    :func:`~ilqr.models.from_dict`), as the Rust ``biomech_models::reach::ChainReach``
    builds it: from rest at joint angles ``theta0`` (activations zero) to
    exactly one of

    - ``target``: joint angles (one per joint), the cost
      ``1/2 |th(T) - target|^2 + 1/2 w_v |th_dot(T)|^2 + sum_k dt 1/2 r |u_k|^2``
      (a :class:`ilqr.QuadraticCost`; for the paper's arm file with
      ``theta0 = (0.2, 0.5)``, ``target = (1, 1.5)`` it is
      :func:`muscle_arm_reach`);
    - ``hand``: a hand position (m, shoulder at the origin), the cost
      ``1/2 w_h |p(th(T)) - hand|^2 + 1/2 w_v |th_dot(T)|^2 + sum_k dt 1/2 r |u_k|^2``
      with ``p(th) = sum_q l_q (cos phi_q, sin phi_q)``, ``phi_q = th_1 + ... + th_q``,
      the end of the last segment (an :class:`ilqr.HandCost`).

    Settings (keywords; ``ChainReach::new``'s defaults): ``dt`` (0.01 s),
    ``horizon`` (50 steps), ``r`` (1e-4), ``hand_weight`` w_h (100 1/m^2, for a
    ``hand`` target), ``terminal_velocity_weight`` w_v (0), ``integrator``
    (``"euler"``), ``initial_control`` (the constant start of ``solve``: 0.1 for
    muscles, 0 for torques). Muscle controls are bounded in [0, 1], torques
    unbounded. Every value is checked in Rust: a wrong length, a non-finite
    number, ``horizon=0`` or a non-positive ``dt`` or ``r`` raise ValueError naming
    the argument; an unknown keyword, or neither or both of ``target`` and
    ``hand``, TypeError. The objective's ``dt`` is None: it follows the problem's.

    >>> import ilqr
    >>> elbow = ilqr.models.from_dict({
    ...     "segments": [{"mass": 1.0, "length": 0.33, "com": 0.16, "inertia": 0.045}],
    ...     "joint_range": [[0.0, 3.0]]})
    >>> p = ilqr.problems.chain_reach(elbow, [0.5], target=[1.5])
    >>> p.horizon, p.dt, p.bounds, p.objective.dt
    (50, 0.01, None, None)
    >>> res = ilqr.solve(p)
    >>> res.success, bool(abs(res.x[-1, 0] - 1.5) < 1e-3)
    (True, True)
    >>> hand = ilqr.problems.chain_reach(elbow, [0.5], hand=[0.0, 0.33], horizon=80)
    >>> hand.objective  # doctest: +NORMALIZE_WHITESPACE
    HandCost(lengths=[0.33], target=[0.0, 0.33], state_dim=2, hand_weight=100.0,
             terminal_velocity_weight=0.0, r=0.0001, dt=None)
    """
    for key in settings:
        if key not in _REACH_SETTINGS:
            raise TypeError(
                f"chain_reach() got an unexpected keyword argument {key!r}; "
                f"settings are {', '.join(_REACH_SETTINGS)}"
            )
    s = _ilqr.chain_reach(model, theta0, target=target, hand=hand, **settings)
    return Problem(
        s["dynamics"],
        s["objective"],
        s["x0"],
        s["horizon"],
        dt=s["dt"],
        integrator=s["integrator"],
        bounds=s["bounds"],
        initial_control=s["initial_control"],
    )
