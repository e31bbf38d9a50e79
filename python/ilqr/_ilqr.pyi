"""Type stubs of the compiled module ``ilqr._ilqr``."""

from types import ModuleType
from typing import Any, Callable, final

import numpy as np
from numpy.typing import ArrayLike, NDArray
from typing_extensions import Self, disjoint_base

from ._problem import Problem

# the names pyo3 exports, in its order
__all__ = [
    "ContinuousDynamics",
    "Cost",
    "DiscreteDynamics",
    "LinearDynamics",
    "QuadraticCost",
    "CompiledContinuousDynamics",
    "CompiledCost",
    "CompiledDiscreteDynamics",
    "Constraint",
    "HandConstraint",
    "LinearConstraint",
    "StateBounds",
    "paper_problem",
    "MuscleArm",
    "ChainModel",
    "Pendulum",
    "TorqueArm",
    "AdditiveNoise",
    "Noise",
    "SignalDependentNoise",
    "chain_reach",
    "HandCost",
    "jvp",
    "parameter_shapes",
    "vjp",
    "MPC",
    "simulate_mpc",
    "simulate",
    "random_initial_controls",
    "check_problem",
    "rollout",
    "solve",
    "solve_many",
    "total_cost",
    "_testing",
    "__version__",
    "build_profile",
    "METHODS",
    "STATUSES",
    "OPTIONS",
    "OPTION_DEFAULTS",
    "INTEGRATORS",
    "RECORD_FIELDS",
    "MPC_DEFAULTS",
]

__version__: str
build_profile: str

# The core's tables (names), built from the Rust crate at import.
#: ``Method::ALL``: every ``method`` of ``solve``.
METHODS: tuple[str, ...]
#: ``Status::ALL``: every ``status`` of a result.
STATUSES: tuple[str, ...]
#: ``Options::names()``: ``max_iter`` and the keyword options of ``solve``.
OPTIONS: tuple[str, ...]
#: The default of every option in ``OPTIONS`` (as a float, ``max_iter`` too).
OPTION_DEFAULTS: dict[str, float]
#: ``Integrator::ALL``: every ``integrator`` of a problem.
INTEGRATORS: tuple[str, ...]
#: ``IterationRecord::FIELD_NAMES``: the keys of a callback record and of the trace.
RECORD_FIELDS: tuple[str, ...]
#: ``MpcOptions::default()`` under the names of ``MPC``'s arguments (and the keyword
#: options whose MPC default differs from ``solve``'s).
MPC_DEFAULTS: dict[str, Any]

# Every function of a problem takes the ``ilqr.Problem`` itself (its attributes are
# read, checked and converted at the call).

_F = NDArray[np.float64]

@final
class LinearDynamics:
    def __new__(cls, A: ArrayLike, B: ArrayLike, c: ArrayLike | None = None) -> Self: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...
    @property
    def steps(self) -> int: ...

@final
class DiscreteDynamics:
    def __new__(
        cls,
        f: Callable[[_F, _F], ArrayLike]
        | Callable[[_F, _F, int], ArrayLike]
        | Callable[[_F, _F, _F], ArrayLike]
        | Callable[[_F, _F, _F, int], ArrayLike],
        state_dim: int,
        control_dim: int,
        jacobian: Callable[..., tuple[ArrayLike, ArrayLike]] | None = None,
        vectorized: bool = False,
        rollout: Callable[..., tuple[ArrayLike, ArrayLike]] | None = None,
        params: ArrayLike | None = None,
        param_derivatives: Any = None,
    ) -> Self: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...
    @property
    def vectorized(self) -> bool: ...
    @property
    def params(self) -> _F | None: ...
    @property
    def param_derivatives(self) -> Any: ...

@final
class ContinuousDynamics:
    def __new__(
        cls,
        f: Callable[[_F, _F], ArrayLike]
        | Callable[[_F, _F, int], ArrayLike]
        | Callable[[_F, _F, _F], ArrayLike]
        | Callable[[_F, _F, _F, int], ArrayLike],
        state_dim: int,
        control_dim: int,
        jacobian: Callable[..., tuple[ArrayLike, ArrayLike]] | None = None,
        nq: int | None = None,
        vectorized: bool = False,
        rollout: Callable[..., tuple[ArrayLike, ArrayLike]] | None = None,
        params: ArrayLike | None = None,
        param_derivatives: Any = None,
    ) -> Self: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...
    @property
    def vectorized(self) -> bool: ...
    @property
    def params(self) -> _F | None: ...
    @property
    def param_derivatives(self) -> Any: ...

# The base classes of ilqr.numba's (not for direct use): each function is the
# tuple ilqr.numba compiles.
_Compiled = tuple[Any, Callable[[_F, _F, int], None], str, bool, str]

@disjoint_base
class CompiledDiscreteDynamics:
    def __new__(
        cls,
        f: _Compiled,
        state_dim: int,
        control_dim: int,
        jacobian: _Compiled | None = None,
    ) -> Self: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...

