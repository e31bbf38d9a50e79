"""Your own model at the speed of a built-in one: functions compiled by numba.

The classes here take the same plain Python functions as
:class:`ilqr.ContinuousDynamics`, :class:`ilqr.DiscreteDynamics` and
:class:`ilqr.Cost` — ``f(x, u) -> xdot`` written with the numpy operations
numba supports — compile them once, at construction, into C functions, and
hand those to the solver, which calls them from Rust with no Python call and
without the GIL (so ``solve_many`` runs them on several threads, and other
Python threads run meanwhile). What is not given is finite-differenced in
Rust: the Jacobians of ``f`` without ``jacobian``, the cost's derivatives
without ``gradient`` / ``hessian``.

::

    import numpy as np, ilqr, ilqr.numba

    def pendulum(x, u):
        return np.array([x[1], -9.81 * np.sin(x[0]) + u[0]])

    dynamics = ilqr.numba.ContinuousDynamics(pendulum, state_dim=2, control_dim=1)
    cost = ilqr.QuadraticCost(Q=[0, 0], R=[1e-2], Qf=[10, 1], x_target=[np.pi, 0])
    problem = ilqr.Problem(dynamics, cost, x0=[0, 0], horizon=100, dt=0.02)
    result = ilqr.solve(problem)

The functions:

- dynamics: ``f(x, u)`` (or ``f(x, u, k)``, with the step index; for
  continuous dynamics ``k`` is constant within a step) returns an array of
  n values; ``jacobian(x, u)`` (same
  arguments) returns the pair ``(A, B)`` of shapes (n, n) and (n, m);
- cost: ``running(x, u)`` or ``running(x, u, k)`` and ``terminal(x)``
  return a float; ``gradient`` (the running cost's arguments) returns
  ``(l_x, l_u)``, ``hessian`` returns ``(l_xx, l_uu, l_ux)`` of shapes
  (n, n), (m, m), (m, n), ``terminal_gradient(x)`` an array of n values and
  ``terminal_hessian(x)`` one of (n, n) (all arrays, not None).

A function is compiled with numba's ``njit`` (an already ``numba.njit``-ed
function is taken as it is); one numba cannot compile raises
:class:`CompilationError` naming the function and numba's reason. If a
compiled function raises during a solve, the Python function is run at the
same arguments and its exception reaches the caller unchanged; a result of
the wrong length is a ``ValueError``-like model error naming the function;
NaN or inf ends the solve with status ``non_finite``, as for other models.

They pickle by their functions (module-level functions pickle; they are
compiled again when unpickled). numba is an optional dependency:
``pip install ilqr[numba]``.
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any, Callable

from . import _ilqr

__all__ = ["CompilationError", "ContinuousDynamics", "Cost", "DiscreteDynamics"]


class CompilationError(TypeError):
    """numba could not compile one of the functions given to :mod:`ilqr.numba`."""


def _numba() -> Any:
    try:
        numba = importlib.import_module("numba")
    except ImportError as e:
        raise ImportError(
            "ilqr.numba needs numba, which is not installed: pip install ilqr[numba] "
            "(or pip install numba)"
        ) from e
    return numba


# The C signature of every compiled wrapper (crates/ilqr-py/src/compiled.rs):
# int32(x*, n, u*, m, k, out1*, len1, out2*, len2, out3*, len3).
_SIGNATURE: Any = None


def _signature(numba: Any) -> Any:
    global _SIGNATURE
    if _SIGNATURE is None:
        t = numba.types
        p = t.CPointer(t.float64)
        _SIGNATURE = t.int32(p, t.int64, p, t.int64, t.int64, p, t.int64, p, t.int64, p, t.int64)
    return _SIGNATURE


def _python_function(fn: Any) -> Callable[..., Any]:
    """The Python function behind ``fn`` (itself, or a numba dispatcher's)."""
    python: Callable[..., Any] = getattr(fn, "py_func", fn)
    return python


def _arity(fn: Any, what: str, allowed: tuple[int, ...], outputs: int) -> int:
    """The number of arguments among (x, u, k) that ``fn`` takes, one of
    ``allowed``, from the positional arguments it requires, of which the
    last ``outputs`` are output arrays (in place)."""
    try:
        params = inspect.signature(_python_function(fn)).parameters.values()
    except (TypeError, ValueError) as e:
        raise TypeError(f"{what}: cannot read the signature of {fn!r}: {e}") from e
    required = sum(
        1
        for p in params
        if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.default is p.empty
    )
    if required - outputs not in allowed:
        outs = [f"out{i + 1}" for i in range(outputs)]
        forms = " or ".join(f"{what}({', '.join([*('x', 'u', 'k')[:a], *outs])})" for a in allowed)
        raise TypeError(f"{what}: expected a function {forms}, got one of {required} arguments")
    return required - outputs


# The wrapper's source: the call, then each part of the result checked and
# written flat (in C order) into its output; a result that is not a tuple is
# one part. In place, the outputs are passed to the function, zero-filled.
_TEMPLATE = """
def wrapper(xp, n, up, m, k, o1, l1, o2, l2, o3, l3):
    x = carray(xp, (n,))
    u = carray(up, (m,))
{outputs}    try:
        r = fn({args})
    except Exception:
        return 1
{writes}    return 0
"""

_WRITE = """    p{i} = np.asarray({part})
    if p{i}.size != l{i}:
        return 2
    a{i} = carray(o{i}, (l{i},))
    for j, v in enumerate(p{i}.flat):
        a{i}[j] = v
"""

_OUTPUT = """    a{i} = carray(o{i}, {shape})
    a{i}[...] = 0.0
"""


def _compile(
    fn: Any, what: str, allowed: tuple[int, ...], shapes: tuple[str, ...], inplace: bool = False
) -> tuple[Any, ...]:
    """``fn`` compiled for :mod:`ilqr._ilqr`'s compiled classes: the tuple
    (numba ``CFunc``, rerun, name, takes_k, expected result). ``shapes``: the
    shapes of the parts of its result (as source, in ``n`` and ``m``)."""
    if not callable(fn):
        raise TypeError(f"{what}: expected a callable, got {type(fn).__name__}")
    numba = _numba()
    import numpy as np

    arity = _arity(fn, what, allowed, len(shapes) if inplace else 0)
    args = list(("x", "u", "k")[:arity])
    outs = [f"a{i + 1}" for i in range(len(shapes))]
    if inplace:
        name = f"{what}({', '.join([*args, *(f'out{i + 1}' for i in range(len(shapes)))])})"
        expected = "None, writing into its output arrays"
        outputs = "".join(_OUTPUT.format(i=i + 1, shape=sh) for i, sh in enumerate(shapes))
        writes = ""
        call = ", ".join(args + outs)
    else:
        name = f"{what}({', '.join(args)})"
        parts = [f"an array of shape {sh}" for sh in shapes]
        expected = parts[0] if len(parts) == 1 else f"a tuple ({', '.join(parts)})"
        if shapes == ("(1,)",):
            expected = "a float"
        outputs = ""
        writes = "".join(
            _WRITE.format(i=i + 1, part="r" if len(shapes) == 1 else f"r[{i}]")
            for i in range(len(shapes))
        )
        call = ", ".join(args)
    jitted = fn if isinstance(fn, numba.core.registry.CPUDispatcher) else numba.njit(fn)
    namespace: dict[str, Any] = {"carray": numba.carray, "np": np, "fn": jitted}
    exec(_TEMPLATE.format(outputs=outputs, args=call, writes=writes), namespace)
    python = _python_function(fn)
    label = getattr(python, "__qualname__", repr(fn))
    try:
        cfunc = numba.cfunc(_signature(numba), nopython=True)(namespace["wrapper"])
    except numba.core.errors.NumbaError as e:
        raise CompilationError(
            f"{what}: numba cannot compile {name} ({label}) for float64 arrays, "
            f"returning {expected}: {e}"
        ) from e

    def rerun(x: Any, u: Any, k: int) -> None:
        # the Python function called as the compiled one is, for its exception
        n, m = len(x), len(u)
        dims = {"n": n, "m": m}
        arrays = [np.zeros(eval(sh, {}, dims)) for sh in shapes] if inplace else []
        python(*(x, u, k)[:arity], *arrays)

    return (cfunc, rerun, name, arity == 3, expected)


def _optional(fn: Any, *spec: Any) -> tuple[Any, ...] | None:
    return None if fn is None else _compile(fn, *spec)


_VECTOR, _JACOBIAN = ("(n,)",), ("(n, n)", "(n, m)")
_SCALAR, _GRADIENT, _HESSIAN = ("(1,)",), ("(n,)", "(m,)"), ("(n, n)", "(m, m)", "(m, n)")
_MATRIX = ("(n, n)",)


class _ByArguments:
    """Pickles as its class called with the arguments it was made from:
    compiled again when unpickled."""

    _args: tuple[Any, ...]

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), self._args)


