"""The problem object: a plain container of settings. Every call that uses a
problem hands the object itself to the compiled module, which reads its
attributes as they are then, checks them and builds the Rust problem (in one
place, ``crates/ilqr-py/src/problem.rs``)."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from . import _ilqr


class Rollout(NamedTuple):
    """States ``x`` (N + 1, n) of an open-loop rollout and its total ``cost``."""

    x: np.ndarray
    cost: float


#: The settings of a problem, in the constructor's order: checked together at
#: construction and after each assignment (``Problem.update`` changes several
#: at once).
SETTINGS = (
    "dynamics",
    "objective",
    "x0",
    "horizon",
    "dt",
    "integrator",
    "bounds",
    "initial_control",
    "noise",
    "constraints",
)


def _setting_named(error: Exception) -> str:
    """The setting an error of ``check_problem`` names: its message starts
    with it (``x0: …``, ``bounds.lower: …``, ``bounds[1]: …``)."""
    head = str(error).split(":", 1)[0]
    return head.split(".", 1)[0].split("[", 1)[0].strip()


class Problem:
    """Minimise ``objective`` over ``horizon`` steps of ``dynamics`` from ``x0``.

    Parameters
    ----------
    dynamics
        ``LinearDynamics``, ``DiscreteDynamics``, ``ContinuousDynamics`` or a
        model from :mod:`ilqr.models`. Time-varying ``LinearDynamics`` (``A`` of
        shape (N, n, n)) must have exactly ``horizon`` steps. The callables of
        ``DiscreteDynamics`` and ``ContinuousDynamics`` are called once per
        knot, except a Jacobian callable given with ``vectorized=True``:
        ``jacobian(xs, us)`` with ``xs`` (N, n), ``us`` (N, m) returns ``A``
        (N, n, n) and ``B`` (N, n, m) for all knots in one call.
    objective
        ``QuadraticCost``, ``HandCost`` (the hand-position cost of a reach, see
        :func:`ilqr.problems.chain_reach`) or ``Cost``.
    x0
        Initial state, shape (n,).
    horizon
        Number of steps N.
    dt
        Time step: discretises continuous dynamics and weights the running
        part of a ``QuadraticCost`` whose own ``dt`` is None (1 if both are None).
    integrator
        ``"euler"`` (default for continuous dynamics), ``"rk4"`` or
        ``"semi-implicit-euler"`` (the core's integrators,
        ``ilqr._ilqr.INTEGRATORS``; ``_`` may stand for ``-``); must be None
        for discrete dynamics.
    bounds
        Control bounds, in one of three forms: ``(lower, upper)`` (any
        sequence of length 2), each a scalar, an array (m,) or None (unbounded
        on that side); scipy's one ``(min, max)`` pair per control (a sequence
        of m pairs, None for an open side), for m != 2; or a
        ``scipy.optimize.Bounds`` (any object with ``lb`` and ``ub``). For two
        controls a 2 x 2 input is ``(lower, upper)``; where that reading would
        pin a control that the pair-per-control reading leaves a range (scipy's
        ``[(-1, 1), (-1, 1)]``), ValueError says so. A control pinned by
        ``lower == upper`` is warned about (``UserWarning``).
    initial_control
        The constant control (scalar or (m,), finite) that ``solve`` starts from
        when given no ``u_init``; None means zeros.
    noise
        A noise model from :mod:`ilqr.noise` (``additive``,
        ``signal_dependent`` or a callable ``Noise``) of the problem's
        dimensions, or None: what :func:`ilqr.simulate` draws and the
        stochastic method plans for; the deterministic methods ignore it.
    constraints
        A list of constraints from :mod:`ilqr.constraints` (state bounds,
        linear and terminal equalities or inequalities, Python callables), or
        None: :func:`ilqr.solve` then meets them by an augmented Lagrangian
        around its method (the result's ``constraint_violation``,
        ``multipliers``, ``outer_iterations``; status ``"infeasible"`` when
        they are not met to ``constraint_tol``). Box bounds on the controls
        stay ``bounds``.

    Arrays are real: integer data is converted, complex and boolean data raise
    TypeError. ``horizon`` is an integer (not a bool).

    The settings are checked together at construction, as a solve would check
    them: a wrong shape, a non-finite value, bounds of the wrong size, an
    unknown integrator raise TypeError or ValueError naming the argument then,
    not at the first solve.

    Every setting is a plain attribute and may be changed between solves; each
    assignment is checked the same way and raises (and is undone) if the new
    value is wrong for the others (``x0`` of the wrong length, an unknown
    integrator, bounds not of the controls' size). An inconsistency it leaves
    in another setting (new dynamics of another size before the new ``x0``)
    is reported by that setting's assignment or by the next solve; settings
    that must change together can also change at once, checked together,
    with :meth:`update`. For a ``QuadraticCost`` objective, ``target``,
    ``Q``, ``R`` and ``Qf`` replace the corresponding part of it (keeping its
    tracking reference). A
    ``QuadraticCost`` with a tracking reference ``x_ref`` (L + 1, n), ``u_ref``
    (L, m) needs ``horizon == L``.
    """

    dynamics: Any
    objective: Any
    x0: Any
    horizon: int
    dt: float | None
    integrator: str | None
    bounds: Any
    initial_control: Any
    noise: Any
    constraints: Any

    def __init__(
        self,
        dynamics: Any,
        objective: Any,
        x0: Any,
        horizon: int,
        *,
        dt: float | None = None,
        integrator: str | None = None,
        bounds: Any = None,
        initial_control: Any = None,
        noise: Any = None,
        constraints: Any = None,
    ) -> None:
        settings = dict(
            dynamics=dynamics,
            objective=objective,
            x0=x0,
            horizon=horizon,
            dt=dt,
            integrator=integrator,
            bounds=bounds,
            initial_control=initial_control,
            noise=noise,
            constraints=None if constraints is None else list(constraints),
        )
        self.__dict__.update(settings)
        _ilqr.check_problem(self)

    def update(self, **settings: Any) -> None:
        """Changes several settings at once (keyword arguments named as the
        constructor's), checked together; on an error none is changed."""
        unknown = sorted(set(settings) - set(SETTINGS))
        if unknown:
            raise TypeError(
                f"update: unknown setting(s) {', '.join(unknown)}; "
                f"the settings are {', '.join(SETTINGS)}"
            )
        old = {name: self.__dict__[name] for name in settings}
        self.__dict__.update(settings)
        try:
            _ilqr.check_problem(self)
        except BaseException:
            self.__dict__.update(old)
            raise

    def __setattr__(self, name: str, value: Any) -> None:
        if name not in SETTINGS:
            object.__setattr__(self, name, value)
            return
        old = self.__dict__[name]
        self.__dict__[name] = value
        try:
            _ilqr.check_problem(self)
        except (TypeError, ValueError) as e:
            # an error about this setting undoes the assignment; one about
            # another (x0 after new dynamics of another size) waits for that
            # setting's own assignment, or for the solve
            if _setting_named(e) == name:
                self.__dict__[name] = old
                raise
        except BaseException:
            self.__dict__[name] = old
            raise

    def __setstate__(self, state: dict[str, Any]) -> None:
        # a problem pickled before it had noise or constraints has none
        self.__dict__.update({"noise": None, "constraints": None, **state})

    @property
    def state_dim(self) -> int:
        """State dimension n."""
        return int(self.dynamics.state_dim)

    @property
    def control_dim(self) -> int:
        """Control dimension m."""
        return int(self.dynamics.control_dim)

    def rollout(self, u: Any) -> Rollout:
        """Simulate the controls ``u`` (N, m) open loop from ``x0``: states and
        total cost. Bounds are not applied."""
        x, cost = _ilqr.rollout(self, u)
        return Rollout(x, cost)

    def cost(self, x: Any, u: Any) -> float:
        """Total cost of states ``x`` (N + 1, n) and controls ``u`` (N, m)."""
        return _ilqr.total_cost(self, x, u)

    def _quadratic(self) -> _ilqr.QuadraticCost:
        if not isinstance(self.objective, _ilqr.QuadraticCost):
            raise TypeError(
                "objective: this setting exists only for a QuadraticCost objective, "
                f"got {type(self.objective).__name__}"
            )
        return self.objective

    def _replace(self, **changes: Any) -> None:
        c = self._quadratic()
        parts: dict[str, Any] = {"Q": c.Q, "R": c.R, "Qf": c.Qf, "x_target": c.x_target}
        parts.update(changes)
        self.objective = _ilqr.QuadraticCost(
            parts["Q"],
            parts["R"],
            parts["Qf"],
            x_target=parts["x_target"],
            dt=c.dt,
            x_ref=c.x_ref,
            u_ref=c.u_ref,
        )

    @property
    def target(self) -> np.ndarray:
        """Target state x* of the quadratic objective."""
        return self._quadratic().x_target

    @target.setter
    def target(self, value: Any) -> None:
        self._replace(x_target=value)

    @property
    def Q(self) -> np.ndarray:  # noqa: N802
        """Running state weight of the quadratic objective."""
        return self._quadratic().Q

    @Q.setter
    def Q(self, value: Any) -> None:  # noqa: N802
        self._replace(Q=value)

    @property
    def R(self) -> np.ndarray:  # noqa: N802
        """Control weight of the quadratic objective."""
        return self._quadratic().R

    @R.setter
    def R(self, value: Any) -> None:  # noqa: N802
        self._replace(R=value)

    @property
    def Qf(self) -> np.ndarray:  # noqa: N802
        """Terminal weight of the quadratic objective."""
        return self._quadratic().Qf

    @Qf.setter
    def Qf(self, value: Any) -> None:  # noqa: N802
        self._replace(Qf=value)

    def __repr__(self) -> str:
        return (
            f"Problem(dynamics={self.dynamics!r}, objective={self.objective!r}, "
            f"x0={np.asarray(self.x0).tolist()!r}, horizon={self.horizon!r}, dt={self.dt!r}, "
            f"integrator={self.integrator!r}, bounds={self.bounds!r}, "
            f"initial_control={self.initial_control!r}, noise={self.noise!r}, "
            f"constraints={self.constraints!r})"
        )