@disjoint_base
class CompiledContinuousDynamics:
    def __new__(
        cls,
        f: _Compiled,
        state_dim: int,
        control_dim: int,
        jacobian: _Compiled | None = None,
        nq: int | None = None,
    ) -> Self: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...

@disjoint_base
class CompiledCost:
    def __new__(
        cls,
        running: _Compiled,
        terminal: _Compiled,
        gradient: _Compiled | None = None,
        hessian: _Compiled | None = None,
        terminal_gradient: _Compiled | None = None,
        terminal_hessian: _Compiled | None = None,
    ) -> Self: ...
    @property
    def time_indexed(self) -> bool: ...

_Knots = str | tuple[int, int]

@final
class HandConstraint:
    def __new__(
        cls,
        lengths: ArrayLike,
        state_dim: int,
        *,
        at: ArrayLike | None = None,
        half_plane: tuple[ArrayLike, float] | None = None,
        outside: tuple[ArrayLike, float] | None = None,
        inside: tuple[ArrayLike, float] | None = None,
        knots: _Knots | None = None,
    ) -> Self: ...
    @property
    def dim(self) -> int: ...
    @property
    def state_dim(self) -> int: ...

@final
class StateBounds:
    def __new__(cls, lower: ArrayLike, upper: ArrayLike, knots: _Knots | None = None) -> Self: ...
    @property
    def dim(self) -> int: ...

@final
class LinearConstraint:
    def __new__(
        cls,
        C: ArrayLike,
        D: ArrayLike | None = None,
        e: ArrayLike | None = None,
        kind: str = "ineq",
        knots: _Knots | None = None,
    ) -> Self: ...
    @property
    def dim(self) -> int: ...

@final
class Constraint:
    def __new__(
        cls,
        fn: Callable[..., ArrayLike],
        dim: int,
        kind: str = "ineq",
        stage: str = "path",
        jacobian: Callable[..., Any] | None = None,
    ) -> Self: ...
    @property
    def dim(self) -> int: ...

@final
class QuadraticCost:
    def __new__(
        cls,
        Q: ArrayLike,
        R: ArrayLike,
        Qf: ArrayLike,
        x_target: ArrayLike | None = None,
        dt: float | None = None,
        x_ref: ArrayLike | None = None,
        u_ref: ArrayLike | None = None,
    ) -> Self: ...
    def shift_reference(self, steps: int) -> None: ...
    @property
    def Q(self) -> _F: ...
    @property
    def R(self) -> _F: ...
    @property
    def Qf(self) -> _F: ...
    @property
    def x_target(self) -> _F: ...
    @property
    def x_ref(self) -> _F | None: ...
    @property
    def u_ref(self) -> _F | None: ...
    @property
    def reference_steps(self) -> int | None: ...
    @property
    def dt(self) -> float | None: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...

@final
class Cost:
    # running(x, u) or running(x, u, k); gradient(x, u[, k]) -> (l_x, l_u);
    # hessian(x, u[, k]) -> (l_xx, l_uu, l_ux); vectorized: (xs, us[, ks]) and stacked parts
    def __new__(
        cls,
        running: Callable[..., float],
        terminal: Callable[[_F], float],
        gradient: Callable[..., tuple[ArrayLike, ArrayLike]] | None = None,
        hessian: Callable[..., tuple[ArrayLike | None, ArrayLike | None, ArrayLike | None]]
        | None = None,
        terminal_gradient: Callable[[_F], ArrayLike] | None = None,
        terminal_hessian: Callable[[_F], ArrayLike] | None = None,
        vectorized: bool = False,
        total: Callable[[_F, _F, int], float] | None = None,
    ) -> Self: ...
    @property
    def vectorized(self) -> bool: ...
    @property
    def time_indexed(self) -> bool: ...

@final
class HandCost:
    def __new__(
        cls,
        lengths: ArrayLike,
        target: ArrayLike,
        state_dim: int,
        hand_weight: float | None = None,
        terminal_velocity_weight: float | None = None,
        r: float | None = None,
        dt: float | None = None,
    ) -> Self: ...
    @property
    def lengths(self) -> _F: ...
    @property
    def target(self) -> _F: ...
    @property
    def hand_weight(self) -> float: ...
    @property
    def terminal_velocity_weight(self) -> float: ...
    @property
    def r(self) -> float: ...
    @property
    def dt(self) -> float | None: ...
    @property
    def joints(self) -> int: ...
    @property
    def state_dim(self) -> int: ...

@final
class AdditiveNoise:
    def __new__(cls, cov: ArrayLike, control_dim: int) -> Self: ...
    @property
    def cov(self) -> _F: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...
    @property
    def channels(self) -> int: ...

@final
class SignalDependentNoise:
    def __new__(cls, sigma: ArrayLike, state_dim: int) -> Self: ...
    @property
    def sigma(self) -> _F: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...
    @property
    def channels(self) -> int: ...

@final
class Noise:
    def __new__(
        cls,
        directions: Callable[[_F, _F, int], tuple[ArrayLike | None, ArrayLike | None]],
        state_dim: int,
        control_dim: int,
        channels: int,
        directions_du: Callable[[_F, _F, int], tuple[ArrayLike | None, ArrayLike | None]]
        | None = None,
    ) -> Self: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...
    @property
    def channels(self) -> int: ...

