"""Type stubs of the compiled module ``ilqr._ilqr``."""

from types import ModuleType
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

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

_F = NDArray[np.float64]

class LinearDynamics:
    def __init__(self, A: ArrayLike, B: ArrayLike, c: ArrayLike | None = None) -> None: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...
    @property
    def steps(self) -> int: ...

class DiscreteDynamics:
    def __init__(
        self,
        f: Callable[[_F, _F], ArrayLike],
        state_dim: int,
        control_dim: int,
        jacobian: Callable[[_F, _F], tuple[ArrayLike, ArrayLike]] | None = None,
    ) -> None: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...

class ContinuousDynamics:
    def __init__(
        self,
        f: Callable[[_F, _F], ArrayLike],
        state_dim: int,
        control_dim: int,
        jacobian: Callable[[_F, _F], tuple[ArrayLike, ArrayLike]] | None = None,
        nq: int | None = None,
    ) -> None: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...

class QuadraticCost:
    def __init__(
        self,
        Q: ArrayLike,
        R: ArrayLike,
        Qf: ArrayLike,
        x_target: ArrayLike | None = None,
        dt: float | None = None,
    ) -> None: ...
    @property
    def Q(self) -> _F: ...
    @property
    def R(self) -> _F: ...
    @property
    def Qf(self) -> _F: ...
    @property
    def x_target(self) -> _F: ...
    @property
    def dt(self) -> float | None: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...

class Cost:
    def __init__(
        self, running: Callable[[_F, _F], float], terminal: Callable[[_F], float]
    ) -> None: ...

class Pendulum:
    def __init__(self, **params: Any) -> None: ...
    @property
    def params(self) -> dict[str, Any]: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...

class TorqueArm:
    def __init__(self, **params: Any) -> None: ...
    @property
    def params(self) -> dict[str, Any]: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...

class MuscleArm:
    def __init__(self, **params: Any) -> None: ...
    @property
    def params(self) -> dict[str, Any]: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def control_dim(self) -> int: ...

def solve(
    dynamics: Any,
    objective: Any,
    x0: ArrayLike,
    horizon: int,
    dt: float | None = None,
    integrator: str | None = None,
    bounds: tuple[Any, Any] | None = None,
    u_init: ArrayLike | None = None,
    method: str = "ilqr",
    max_iter: int | None = None,
    tol: float | None = None,
    callback: Callable[[dict[str, Any]], Any] | None = None,
    verbose: bool = False,
    options: dict[str, float] | None = None,
    initial_control: ArrayLike | None = None,
) -> dict[str, Any]: ...
def rollout(
    u: ArrayLike,
    dynamics: Any,
    objective: Any,
    x0: ArrayLike,
    horizon: int,
    dt: float | None = None,
    integrator: str | None = None,
    bounds: tuple[Any, Any] | None = None,
) -> tuple[_F, float]: ...
def total_cost(
    x: ArrayLike,
    u: ArrayLike,
    dynamics: Any,
    objective: Any,
    x0: ArrayLike,
    horizon: int,
    dt: float | None = None,
    integrator: str | None = None,
    bounds: tuple[Any, Any] | None = None,
) -> float: ...
def paper_problem(name: str) -> dict[str, Any]: ...

# private: helpers for the package's tests (``_testing.reference_solve``), not
# part of the API
_testing: ModuleType