class DiscreteDynamics(_ByArguments, _ilqr.CompiledDiscreteDynamics):
    """Discrete dynamics ``x_next = f(x, u)`` (or ``f(x, u, k)``) compiled by
    numba, with an optional compiled ``jacobian`` returning ``(A, B)``
    (finite differences of ``f`` in Rust otherwise); with ``inplace=True``
    the functions write into output arrays instead, ``f(x, u, out)`` and
    ``jacobian(x, u, A, B)``. See :mod:`ilqr.numba`.

    >>> import numpy as np, ilqr, ilqr.numba
    >>> def f(x, u):
    ...     return np.array([x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]])
    >>> d = ilqr.numba.DiscreteDynamics(f, 2, 1)
    >>> d.state_dim, d.control_dim
    (2, 1)
    """

    def __new__(
        cls,
        f: Callable[..., Any],
        state_dim: int,
        control_dim: int,
        jacobian: Callable[..., Any] | None = None,
        inplace: bool = False,
    ) -> DiscreteDynamics:
        _check_inplace(inplace)
        self = super().__new__(
            cls,
            _compile(f, "f", (2, 3), _VECTOR, inplace),
            state_dim,
            control_dim,
            _optional(jacobian, "jacobian", (2, 3), _JACOBIAN, inplace),
        )
        self._args = (f, state_dim, control_dim, jacobian, inplace)
        return self

    def __repr__(self) -> str:
        return f"ilqr.numba.DiscreteDynamics(n={self.state_dim}, m={self.control_dim})"


