"""Iterative LQR optimal control (Li & Todorov, ICINCO 2004), from Rust.

A problem is dynamics + an objective + an initial state + a horizon::

    import numpy as np, ilqr
    A = np.array([[1.0, 0.1], [0.0, 1.0]]); B = np.array([[0.0], [0.1]])
    problem = ilqr.Problem(ilqr.LinearDynamics(A, B),
                           ilqr.QuadraticCost(Q=[0, 0], R=[1e-2], Qf=[1, 1], x_target=[1, 0]),
                           x0=[0, 0], horizon=50)
    result = ilqr.solve(problem)
    result.x, result.u, result.K          # (N+1, n), (N, m), (N, m, n)

Under noise (:mod:`ilqr.noise`), :func:`simulate` runs closed-loop
Monte-Carlo trials of the feedback law ``u[t] + K[t] (x - x[t])``::

    problem.noise = ilqr.noise.additive([1e-4, 1e-3], control_dim=1)
    sim = ilqr.simulate(problem, result, trials=1000, seed=0)
    sim.x, sim.mean_cost, sim.cost_sem  # (trials, N+1, n), mean and its standard error

Receding-horizon control re-solves from every measured state, warm-started
(:class:`MPC`); :func:`simulate` runs it on a plant::

    mpc = ilqr.MPC(problem)               # one iteration per step
    u = mpc.step(x_measured, t)
    sim = ilqr.simulate(plant, mpc, perturbation=kick)

Problems, their parts and the models pickle and deep-copy (for
multiprocessing): built-in classes by their values, objects holding Python
callables if the callables pickle (module-level functions do, lambdas don't).

The numerics run in the compiled module ``ilqr._ilqr`` (Rust crates ``ilqr-core``
and ``biomech-models``); this package only arranges the arguments.
"""

from . import constraints, models, noise, problems
from ._batch import random_initial_controls, solve_many
from ._ilqr import (
    ContinuousDynamics,
    Cost,
    DiscreteDynamics,
    HandCost,
    LinearDynamics,
    QuadraticCost,
    __version__,
    build_profile,
)
from ._mpc import MPC
from ._problem import Problem, Rollout
from ._result import MultiStartResult, OptimizeResult
from ._sensitivity import jvp, parameters, vjp
from ._simulate import Simulation, simulate
from ._solve import METHODS, solve

__all__ = [
    "METHODS",
    "MPC",
    "ContinuousDynamics",
    "Cost",
    "DiscreteDynamics",
    "HandCost",
    "LinearDynamics",
    "MultiStartResult",
    "OptimizeResult",
    "Problem",
    "QuadraticCost",
    "Rollout",
    "Simulation",
    "__version__",
    "build_profile",
    "constraints",
    "jvp",
    "models",
    "noise",
    "parameters",
    "problems",
    "random_initial_controls",
    "simulate",
    "solve",
    "solve_many",
    "vjp",
]
