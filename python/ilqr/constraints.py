"""Constraints on states and controls, met by :func:`ilqr.solve` with an
augmented Lagrangian around its method (ALTRO's outer loop).

A problem takes a list of them, ``ilqr.Problem(..., constraints=[...])``:

- :class:`StateBounds` ``(lower, upper, knots="path")``: ``lower <= x <=
  upper`` (joint ranges, activations in [0, 1]), ±inf for an open side;
- :func:`terminal_state` ``(target, indices=None)``: the final state (or
  some of its components) equal to ``target``;
- :class:`LinearConstraint` ``(C, D=None, e=None, kind="ineq",
  knots="path")``: ``C x + D u + e <= 0`` (``kind="eq"``: ``= 0``);
- :class:`Constraint` ``(fn, dim, kind="ineq", stage="path",
  jacobian=None)``: a Python callable, ``fn(x, u)`` on the path or ``fn(x)``
  at the end (``stage="terminal"``), ``<= 0`` or ``= 0``.
- :func:`hand` ``(model, at=None, half_plane=None, outside=None,
  inside=None, knots=None)`` (a :class:`HandConstraint`): the hand of an arm
  or a model-file chain at a point ``at=(x, y)`` (an equality, at the end by
  default), in the half-plane ``half_plane=((nx, ny), b)`` (``n . p <= b``),
  outside a circle ``outside=((cx, cy), r)`` (an obstacle) or inside one
  ``inside=((cx, cy), r)`` (on the whole path by default), exact Jacobians;
  violations are distances in m.

``knots`` is ``"path"`` (every knot 0 … N − 1), ``"terminal"`` (the final
state) or a pair ``(start, end)`` of knots ``start <= k < end``.

::

    import numpy as np, ilqr
    from ilqr.constraints import StateBounds, terminal_state

    problem = ilqr.problems.pendulum_swing_up()         # from hanging (pi) to upright (0)
    problem.constraints = [
        terminal_state([0.0, 0.0]),                      # upright and at rest, exactly
        StateBounds([-np.inf, -3.5], [np.inf, 3.5]),     # |theta'| <= 3.5 rad/s (free: 4.6)
    ]
    res = ilqr.solve(problem)
    res.constraint_violation, res.outer_iterations, res.multipliers

The solve's result reports the largest violation (``constraint_violation``,
absolute, in the constraints' units), the multipliers (one array per
constraint: (N, p) on the path, (p,) at the end), the penalty weights and
the number of outer iterations (``nit`` counts the inner iterations of all of
them); ``success`` is True only when the inner solve converged and every
constraint holds to ``constraint_tol``; otherwise the status says why
(``"infeasible"`` when the violation stays above it). The outer loop's
options are keywords of :func:`ilqr.solve`: ``constraint_tol`` (default
1e-8), ``penalty_init`` (1), ``penalty_factor`` (10), ``penalty_max``
(1e10), ``max_outer`` (30).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._ilqr import Constraint, HandConstraint, LinearConstraint, StateBounds

__all__ = [
    "Constraint",
    "HandConstraint",
    "LinearConstraint",
    "StateBounds",
    "hand",
    "terminal_state",
]


def terminal_state(target: Any, indices: Any = None) -> LinearConstraint:
    """The final state's components ``indices`` (all if None) equal to
    ``target`` (an array of n values): a terminal ``LinearConstraint``.

    >>> import ilqr.constraints
    >>> ilqr.constraints.terminal_state([1.0, 0.0]).dim
    2
    """
    target = np.asarray(target, dtype=float)
    if target.ndim != 1:
        raise ValueError(f"target: expected a vector (n,), got shape {target.shape}")
    n = target.shape[0]
    rows = np.arange(n) if indices is None else np.asarray(indices)
    if rows.ndim != 1 or not np.issubdtype(rows.dtype, np.integer):
        raise TypeError("indices: expected a sequence of state indices")
    if np.any(rows < 0) or np.any(rows >= n):
        raise ValueError(f"indices: each must be in 0 .. {n - 1}, got {rows.tolist()}")
    c = np.eye(n)[rows]
    return LinearConstraint(c, None, -target[rows], kind="eq", knots="terminal")


def hand(model: Any, **region: Any) -> HandConstraint:
    """The hand of ``model`` (an arm of :mod:`ilqr.models` — ``MuscleArm``,
    ``TorqueArm`` —, a model-file chain, or a problem whose dynamics is one) in
    one region: ``at=(x, y)``, ``half_plane=((nx, ny), b)``, ``outside=((cx,
    cy), r)`` or ``inside=((cx, cy), r)``, with ``knots`` (``"terminal"`` for
    ``at``, ``"path"`` for the regions by default): a :class:`HandConstraint`
    of the model's segment lengths and state dimension.

    >>> import ilqr
    >>> from ilqr.constraints import hand
    >>> problem = ilqr.problems.torque_arm_reach()
    >>> problem.constraints = [hand(problem, at=(-0.1, 0.45))]  # the hand on a point
    >>> res = ilqr.solve(problem)
    >>> res.success, bool(res.constraint_violation <= 1e-8)
    (True, True)
    """
    dynamics = getattr(model, "dynamics", model)
    lengths = getattr(dynamics, "lengths", None)
    if lengths is None:
        params = getattr(dynamics, "params", None)
        if not isinstance(params, dict) or "length" not in params:
            raise TypeError(
                "model: expected an arm of ilqr.models (MuscleArm, TorqueArm), a model-file "
                f"chain or a problem of one, got {type(dynamics).__name__}"
            )
        lengths = params["length"]
    return HandConstraint(np.asarray(lengths, dtype=float), dynamics.state_dim, **region)


def _hand_constraint(lengths: Any, state_dim: int, region: dict[str, Any]) -> HandConstraint:
    """Unpickles a :class:`HandConstraint` (its region and knots as keywords)."""
    return HandConstraint(lengths, state_dim, **region)