class ContinuousDynamics(_ByArguments, _ilqr.CompiledContinuousDynamics):
    """Continuous dynamics ``xdot = f(x, u)`` (or ``f(x, u, k)``, constant
    within the step ``k``) compiled by numba, with an
    optional compiled ``jacobian`` returning ``(dF/dx, dF/du)`` (finite
    differences of ``f`` in Rust otherwise); with ``inplace=True`` the
    functions write into output arrays instead, ``f(x, u, xdot)`` and
    ``jacobian(x, u, fx, fu)``. The problem's ``dt`` and ``integrator``
    discretise it, and ``nq`` (the number of positions) is needed only by
    semi-implicit Euler. See :mod:`ilqr.numba`.

    >>> import numpy as np, ilqr, ilqr.numba
    >>> def pendulum(x, u):
    ...     return np.array([x[1], -9.81 * np.sin(x[0]) + u[0]])
    >>> problem = ilqr.Problem(ilqr.numba.ContinuousDynamics(pendulum, 2, 1),
    ...                        ilqr.QuadraticCost(Q=[0, 0], R=[1e-2], Qf=[10, 1],
    ...                                           x_target=[np.pi, 0]),
    ...                        x0=[0, 0], horizon=100, dt=0.02)
    >>> ilqr.solve(problem).success
    True
    """

    def __new__(
        cls,
        f: Callable[..., Any],
        state_dim: int,
        control_dim: int,
        jacobian: Callable[..., Any] | None = None,
        nq: int | None = None,
        inplace: bool = False,
    ) -> ContinuousDynamics:
        _check_inplace(inplace)
        self = super().__new__(
            cls,
            _compile(f, "f", (2, 3), _VECTOR, inplace),
            state_dim,
            control_dim,
            _optional(jacobian, "jacobian", (2, 3), _JACOBIAN, inplace),
            nq,
        )
        self._args = (f, state_dim, control_dim, jacobian, nq, inplace)
        return self

    def __repr__(self) -> str:
        return f"ilqr.numba.ContinuousDynamics(n={self.state_dim}, m={self.control_dim})"


class Cost(_ByArguments, _ilqr.CompiledCost):
    """A cost ``terminal(x[N]) + Σ running(x[k], u[k])`` (or ``running(x, u,
    k)``) compiled by numba, with optional compiled derivatives as
    :class:`ilqr.Cost` takes them (``gradient`` → ``(l_x, l_u)``, ``hessian``
    → ``(l_xx, l_uu, l_ux)``, ``terminal_gradient`` → ``V_x``,
    ``terminal_hessian`` → ``V_xx``); what is not given is finite-differenced
    in Rust. With ``inplace=True`` the derivatives write into output arrays
    instead (``gradient(x, u, l_x, l_u)``, ``hessian(x, u, l_xx, l_uu,
    l_ux)``, ``terminal_gradient(x, V_x)``, ``terminal_hessian(x, V_xx)``);
    ``running`` and ``terminal`` return a float either way. See
    :mod:`ilqr.numba`.

    >>> import numpy as np, ilqr.numba
    >>> def running(x, u):
    ...     return 0.5 * (x @ x + 0.1 * u @ u)
    >>> def terminal(x):
    ...     return 10.0 * (x @ x)
    >>> ilqr.numba.Cost(running, terminal).time_indexed
    False
    """

    def __new__(
        cls,
        running: Callable[..., Any],
        terminal: Callable[..., Any],
        gradient: Callable[..., Any] | None = None,
        hessian: Callable[..., Any] | None = None,
        terminal_gradient: Callable[..., Any] | None = None,
        terminal_hessian: Callable[..., Any] | None = None,
        inplace: bool = False,
    ) -> Cost:
        _check_inplace(inplace)
        path = (2, 3)
        self = super().__new__(
            cls,
            _compile(running, "running", path, _SCALAR),
            _compile(terminal, "terminal", (1,), _SCALAR),
            _optional(gradient, "gradient", path, _GRADIENT, inplace),
            _optional(hessian, "hessian", path, _HESSIAN, inplace),
            _optional(terminal_gradient, "terminal_gradient", (1,), _VECTOR, inplace),
            _optional(terminal_hessian, "terminal_hessian", (1,), _MATRIX, inplace),
        )
        self._args = (
            running,
            terminal,
            gradient,
            hessian,
            terminal_gradient,
            terminal_hessian,
            inplace,
        )
        return self

    def __repr__(self) -> str:
        names = ("gradient", "hessian", "terminal_gradient", "terminal_hessian")
        given = [name for name, fn in zip(names, self._args[2:6]) if fn is not None]
        return f"ilqr.numba.Cost({', '.join(['running', 'terminal', *given])})"


def _check_inplace(inplace: Any) -> None:
    if not isinstance(inplace, bool):
        raise TypeError(f"inplace: expected True or False, got {type(inplace).__name__}")
