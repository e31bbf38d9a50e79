"""Iterative LQR optimal control (Li & Todorov, ICINCO 2004), from Rust.

A problem is dynamics + an objective + an initial state + a horizon::

    import numpy as np, ilqr
    A = np.array([[1.0, 0.1], [0.0, 1.0]]); B = np.array([[0.0], [0.1]])
    problem = ilqr.Problem(ilqr.LinearDynamics(A, B),
                           ilqr.QuadraticCost(Q=[0, 0], R=[1e-2], Qf=[1, 1], x_target=[1, 0]),
                           x0=[0, 0], horizon=50)
    result = ilqr.solve(problem)
    result.x, result.u, result.K          # (N+1, n), (N, m), (N, m, n)

Problems, their parts and the models pickle and deep-copy (for
multiprocessing): built-in classes by their values, objects holding Python
callables if the callables pickle (module-level functions do, lambdas don't).

The numerics run in the compiled module ``ilqr._ilqr`` (Rust crates ``ilqr-core``
and ``biomech-models``); this package only arranges the arguments.
"""

from . import models, problems
from ._batch import random_initial_controls, solve_many
from ._ilqr import (
    ContinuousDynamics,
    Cost,
    DiscreteDynamics,
    LinearDynamics,
    QuadraticCost,
    __version__,
    build_profile,
)
from ._problem import Problem, Rollout
from ._result import MultiStartResult, OptimizeResult
from ._solve import METHODS, solve

__all__ = [
    "METHODS",
    "ContinuousDynamics",
    "Cost",
    "DiscreteDynamics",
    "LinearDynamics",
    "MultiStartResult",
    "OptimizeResult",
    "Problem",
    "QuadraticCost",
    "Rollout",
    "__version__",
    "build_profile",
    "models",
    "problems",
    "random_initial_controls",
    "solve",
    "solve_many",
]
