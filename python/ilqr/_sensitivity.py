"""``ilqr.vjp`` and ``ilqr.jvp``: derivatives of the optimal movement."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from . import _ilqr
from ._problem import Problem


def vjp(
    problem: Problem,
    result: Any,
    x_bar: Any = None,
    u_bar: Any = None,
    cost_bar: float | None = None,
    params: Sequence[str] | None = None,
) -> dict[str, np.ndarray]:
    """The gradient of ``sum(x_bar * result.x) + sum(u_bar * result.u) + cost_bar *
    result.cost`` with respect to the problem's parameters, at ``result`` (the
    converged result of ``ilqr.solve(problem)``).

    ``x_bar`` (N + 1, n) and ``u_bar`` (N, m) are the gradients of a loss with
    respect to the optimal states and controls, ``cost_bar`` with respect to the
    optimal cost (None: zero). By the implicit function theorem, one LQ solve of
    the problem's second-order expansion at the solution (the adjoint).

    Returns a dict of gradients by parameter name, each of its parameter's shape:
    ``"x0"``; for a :class:`QuadraticCost` ``"cost.Q"``, ``"cost.R"``,
    ``"cost.Qf"`` (full matrices, symmetric: the gradient with respect to
    symmetric changes) and ``"cost.x_target"`` (or ``"cost.x_ref"``,
    ``"cost.u_ref"`` with a tracking reference); for a :class:`HandCost`
    ``"cost.target"``, ``"cost.hand_weight"``, ``"cost.terminal_velocity_weight"``,
    ``"cost.r"`` and ``"cost.lengths"`` (exact; the cost's own copy of the
    segment lengths: a segment's physical length moves the model's too, its total
    derivative is ``"dynamics.length"`` plus ``"cost.lengths"``); for
    :class:`LinearDynamics` ``"dynamics.A"``, ``"dynamics.B"``, ``"dynamics.c"``;
    for a pendulum, a torque arm or a muscle arm of :mod:`ilqr.models` its
    parameters (``"dynamics.mass"``, ``"dynamics.moment_arms"``, ...); for a chain
    model from a model file (:func:`ilqr.models.from_file`, ``from_dict``) its
    physical parameters named as the file names them: ``"dynamics.mass"``,
    ``"dynamics.length"``, ``"dynamics.com"``, ``"dynamics.inertia"`` (one per
    segment), ``"dynamics.viscosity"`` and, with muscles,
    ``"dynamics.joint_range"``, ``"dynamics.max_force"`` (as the model holds it:
    ``pcsa`` times ``specific_tension`` for a muscle given by its ``pcsa``),
    ``"dynamics.length_at_min"``, ``"dynamics.length_at_max"``,
    ``"dynamics.moment_arms"`` (muscles x joints x (a, b, c)),
    ``"dynamics.t_act"``, ``"dynamics.t_deact"``, ``"dynamics.tension.af"``, ...
    (or ``"dynamics.max_velocity"`` for De Groote's curves); for
    :class:`DiscreteDynamics` or :class:`ContinuousDynamics` (and ``ilqr.jax``'s)
    given ``params``, ``"dynamics.params"``, the vector passed to
    ``f(x, u, params)``; the models' and the callables' parameters by central
    differences of the dynamics rebuilt with perturbed values (exactly for
    ``ilqr.jax``'s dynamics, or callables given ``param_derivatives``). Cost callables and
    compiled models have no parameters here. ``params`` (a list of those names) limits the
    result to them: a model's parameters by differences then cost only those
    named (a fit of one mass need not difference the hundred entries of the
    muscle arm's tables); a name the problem lacks is a ``ValueError`` listing
    its parameters. :func:`parameters` lists the names.

    The derivatives are those of a strict local minimum whose controls on a bound
    stay there: a result whose status is not converged is a ``ValueError``, as is
    one whose second-order expansion is not positive definite in the free
    controls.

    >>> import numpy as np, ilqr
    >>> problem = ilqr.Problem(ilqr.LinearDynamics([[1.0]], [[1.0]]),
    ...     ilqr.QuadraticCost(Q=[0.0], R=[1.0], Qf=[1.0], x_target=[0.0], dt=1.0),
    ...     x0=[3.0], horizon=2)
    >>> result = ilqr.solve(problem)
    >>> grads = ilqr.vjp(problem, result, cost_bar=1.0)  # J* = x0² / 6: dJ*/dx0 = 1
    >>> bool(np.isclose(grads["x0"][0], 1.0))
    True
    """
    return _ilqr.vjp(
        problem,
        result["x"],
        result["u"],
        str(result["status"]),
        x_bar,
        u_bar,
        0.0 if cost_bar is None else float(cost_bar),
        None if params is None else [str(p) for p in params],
    )


def parameters(problem: Problem) -> dict[str, tuple[int, ...]]:
    """The names of ``problem``'s parameters (those :func:`vjp` and :func:`jvp`
    know) and their shapes.

    >>> import ilqr
    >>> problem = ilqr.problems.torque_arm_reach()
    >>> shapes = ilqr.parameters(problem)
    >>> shapes["x0"], shapes["cost.R"], shapes["dynamics.mass"]
    ((4,), (2, 2), (2,))
    """
    return {name: tuple(shape) for name, shape in _ilqr.parameter_shapes(problem)}


def jvp(problem: Problem, result: Any, tangents: dict[str, Any]) -> dict[str, Any]:
    """The derivatives of the optimal movement at ``result`` (the converged result of
    ``ilqr.solve(problem)``) in the direction ``tangents``: a dict from parameter
    names (those :func:`vjp` returns) to changes of their shapes; parameters not
    named do not change.

    Returns ``{"x": dx (N + 1, n), "u": du (N, m), "cost": dJ}``: one LQ solve of
    the problem's second-order expansion. An unknown name is a ``ValueError``
    listing the problem's parameters; a result whose status is not converged is
    a ``ValueError``.

    >>> import numpy as np, ilqr
    >>> problem = ilqr.Problem(ilqr.LinearDynamics([[1.0]], [[1.0]]),
    ...     ilqr.QuadraticCost(Q=[0.0], R=[1.0], Qf=[1.0], x_target=[0.0], dt=1.0),
    ...     x0=[3.0], horizon=2)
    >>> result = ilqr.solve(problem)
    >>> d = ilqr.jvp(problem, result, {"x0": [1.0]})  # u* = -x0 / 3
    >>> bool(np.allclose(d["u"], [[-1 / 3], [-1 / 3]]))
    True
    """
    return _ilqr.jvp(problem, result["x"], result["u"], str(result["status"]), tangents)
