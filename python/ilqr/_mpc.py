"""``ilqr.MPC``: receding-horizon control with warm starts."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from . import _ilqr
from ._problem import Problem


class MPC:
    """Re-solve ``problem`` from every measured state and apply the first control.

    At the plant's step ``t`` in state ``x``, :meth:`step` shifts the last plan
    by the steps that have passed (knot k takes knot k + s; the vacated tail
    repeats the last state and gain and takes the ``fill`` control), re-solves
    over the window from ``x`` — warm-started from the closed-loop rollout
    ``u = u_plan + K (x - x_plan)`` of the shifted plan, keeping its gains
    (``keep_gains``) and regularisation — with at most ``max_iter`` iterations
    and at most ``max_time`` seconds, and returns the plan's first control.
    The first step (and the first after :meth:`reset`) solves from scratch
    from ``u_init`` (default: the problem's ``initial_control``, or zeros) with
    up to ``initial_max_iter`` iterations (by default to convergence).

    ``window="shrinking"`` plans over the rest of the problem's horizon, steps
    ``t .. N`` (a movement that must end at N, like the paper's reaches;
    ``t >= N`` raises ValueError); with no disturbance the closed loop is then
    the open-loop optimum. ``window="receding"`` plans N steps ahead at every
    step (regulation, tracking). The models are called at the plant's step
    ``t + k`` for the window's step ``k``: a ``QuadraticCost`` reference
    (``x_ref``, ``u_ref``) is followed in time and held at its end.

    With ``resolve_every=r > 1`` the controller re-solves every r steps and
    applies the plan's feedback law ``u_plan[s] + K[s] (x - x_plan[s])`` in
    between. The warm steps are Gauss–Newton (``second_order_below`` is 0
    unless given: ILQR's switch to second-order terms near convergence made a
    step several times slower for the same closed loop). ``fill`` is
    ``"repeat"`` (the plan's last control), ``"zero"``, a constant control
    (scalar or (m,)) or a callable ``fill(x, t) -> u`` (the control in the
    plan's last state ``x`` at the step ``t`` of the first vacated knot; its
    exception propagates unchanged). ``method`` and the keyword ``options``
    are :func:`ilqr.solve`'s (for every solve).

    An argument that is None takes the Rust core's default
    (``ilqr_core::mpc::MpcOptions::default()``, listed in
    ``ilqr._ilqr.MPC_DEFAULTS``): ``max_iter=1``, ``initial_max_iter=200``,
    ``max_time=None``, ``window="shrinking"``, ``resolve_every=1``,
    ``fill="repeat"``, ``keep_gains=True``, and for the warm steps the option
    ``second_order_below=0.0`` unless given (the first solve has
    :func:`ilqr.solve`'s defaults).

    Every step after the first allocates nothing in the solver; the GIL is
    released while it runs. The controller is built from the problem as it is
    now: later changes to ``problem`` do not reach it. It pickles (for
    ``multiprocessing`` or Dask) with its problem and settings but not its
    plan: the copy starts afresh, as after :meth:`reset` (a ``fill`` callable
    must then be picklable itself). A ``fill`` callable runs inside
    :meth:`step` and may not call its own controller (RuntimeError).

    A bad measurement never gives a bad control: every control :meth:`step`
    returns is finite and within the bounds. A state that is not finite
    raises ValueError and leaves the controller as it was. A finite state
    from which the plan's rollout overflows (a sensor glitch of 1e200) makes
    the step solve from scratch from it (``last_step["cold_start"]``); if
    that plan overflows too, the step returns the last plan's control for
    this step (clamped into the bounds; on the first step the initial
    control), reports ``status="non_finite"`` and forgets the plan, so the
    next step solves from scratch: the controller recovers by itself when
    the measurements are good again.

    >>> import ilqr
    >>> p = ilqr.problems.torque_arm_reach()
    >>> mpc = ilqr.MPC(p)
    >>> x = p.x0
    >>> u = mpc.step(x, 0)  # the first step solves to convergence
    >>> u.shape, mpc.last_step["iterations"] > 1
    ((2,), True)
    >>> x1 = p.rollout([u] + [[0, 0]] * 49).x[1]
    >>> bool(abs(mpc.step(x1, 1) - ilqr.solve(p).u[1]).max() < 1e-9)  # on the optimum
    True
    """

    def __init__(
        self,
        problem: Problem,
        method: str = "ilqr",
        max_iter: int | None = None,
        *,
        initial_max_iter: int | None = None,
        max_time: float | None = None,
        window: str | None = None,
        resolve_every: int | None = None,
        fill: Any = None,
        keep_gains: bool | None = None,
        u_init: Any = None,
        **options: float,
    ) -> None:
        if not isinstance(problem, Problem):
            raise TypeError(f"problem: expected ilqr.Problem, got {type(problem).__name__}")
        if not isinstance(method, str):
            raise TypeError(f"method: expected a string, got {type(method).__name__}")
        if window is not None and not isinstance(window, str):
            raise TypeError(f"window: expected a string, got {type(window).__name__}")
        if keep_gains is not None and not isinstance(keep_gains, (bool, np.bool_)):
            # bool("no") is True: only a real boolean says yes or no
            raise TypeError(f"keep_gains: expected True, False or None, got {keep_gains!r}")
        # what a pickled copy is rebuilt from: the problem as it is now
        self._settings: tuple[Problem, dict[str, Any]] = (
            copy.deepcopy(problem),
            {
                "method": method,
                "max_iter": max_iter,
                "initial_max_iter": initial_max_iter,
                "max_time": max_time,
                "window": window,
                "resolve_every": resolve_every,
                "fill": fill,
                "keep_gains": keep_gains,
                "u_init": u_init,
                **options,
            },
        )
        self._inner = _ilqr.MPC(
            problem,
            u_init=u_init,
            method=method,
            max_iter=max_iter,
            initial_max_iter=initial_max_iter,
            max_time=max_time,
            window=window,
            resolve_every=resolve_every,
            fill=fill,
            keep_gains=None if keep_gains is None else bool(keep_gains),
            options=options,
        )

    def step(self, x: Any, t: int) -> np.ndarray:
        """The control (m,) to apply at the plant's step ``t`` (an integer that
        does not decrease between calls) in the measured state ``x`` (n,).

        A state of the wrong shape or not finite, or a ``t`` out of range,
        raises ValueError and leaves the controller as it was; an error of the
        model during the re-solve propagates unchanged and resets the
        controller (the next step solves from scratch). The control is always
        finite and within the bounds, also for a finite state from which no
        plan is finite (see the class's docstring)."""
        return self._inner.step(x, t)

    def reset(self) -> None:
        """Forget the plan: the next step solves from scratch."""
        self._inner.reset()

    @property
    def plan(self) -> dict[str, Any] | None:
        """The current plan: ``t`` (its first step), ``x`` (H + 1, n), ``u``
        (H, m) and ``K`` (H, m, n) over its window of H steps; None before the
        first step."""
        return self._inner.plan

    @property
    def last_step(self) -> dict[str, Any]:
        """What the last step did: ``t``, ``resolved`` (False: the feedback law
        gave the control), ``iterations``, ``cost`` (the plan's, over its
        window), ``status`` (``"max_iterations"`` is the normal end of a
        one-iteration step), ``time`` (seconds) and ``cold_start`` (True: it
        solved from scratch — the first step, the first after :meth:`reset`
        or a forgotten plan, or a step whose warm start overflowed)."""
        return self._inner.last_step

    @property
    def state_dim(self) -> int:
        """State dimension n."""
        return self._inner.state_dim

    @property
    def control_dim(self) -> int:
        """Control dimension m."""
        return self._inner.control_dim

    def __repr__(self) -> str:
        return repr(self._inner)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        problem, settings = self._settings
        return (_rebuild, (problem, settings))


def _rebuild(problem: Problem, settings: dict[str, Any]) -> MPC:
    """An unpickled :class:`MPC`: a fresh controller with the same settings."""
    return MPC(problem, **settings)
