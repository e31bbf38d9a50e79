"""``ilqr.solve``."""

from __future__ import annotations

from typing import Any, Callable

from . import _ilqr
from ._problem import Problem
from ._result import OptimizeResult

#: The names of the methods ``solve`` accepts: the Rust core's ``Method::ALL`` (the
#: list that :func:`solve`'s docstring and README.md name, as the tests check).
METHODS: tuple[str, ...] = _ilqr.METHODS


def solve(
    problem: Problem,
    u_init: Any = None,
    method: str = "ilqr",
    max_iter: int | None = None,
    tol: float | None = None,
    callback: Callable[[dict[str, Any]], Any] | None = None,
    verbose: bool | int = False,
    x_init: Any = None,
    **options: float,
) -> OptimizeResult:
    """Solve ``problem`` from the initial controls ``u_init`` (N, m) (if None, the
    problem's ``initial_control`` at every step, or zeros; clamped into the bounds).

    ``x_init`` (N + 1, n) is a guess of the movement's states (a recorded
    movement, a previous solution's): the first nominal is then the guess
    tracked from ``x0`` by the feedback gains of its own linearisation,
    ``u = u_init + K (x - x_init)`` (clamped), rather than the open-loop
    rollout of ``u_init`` — a start near the guess even for an unstable
    system; ``x_init[0]`` need not equal ``x0``.

    ``method`` is one of :data:`METHODS`: ``"ilqr"`` (default; iterative LQR with
    regularisation, line search and bounds), ``"ilqr-paper"`` (ILQR as in
    section 2 of the paper, no regularisation or line search), ``"ddp"``
    (differential dynamic programming: ILQR plus the second-order dynamics
    terms), ``"cgd"`` (conjugate gradient descent on the controls) or ``"ode"``
    (the Maximum Principle's boundary-value problem solved by Newton's method);
    the last two are the paper's baselines; or ``"ilqg"`` (iterative LQG:
    ILQR planning for the problem's noise, with the result's
    ``expected_cost`` the expected cost of the noisy closed loop; without
    noise it is ILQR). Another name raises ValueError.
    ``max_iter`` defaults to 200; ``tol`` is the relative cost-change tolerance
    ``cost_tol`` (default 1e-12; giving both ``tol`` and ``cost_tol`` raises
    TypeError). Other solver options as keywords:
    ``grad_tol``, ``cost_grad_tol``, ``mu_init``, ``mu_min``, ``mu_max``,
    ``mu_factor`` (μ relative to the control cost: ``μ · mean diag l_uu`` is
    added to ``Q_uu``), ``second_order_below`` (ILQR adds the dynamics'
    second-order terms once the projected gradient is below this fraction of
    its initial value; default 1e-5, 0 turns it off), ``first_step_ratio``
    (ILQR takes the first step only if it achieves this fraction of its
    predicted reduction, else repeats it regularised; default 0.9),
    ``mu_ratio_decrease`` (1, default: ILQR shrinks μ after an accepted step
    by the ratio of its actual to its predicted reduction, Nielsen's rule;
    0: by Tassa's factor, as DDP does), ``gauss_newton_cost`` (0, default: the
    exact Hessian of the cost; 1: ILQR's Gauss–Newton pass takes the cost's
    Gauss–Newton terminal Hessian where it has one, the hand cost's
    ``w_h JᵀJ``: fewer iterations on the 3-segment arm's hand reaches, but it
    can be drawn to a saddle on a far reach — ``docs/errors.md``),
    ``alpha_factor``,
    ``alpha_min``, ``accept_ratio``, ``max_time`` (a wall-clock limit in
    seconds, default none: the solve stops after the first iteration that
    ends past it, status ``"time_limit"``, with the best iterate),
    ``noise_samples`` (``"ilqg"`` only; default 0, the linearised expected
    cost: with S > 0 the objective is the mean cost of S simulated noisy
    closed-loop trials on fixed draws — ``ilqr.simulate``'s trials with seed
    ``ilqr.noise.SAMPLE_SEED`` —, best started from a linearised
    ``"ilqg"`` solve's ``u``; ``expected_cost`` is then the mean of S fresh
    trials, ``expected_cost_std_error`` its standard error, and the status
    is never a converged one) (all names and defaults:
    ``ilqr._ilqr.OPTIONS``, ``ilqr._ilqr.OPTION_DEFAULTS``); another keyword
    raises TypeError.

    The result's ``status`` is one of ``ilqr._ilqr.STATUSES``; ``success`` is True
    for ``"converged_cost"`` and ``"converged_gradient"``.

    ``callback(record)`` is called after every iteration with a dict of the
    iteration's record (``iteration``, ``cost``, ``expected_reduction``,
    ``actual_reduction``, ``regularization``, ``step``, ``accepted``,
    ``gradient_norm``, ``time_derivatives``, ``time_backward``, ``time_forward``:
    the keys of ``result.trace``); returning True stops the solve (status
    ``"stopped"``). ``verbose=True`` prints a log, flushed as it goes: a header,
    iterations 1-10, then every 10th to 100, every 100th to 1000 and so on
    (about ten lines per decade), and a closing summary (status, iterations,
    cost, projected gradient, time, evaluation counts); ``verbose=k`` prints
    the first and every k-th iteration (``1``: every one) and the summary.

    The GIL is released while the solver runs; Ctrl-C stops it within one
    iteration and raises KeyboardInterrupt. An exception raised by a callable
    of the problem or by ``callback`` propagates unchanged.
    """
    if not isinstance(problem, Problem):
        raise TypeError(f"problem: expected ilqr.Problem, got {type(problem).__name__}")
    if not isinstance(method, str):
        raise TypeError(f"method: expected a string, got {type(method).__name__}")
    raw = _ilqr.solve(
        problem,
        u_init=u_init,
        method=method,
        max_iter=max_iter,
        tol=tol,
        callback=callback,
        verbose=verbose,
        options=options,
        x_init=x_init,
    )
    return OptimizeResult(raw)
