"""``ilqr.simulate``: closed-loop Monte-Carlo trials of a solved problem under
its noise."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _ilqr
from ._mpc import MPC
from ._problem import Problem


@dataclass(frozen=True, eq=False)
class Simulation:
    """The trials of :func:`simulate`.

    Attributes: ``x`` (trials, N + 1, n) states; ``u`` (trials, N, m) the
    commanded controls (clamped into the bounds, before the noise); ``cost``
    (trials,) each trial's total cost of its states and commanded controls
    (inf for a trial that failed: its state turned non-finite or left a
    model's domain; its later states and controls are NaN); ``mean_cost`` and
    ``cost_sem`` (the standard error of the mean: sample standard deviation
    over sqrt(trials); NaN for one trial or a failed one); and the noise-free
    run of the same law and perturbation, ``nominal_x`` (N + 1, n),
    ``nominal_u`` (N, m), ``nominal_cost``. Under an :class:`ilqr.MPC` also
    ``step_time`` (trials, N), each step's wall-clock seconds (NaN for steps
    of a failed trial not taken), and ``step_iterations`` (trials, N); None
    otherwise.
    """

    x: np.ndarray
    u: np.ndarray
    cost: np.ndarray
    mean_cost: float
    cost_sem: float
    nominal_x: np.ndarray
    nominal_u: np.ndarray
    nominal_cost: float
    step_time: np.ndarray | None = None
    step_iterations: np.ndarray | None = None

    @property
    def trials(self) -> int:
        """Number of trials."""
        return int(self.cost.shape[0])

    def __repr__(self) -> str:
        return (
            f"Simulation(trials={self.trials}, mean_cost={self.mean_cost!r}, "
            f"cost_sem={self.cost_sem!r}, nominal_cost={self.nominal_cost!r})"
        )


def simulate(
    problem: Problem,
    result: Any,
    trials: int | None = None,
    seed: int = 0,
    open_loop: bool = False,
    perturbation: Any = None,
    threads: int | None = None,
) -> Simulation:
    """Run ``trials`` noisy trials of ``problem`` under the feedback law of
    ``result``, or under a receding-horizon controller.

    ``result`` is an :class:`OptimizeResult` (or any mapping with its ``x``
    (N + 1, n), ``u`` (N, m) and ``K`` (N, m, n)). Each trial starts from
    ``problem.x0`` and at every step k applies the commanded control
    ``u = result.u[k] + K[k] (x - result.x[k])`` (``K = 0`` with
    ``open_loop=True``) clamped into the problem's bounds; the problem's
    ``noise`` (:mod:`ilqr.noise`; None: no noise) perturbs that control —
    the noisy control is clamped into the bounds too, a clamp the stochastic
    method's linearised model ignores — and the next state; then
    ``perturbation[k]`` (an (N, n) array of state increments, e.g. a torque
    pulse as a velocity kick) is added to the next state.

    ``result`` may instead be an :class:`ilqr.MPC`: the trials then run one
    after the other under the controller (reset before each; default 1
    trial), which plans with its own model — ``problem`` is the plant, so a
    different model is a model mismatch — and the simulation records each
    step's time and iterations (``step_time``, ``step_iterations``);
    ``open_loop`` and ``threads`` do not apply.

    Trial i draws its noise from a generator seeded by ``(seed, i)`` only, so
    a seed gives the same trials bit for bit on any number of ``threads``
    (None: one per core), and the first trials of a larger run are the same.
    The GIL is released while the trials run (callables of the problem attach
    for each call); an exception raised by one propagates unchanged.

    >>> import ilqr
    >>> p = ilqr.problems.torque_arm_reach()
    >>> r = ilqr.solve(p)
    >>> p.noise = ilqr.noise.additive([1e-6, 1e-6, 1e-2, 1e-2], control_dim=2)
    >>> sim = ilqr.simulate(p, r, trials=50, seed=1)
    >>> sim.x.shape, sim.u.shape, sim.cost.shape
    ((50, 51, 4), (50, 50, 2), (50,))
    >>> bool(sim.mean_cost < ilqr.simulate(p, r, trials=50, seed=1, open_loop=True).mean_cost)
    True
    """
    if not isinstance(problem, Problem):
        raise TypeError(f"problem: expected ilqr.Problem, got {type(problem).__name__}")
    if not isinstance(open_loop, (bool, np.bool_)):
        # bool("no") is True: only a real boolean says yes or no
        raise TypeError(f"open_loop: expected True or False, got {open_loop!r}")
    if isinstance(result, MPC):
        if open_loop or threads is not None:
            raise TypeError("open_loop and threads: do not apply to an MPC controller")
        raw = _ilqr.simulate_mpc(
            result._inner,
            problem,
            trials=trials,
            seed=seed,
            perturbation=perturbation,
        )
        return Simulation(**raw)
    try:
        x, u, gains = result["x"], result["u"], result["K"]
    except (KeyError, TypeError, IndexError) as e:
        raise TypeError(
            "result: expected an OptimizeResult (a mapping with x, u and K), "
            f"got {type(result).__name__}"
        ) from e
    raw = _ilqr.simulate(
        problem,
        x,
        u,
        gains,
        trials=trials,
        seed=seed,
        open_loop=bool(open_loop),
        perturbation=perturbation,
        threads=threads,
    )
    return Simulation(**raw)