@final
class Pendulum:
    def __new__(cls, **params: Any) -> Self: ...
    @property
    def params(self) -> dict[str, Any]: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...
    def derivative(self, x: ArrayLike, u: ArrayLike) -> _F: ...
    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[_F, _F]: ...

@final
class TorqueArm:
    def __new__(cls, **params: Any) -> Self: ...
    @property
    def params(self) -> dict[str, Any]: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...
    def derivative(self, x: ArrayLike, u: ArrayLike) -> _F: ...
    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[_F, _F]: ...
    def hand_position(self, q: ArrayLike) -> _F: ...

@final
class ChainModel:
    @staticmethod
    def from_json(text: str | bytes) -> ChainModel: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...
    @property
    def joints(self) -> int: ...
    @property
    def lengths(self) -> list[float]: ...
    @property
    def muscles(self) -> list[str]: ...
    @property
    def name(self) -> str | None: ...
    def derivative(self, x: ArrayLike, u: ArrayLike) -> _F: ...
    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[_F, _F]: ...
    def hand_position(self, q: ArrayLike) -> _F: ...

@final
class MuscleArm:
    def __new__(cls, **params: Any) -> Self: ...
    @property
    def params(self) -> dict[str, Any]: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...
    def derivative(self, x: ArrayLike, u: ArrayLike) -> _F: ...
    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[_F, _F]: ...
    def hand_position(self, q: ArrayLike) -> _F: ...

def solve(
    problem: Problem,
    u_init: ArrayLike | None = None,
    method: str = "ilqr",
    max_iter: int | None = None,
    tol: float | None = None,
    callback: Callable[[dict[str, Any]], Any] | None = None,
    verbose: bool | int | None = None,
    options: dict[str, float] | None = None,
    x_init: ArrayLike | None = None,
) -> dict[str, Any]: ...
def check_problem(problem: Problem) -> None: ...
def rollout(problem: Problem, u: ArrayLike) -> tuple[_F, float]: ...
def total_cost(problem: Problem, x: ArrayLike, u: ArrayLike) -> float: ...
def vjp(
    problem: Problem,
    x: ArrayLike,
    u: ArrayLike,
    status: str,
    x_bar: ArrayLike | None = None,
    u_bar: ArrayLike | None = None,
    cost_bar: float = 0.0,
    params: list[str] | None = None,
) -> dict[str, NDArray[np.float64]]: ...
def parameter_shapes(problem: Problem) -> list[tuple[str, list[int]]]: ...
def jvp(
    problem: Problem, x: ArrayLike, u: ArrayLike, status: str, tangents: dict[str, Any]
) -> dict[str, Any]: ...
def solve_many(
    problems: list[Problem],
    jobs: list[tuple[int, ArrayLike | None]],
    method: str = "ilqr",
    max_iter: int | None = None,
    tol: float | None = None,
    options: dict[str, float] | None = None,
    threads: int | None = None,
    callback: Callable[[dict[str, Any]], Any] | None = None,
    verbose: bool | int | None = None,
) -> list[dict[str, Any]]: ...
def random_initial_controls(
    problem: Problem,
    count: int,
    seed: int | None = None,
    range: tuple[float, float] | None = None,
) -> _F: ...
def simulate(
    problem: Problem,
    x: ArrayLike,
    u: ArrayLike,
    K: ArrayLike,
    trials: int | None = None,
    seed: int | None = None,
    open_loop: bool = False,
    perturbation: ArrayLike | None = None,
    threads: int | None = None,
) -> dict[str, Any]: ...
def paper_problem(name: str) -> dict[str, Any]: ...
def chain_reach(
    model: ChainModel,
    theta0: ArrayLike,
    target: ArrayLike | None = None,
    hand: ArrayLike | None = None,
    dt: float | None = None,
    horizon: int | None = None,
    r: float | None = None,
    hand_weight: float | None = None,
    terminal_velocity_weight: float | None = None,
    integrator: str | None = None,
    initial_control: float | None = None,
) -> dict[str, Any]: ...

@final
class MPC:
    def __new__(
        cls,
        problem: Problem,
        *,
        u_init: ArrayLike | None = None,
        method: str = "ilqr",
        max_iter: int | None = None,
        initial_max_iter: int | None = None,
        max_time: float | None = None,
        window: str | None = None,
        resolve_every: int | None = None,
        fill: Any = None,
        keep_gains: bool | None = None,
        options: dict[str, float] | None = None,
    ) -> Self: ...
    def step(self, x: ArrayLike, t: int) -> _F: ...
    def reset(self) -> None: ...
    @property
    def plan(self) -> dict[str, Any] | None: ...
    @property
    def last_step(self) -> dict[str, Any]: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...

def simulate_mpc(
    mpc: MPC,
    problem: Problem,
    trials: int | None = None,
    seed: int | None = None,
    perturbation: ArrayLike | None = None,
) -> dict[str, Any]: ...

# private: helpers for the package's tests (``_testing.reference_solve``), not
# part of the API
_testing: ModuleType
