"""Dynamics and costs written with ``jax.numpy``, with exact derivatives from JAX.

Needs JAX (``pip install 'ilqr[jax]'``, or ``pip install jax``); ``import ilqr``
alone never imports JAX, and ``import ilqr.jax`` works without it (constructing
anything then raises ImportError saying what to install)::

    import jax.numpy as jnp, ilqr, ilqr.jax

    def xdot(x, u):                       # the pendulum of ilqr.models.Pendulum
        return jnp.array([x[1], 9.8 * jnp.sin(x[0]) - 0.01 * x[1] + u[0]])

    dynamics = ilqr.jax.ContinuousDynamics(xdot, state_dim=2, control_dim=1)
    problem = ilqr.problems.pendulum_swing_up(dynamics=dynamics)
    result = ilqr.solve(problem)

The three constructors return the library's own classes (``ilqr.ContinuousDynamics``,
``ilqr.DiscreteDynamics``, ``ilqr.Cost``), so what they make works wherever those
do (every method, :func:`ilqr.solve_many` with threads, :func:`ilqr.simulate`,
:class:`ilqr.MPC`); they are functions, not classes (``isinstance`` against
``ilqr.ContinuousDynamics``, not ``ilqr.jax.ContinuousDynamics``).

- The dynamics' ``f`` is ``jax.jit``-compiled; each line-search trial's
  closed loop (the control law, the clamp onto the bounds and the problem's
  integrator, knot after knot) is one compiled ``jax.lax.scan``, one call per
  trial (``rollout=`` of the underlying classes); ``f`` itself is called per
  knot only by open-loop rollouts (the initial controls', ``simulate``). A
  cost's ``running`` and ``terminal`` are compiled, and after such a trial
  its whole cost is one call (``total=``, the running terms ``vmap``-ed).
- The Jacobians of ``f`` are ``jax.jacfwd``, the cost's gradient and Hessian
  ``jax.grad`` / ``jax.hessian``, ``jax.vmap``-ed over the knots and jit-compiled:
  one call per linearisation for the whole trajectory (``vectorized=True`` of
  the underlying classes). The second-order dynamics terms of ``method="ddp"``
  are the binding's finite differences of that vectorized Jacobian.
- Each compiled function is compiled on its first call with arrays of a new
  shape (the first solve of a horizon pays for compilation: about a second,
  against a few for trajax's whole solve); the vectorized derivatives get
  their rows padded to a power of two, so methods that differentiate growing
  sets of knots (``ode``) compile them a few times, not once per set.
- Time-dependent functions: ``running(x, u, k)`` (a third positional parameter
  without a default, as for :class:`ilqr.Cost`) gets the step index ``k``, an
  integer (traced: the functions are not re-compiled for each ``k``); so does a
  discrete ``f(x, u, k)`` where ``ilqr.DiscreteDynamics`` takes one (its
  Jacobians are then one call per knot: the vectorized Jacobian callable has no
  step index), and with an ``ilqr`` whose ``DiscreteDynamics`` calls ``f`` with
  two arguments TypeError says so. Continuous dynamics are ``f(x, u)``.

**Speed**: one JAX call per linearisation (the derivatives) and one per
line-search trial (the rollout), each a dispatch of some 10-30 microseconds
however small the function: on trajax's acrobot test (N = 50, 40 iterations)
faster than trajax's own jit-compiled iLQR, on the pendulum swing-up (N = 200)
about 8x the built-in model (``benches/peers/TRAJAX.md``). Where the model is
written with numpy operations, :mod:`ilqr.numba` runs it without Python calls;
a quadratic objective is fastest as the built-in ``ilqr.QuadraticCost`` (an
``ilqr.jax.Cost`` gives a trial's cost in one call, ``total=`` of
``ilqr.Cost``, but ``running`` is called per knot by open-loop rollouts). Functions indexing
arrays by the step index need JAX arrays (``jnp.asarray(table)[k]``: ``k`` is
traced); time-dependent dynamics ``f(x, u, k)`` are called per knot (no
rollout).

**float64**: importing ``ilqr.jax`` (with JAX installed) sets
``jax.config.update("jax_enable_x64", True)`` for the whole process, because the
solver works in float64 (JAX's default float32 would make derivatives good to
1e-7 at best); constructing with it turned off again raises RuntimeError.

Pickling (``pickle``, ``copy``, multiprocessing, :mod:`ilqr.dask`): the objects
pickle as the user's functions and dimensions and are re-compiled where they
are unpickled, so the functions must pickle (module-level functions do,
lambdas and closures only with cloudpickle).
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any, Callable

import numpy as np

from . import _ilqr
from ._problem import Problem

__all__ = ["ContinuousDynamics", "Cost", "DiscreteDynamics", "solve"]


def _import_jax() -> tuple[Any, Any, ImportError | None]:
    """``jax`` and ``jax.numpy`` with float64 enabled, or the ImportError that
    construction re-raises (JAX not installed)."""
    try:
        jax = importlib.import_module("jax")
        jnp = importlib.import_module("jax.numpy")
    except ImportError as exc:
        return None, None, exc
    jax.config.update("jax_enable_x64", True)
    return jax, jnp, None


_jax, _jnp, _import_error = _import_jax()


def _require_jax(what: str) -> Any:
    """The ``jax`` module, float64 enabled; ImportError saying what to install."""
    if _jax is None:
        raise ImportError(
            f"ilqr.jax.{what} needs JAX: pip install 'ilqr[jax]' (or pip install jax)",
            name="jax",
        ) from _import_error
    if not _jax.config.jax_enable_x64:
        raise RuntimeError(
            f"ilqr.jax.{what}: jax_enable_x64 is off (import ilqr.jax turns it on; it was "
            "turned off since): the solver needs float64, "
            'jax.config.update("jax_enable_x64", True)'
        )
    return _jax


def _check_function(fn: Any, what: str) -> None:
    if not callable(fn):
        raise TypeError(f"{what} must be callable, got {type(fn).__name__}")


def _takes_step(fn: Callable[..., Any], fixed: int = 2) -> bool:
    """Whether ``fn`` takes the step index: the rule of ``ilqr.Cost`` (its
    signature requires more than ``fixed`` positional arguments — ``x, u``, and
    ``params`` for dynamics with parameters —, i.e. positional parameters
    without a default; an unreadable signature says no)."""
    try:
        parameters = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return False
    positional = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    required = [p for p in parameters if p.kind in positional and p.default is p.empty]
    return len(required) > fixed


def _dim(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{what} must be an integer, got {type(value).__name__}")
    if value < 1:
        raise ValueError(f"{what} must be at least 1, got {value}")
    return int(value)


def _scalar(fn: Callable[..., Any], what: str) -> Callable[..., Any]:
    """``fn`` with its result as a 0-d array: a result of one element of any
    shape is accepted, others raise ValueError (when traced) naming ``what``."""

    def scalar(*args: Any) -> Any:
        r = _jnp.asarray(fn(*args))
        if r.size != 1:
            raise ValueError(f"{what} must return a scalar, got an array of shape {r.shape}")
        return _jnp.reshape(r, ())

    return scalar


def _array(a: Any) -> np.ndarray:
    # np.asarray of a JAX array on the CPU: its buffer, no copy (and float() of a
    # 0-d JAX array takes twice as long as float() of this)
    return np.asarray(a, dtype=np.float64)


def _rows(
    fn: Callable[..., Any], *arrays: np.ndarray, extra: tuple[Any, ...] = ()
) -> list[np.ndarray]:
    """``fn`` of arrays of K rows (the vectorized derivatives) and then the
    arguments ``extra`` (not per row: the dynamics' parameters), called with
    the rows padded to the next power of two (repeating the last row) and its
    results cut back to K rows: each compiled function is compiled once per
    shape, and the methods that differentiate growing sets of knots (``ode``:
    6, 12, 18, ... rows) would otherwise compile it hundreds of times in a
    solve."""
    k = len(arrays[0])
    padded = 1 << max(k - 1, 0).bit_length()
    if padded != k:
        arrays = tuple(np.concatenate([a, np.repeat(a[-1:], padded - k, axis=0)]) for a in arrays)
    leaves = _jax.tree_util.tree_leaves(fn(*arrays, *extra))
    return [_array(leaf)[:k] for leaf in leaves] if padded != k else [_array(a) for a in leaves]


#: The solver's clamp onto a finite bound: within this (relative) of it is on it
_ROUNDING = 4.0 * np.finfo(np.float64).eps
#: Runge-Kutta 4's stage offsets and weights, as the core's integrator has them
_RK4_C = (0.0, 0.5, 0.5, 1.0)
_RK4_W = (1.0 / 6.0, 2.0 / 6.0, 2.0 / 6.0, 1.0 / 6.0)


def _step(f: Callable[..., Any], x: Any, u: Any, dt: Any, integrator: str, nq: int) -> Any:
    """One step of ``f`` (``f(x, u)``) as the core's integrator named
    ``integrator`` takes it (``"discrete"``: ``f`` itself), traceable."""
    jnp = _jnp
    if integrator == "discrete":
        return f(x, u)
    if integrator == "euler":
        return x + dt * f(x, u)
    if integrator == "rk4":
        nxt, stage = x, x
        for i in range(4):
            kk = f(stage, u)
            nxt = nxt + dt * _RK4_W[i] * kk
            if i < 3:
                stage = x + _RK4_C[i + 1] * dt * kk
        return nxt
    if integrator == "semi-implicit-euler":
        xd = f(x, u)
        rest = x[nq:] + dt * xd[nq:]
        return jnp.concatenate([x[:nq] + dt * rest[:nq], rest])
    raise ValueError(f"integrator: unknown {integrator!r}")


class _ParamDerivatives:
    """The exact derivatives of a JAX ``f(x, u, params[, k])``'s discretised
    step ``F`` with respect to its parameters, contracted as the sensitivities
    need them (``param_derivatives=`` of the library's classes; the Rust side
    calls :meth:`vjp` and :meth:`jvp` with every knot at once):

    - ``vjp``: ``sum_k w[k] . d_p F_k + lam[k] . d_p (dF_k/dx ax[k] + dF_k/du au[k])``;
    - ``jvp``: for the tangent ``dp``, ``c[k] = d_p F_k dp`` and
      ``(q[k], r[k]) = d_p (dF_k/d(x, u)^T lam[k]) dp``.

    ``lam`` and ``w`` are the costates and the adjoint's weights of the knot
    after each step. Pickles as the user function."""

    def __init__(self, f: Callable[..., Any], time_indexed: bool) -> None:
        jax = _require_jax("ContinuousDynamics")
        self.user_f, self.time_indexed = f, time_indexed
        statics = ("integrator", "nq")

        def stepper(p: Any, k: Any, dt: Any, integrator: str, nq: int) -> Any:
            def fk(x: Any, u: Any) -> Any:
                return f(x, u, p, k) if time_indexed else f(x, u, p)

            return lambda x, u: _step(fk, x, u, dt, integrator, nq)

        def vjp(p: Any, xs: Any, us: Any, ks: Any, lam: Any, w: Any, ax: Any, au: Any,
                dt: Any, *, integrator: str, nq: int) -> Any:  # fmt: skip
            def total(p: Any) -> Any:
                def knot(x: Any, u: Any, k: Any, lk: Any, wk: Any, a: Any, b: Any) -> Any:
                    y, dy = jax.jvp(stepper(p, k, dt, integrator, nq), (x, u), (a, b))
                    return wk @ y + lk @ dy

                return _jnp.sum(jax.vmap(knot)(xs, us, ks, lam, w, ax, au))

            return jax.grad(total)(p)

        def jvp(p: Any, dp: Any, xs: Any, us: Any, ks: Any, lam: Any, dt: Any,
                *, integrator: str, nq: int) -> Any:  # fmt: skip
            def knot(x: Any, u: Any, k: Any, lk: Any) -> Any:
                def parts(p: Any) -> Any:
                    y, pullback = jax.vjp(stepper(p, k, dt, integrator, nq), x, u)
                    q, r = pullback(lk)
                    return y, q, r

                return jax.jvp(parts, (p,), (dp,))[1]

            return jax.vmap(knot)(xs, us, ks, lam)

        self._vjp = jax.jit(vjp, static_argnames=statics)
        self._jvp = jax.jit(jvp, static_argnames=statics)

    def vjp(
        self, xs: np.ndarray, us: np.ndarray, lam: np.ndarray, w: np.ndarray,
        ax: np.ndarray, au: np.ndarray, params: np.ndarray, *,
        dt: float, integrator: str, nq: int,
    ) -> np.ndarray:  # fmt: skip
        ks = np.arange(len(us))
        return _array(
            self._vjp(params, xs, us, ks, lam, w, ax, au, dt, integrator=integrator, nq=nq)
        )

    def jvp(
        self, xs: np.ndarray, us: np.ndarray, lam: np.ndarray, params: np.ndarray,
        dp: np.ndarray, *, dt: float, integrator: str, nq: int,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        ks = np.arange(len(us))
        c, q, r = self._jvp(params, dp, xs, us, ks, lam, dt, integrator=integrator, nq=nq)
        return _array(c), _array(q), _array(r)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (type(self), (self.user_f, self.time_indexed))


def _closed_loop(f: Callable[..., Any]) -> Callable[..., Any]:
    """The closed-loop rollout of a line-search trial as one traceable
    function of the nominal (xs, us), the policy (feedforward, gains), the
    step alpha, the bounds and the time step: ``u[k] = clamp(us[k] + alpha
    feedforward[k] + gains[k] (x[k] - xs[k]))``, then ``x[k+1]`` the
    integrator's step of ``f`` (or ``f`` itself for discrete dynamics), under
    ``jax.lax.scan``; the arithmetic of the core's forward pass and
    integrators, in their order."""
    jnp, lax = _jnp, _jax.lax

    def clamp(v: Any, lo: Any, hi: Any) -> Any:
        on_lo = (v <= lo) | (jnp.isfinite(lo) & (v - lo <= _ROUNDING * jnp.abs(lo)))
        on_hi = (v >= hi) | (jnp.isfinite(hi) & (hi - v <= _ROUNDING * jnp.abs(hi)))
        return jnp.where(on_lo, lo, jnp.where(on_hi, hi, v))

    def step(x: Any, u: Any, dt: Any, integrator: str, nq: int) -> Any:
        return _step(f, x, u, dt, integrator, nq)

    def rollout(
        x0: Any, xs: Any, us: Any, ff: Any, gains: Any, alpha: Any, lo: Any, hi: Any, dt: Any,
        *, integrator: str, nq: int, bounded: bool,
    ) -> tuple[Any, Any]:  # fmt: skip
        def knot(x: Any, nominal: tuple[Any, ...]) -> tuple[Any, tuple[Any, Any]]:
            xb, ub, fk, gk = nominal
            u = ub + alpha * fk + gk @ (x - xb)
            if bounded:
                u = clamp(u, lo, hi)
            nxt = step(x, u, dt, integrator, nq)
            return nxt, (nxt, u)

        _, (states, controls) = lax.scan(knot, x0, (xs[:-1], us, ff, gains))
        return jnp.concatenate([x0[None], states]), controls

    return rollout


class _DynamicsFunctions:
    """The compiled ``f`` of a user function and its Jacobians, as the methods
    that ``ilqr.ContinuousDynamics`` / ``ilqr.DiscreteDynamics`` call: ``f`` and
    the vectorized ``jacobian`` (all knots at once), or for a time-dependent
    ``f(x, u, k)`` ``f_k`` and the per-knot ``jacobian_k`` (the vectorized
    Jacobian callable of the classes has no step index). With ``params`` (the
    number of parameters ``p``), ``f(x, u, params)`` and its Jacobians take
    them as their third argument, and there is no rollout (the classes' rollout
    takes no parameters). Pickles as the user function (compiled again when
    unpickled)."""

    def __init__(
        self, f: Callable[..., Any], n: int, m: int, what: str, p: int | None = None
    ) -> None:
        jax = _require_jax(what)
        self.user_f, self.n, self.m, self.what, self.p = f, n, m, what, p
        self.time_indexed = _takes_step(f, 2 if p is None else 3)
        self._f = jax.jit(f)
        self._rollout: Any = None  # compiled at the first line search
        jacobian = jax.jacfwd(f, argnums=(0, 1))
        rows = jax.vmap(jacobian, in_axes=(0, 0) if p is None else (0, 0, None))
        self._jacobian = jax.jit(jacobian if self.time_indexed else rows)
        # the shape of f(x, u), abstractly (no compilation): a wrong one is an
        # error now, not a confusing Jacobian shape at the first solve
        args = [jax.ShapeDtypeStruct((n,), np.float64), jax.ShapeDtypeStruct((m,), np.float64)]
        if p is not None:
            args.append(jax.ShapeDtypeStruct((p,), np.float64))
        if self.time_indexed:
            args.append(jax.ShapeDtypeStruct((), np.int64))
        shape = tuple(jax.eval_shape(f, *args).shape)
        if shape != (n,):
            call = "f(x, u, " + ("params, " if p is not None else "") + "k)"
            call = call if self.time_indexed else call.replace(", k)", ")")
            raise ValueError(
                f"ilqr.jax.{what}: {call} returns an array of shape {shape}, "
                f"expected ({n},) (state_dim)"
            )

    def f(self, x: np.ndarray, u: np.ndarray, *params: np.ndarray) -> np.ndarray:
        return _array(self._f(x, u, *params))

    def rollout(
        self,
        x0: np.ndarray,
        xs: np.ndarray,
        us: np.ndarray,
        feedforward: np.ndarray,
        gains: np.ndarray,
        alpha: float,
        lower: np.ndarray | None,
        upper: np.ndarray | None,
        *,
        first: int = 0,
        dt: float | None = None,
        integrator: str | None = None,
        nq: int = 0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The closed loop of a line-search trial, every knot in one JAX call
        (``rollout=`` of the library's classes)."""
        if self._rollout is None:
            self._rollout = _jax.jit(
                _closed_loop(self.user_f), static_argnames=("integrator", "nq", "bounded")
            )
        bounded = lower is not None
        lo = lower if bounded else np.zeros(self.m)
        hi = upper if bounded else np.zeros(self.m)
        step = 1.0 if dt is None else dt
        x, u = self._rollout(
            x0, xs, us, feedforward, gains, alpha, lo, hi, step,
            integrator=integrator or "discrete", nq=nq, bounded=bounded,
        )  # fmt: skip
        return _array(x), _array(u)

    def jacobian(
        self, xs: np.ndarray, us: np.ndarray, *params: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        a, b = _rows(self._jacobian, xs, us, extra=params)
        return a, b

    def f_k(self, x: np.ndarray, u: np.ndarray, k: int) -> np.ndarray:
        return _array(self._f(x, u, k))

    def jacobian_k(self, x: np.ndarray, u: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        a, b = self._jacobian(x, u, k)
        return _array(a), _array(b)

    # with parameters: the class reads the step index from these signatures
    def f_pk(self, x: np.ndarray, u: np.ndarray, p: np.ndarray, k: int) -> np.ndarray:
        return _array(self._f(x, u, p, k))

    def jacobian_pk(
        self, x: np.ndarray, u: np.ndarray, p: np.ndarray, k: int
    ) -> tuple[np.ndarray, np.ndarray]:
        a, b = self._jacobian(x, u, p, k)
        return _array(a), _array(b)

    def arguments(self) -> dict[str, Any]:
        """The arguments of the library's class after ``f, n, m``."""
        if self.p is not None:
            exact = _ParamDerivatives(self.user_f, self.time_indexed)
            if self.time_indexed:
                return dict(
                    f=self.f_pk, jacobian=self.jacobian_pk, vectorized=False,
                    param_derivatives=exact,
                )  # fmt: skip
            return dict(f=self.f, jacobian=self.jacobian, vectorized=True, param_derivatives=exact)
        if self.time_indexed:
            return dict(f=self.f_k, jacobian=self.jacobian_k, vectorized=False)
        return dict(f=self.f, jacobian=self.jacobian, vectorized=True, rollout=self.rollout)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (type(self), (self.user_f, self.n, self.m, self.what, self.p))


def _dynamics_functions(
    f: Callable[..., Any], state_dim: Any, control_dim: Any, what: str, params: Any = None
) -> _DynamicsFunctions:
    _require_jax(what)
    _check_function(f, "f")
    n, m = _dim(state_dim, "state_dim"), _dim(control_dim, "control_dim")
    # the number of parameters (the class checks their values)
    p = None if params is None else int(np.size(params))
    if _takes_step(f, 2 if p is None else 3):
        if what == "ContinuousDynamics":
            call = "f(x, u, k)" if p is None else "f(x, u, params, k)"
            plain = "f(x, u)" if p is None else "f(x, u, params)"
            raise TypeError(
                f"ilqr.jax.ContinuousDynamics: f takes a step index ({call}); continuous "
                f"dynamics are {plain} (time-dependent dynamics: ilqr.jax.DiscreteDynamics"
                + ("" if _discrete_steps_supported() else ", with a newer ilqr")
                + ")"
            )
        if not _discrete_steps_supported():
            raise TypeError(
                "ilqr.jax.DiscreteDynamics: f takes a step index (f(x, u, k)), which this "
                "version's ilqr.DiscreteDynamics does not support; write f(x, u) "
                "(time-dependent costs running(x, u, k) are supported)"
            )
    return _DynamicsFunctions(f, n, m, what, p)


_DISCRETE_STEPS: list[bool] = []


def _discrete_steps_supported() -> bool:
    """Whether this ``ilqr.DiscreteDynamics`` calls ``f(x, u, k)`` with the step
    index: tried once, by a one-step rollout of a one-state system (the classes
    before it call every ``f`` with two arguments)."""
    if not _DISCRETE_STEPS:

        def step(x: np.ndarray, u: np.ndarray, k: int) -> np.ndarray:
            return x

        probe: Any = step  # typed as the classes of this version take it
        problem = Problem(
            _ilqr.DiscreteDynamics(probe, 1, 1),
            _ilqr.QuadraticCost(Q=[0.0], R=[1.0], Qf=[0.0]),
            x0=[0.0],
            horizon=1,
        )
        try:
            problem.rollout(np.zeros((1, 1)))
        except TypeError:  # probe() called as probe(x, u)
            _DISCRETE_STEPS.append(False)
        else:
            _DISCRETE_STEPS.append(True)
    return _DISCRETE_STEPS[0]


def ContinuousDynamics(
    f: Callable[..., Any],
    state_dim: int,
    control_dim: int,
    nq: int | None = None,
    params: Any = None,
) -> _ilqr.ContinuousDynamics:
    """Continuous dynamics ``xdot = f(x, u)`` written with ``jax.numpy``: an
    ``ilqr.ContinuousDynamics`` whose ``f`` is ``f`` jit-compiled and whose
    Jacobians ``(df/dx, df/du)`` are ``jax.jacfwd`` of it, vectorized over all
    knots; the problem's ``dt`` and ``integrator`` discretise it. ``nq`` (the
    number of positions) is needed only by the semi-implicit Euler integrator.
    With ``params`` (a 1-D array), ``f(x, u, params)`` takes them as its third
    argument and ``ilqr.vjp`` differentiates with respect to them
    (``"dynamics.params"``); a line-search trial is then stepped knot by knot
    (no one-call rollout)."""
    fns = _dynamics_functions(f, state_dim, control_dim, "ContinuousDynamics", params)
    return _ilqr.ContinuousDynamics(
        state_dim=fns.n, control_dim=fns.m, nq=nq, params=params, **fns.arguments()
    )


def DiscreteDynamics(
    f: Callable[..., Any], state_dim: int, control_dim: int, params: Any = None
) -> _ilqr.DiscreteDynamics:
    """Discrete dynamics ``x_next = f(x, u)`` written with ``jax.numpy``: an
    ``ilqr.DiscreteDynamics`` whose ``f`` is ``f`` jit-compiled and whose
    Jacobians ``(A, B)`` are ``jax.jacfwd`` of it, vectorized over all knots.
    A time-dependent ``f(x, u, k)`` gets the step index (where
    ``ilqr.DiscreteDynamics`` supports it), its Jacobians one call per knot.
    ``params`` as for :func:`ContinuousDynamics` (``f(x, u, params[, k])``)."""
    fns = _dynamics_functions(f, state_dim, control_dim, "DiscreteDynamics", params)
    return _ilqr.DiscreteDynamics(
        state_dim=fns.n, control_dim=fns.m, params=params, **fns.arguments()
    )


class _CostFunctions:
    """The compiled running and terminal cost of user functions with their
    derivatives, as the methods ``ilqr.Cost`` calls (those of the running cost
    with the step index if ``running`` takes one); pickles as the user
    functions (compiled again when unpickled)."""

    def __init__(self, running: Callable[..., Any], terminal: Callable[..., Any]) -> None:
        jax = _require_jax("Cost")
        self.user_running, self.user_terminal = running, terminal
        self.time_indexed = _takes_step(running)
        run = _scalar(running, "running(x, u, k)" if self.time_indexed else "running(x, u)")
        end = _scalar(terminal, "terminal(x)")
        self._running = jax.jit(run)
        self._terminal = jax.jit(end)
        gradient, hessian = jax.grad(run, argnums=(0, 1)), jax.hessian(run, argnums=(0, 1))
        self._hessian = jax.jit(jax.vmap(hessian))
        self._terminal_hessian = jax.jit(jax.hessian(end))
        # the gradient and the Hessian in one call: the solver asks for the
        # Hessians right after the gradients at the same points, which then
        # come from this call's (one JAX dispatch instead of two)
        self._both = jax.jit(jax.vmap(lambda *a: (gradient(*a), hessian(*a))))
        self._terminal_both = jax.jit(lambda x: (jax.grad(end)(x), jax.hessian(end)(x)))
        self._hessian_at: tuple[Any, ...] | None = None  # (points, Hessians)
        self._terminal_hessian_at: tuple[Any, ...] | None = None
        # the whole trajectory's cost, the running terms vmap-ed over the knots
        if self.time_indexed:

            def total(xs: Any, us: Any, first: Any) -> Any:
                ks = first + _jnp.arange(us.shape[0])
                return _jnp.sum(jax.vmap(run)(xs[:-1], us, ks)) + end(xs[-1])
        else:

            def total(xs: Any, us: Any, first: Any) -> Any:
                return _jnp.sum(jax.vmap(run)(xs[:-1], us)) + end(xs[-1])

        self._total = jax.jit(total)

    # the running cost without, and with, the step index
    def running(self, x: np.ndarray, u: np.ndarray) -> float:
        return float(_array(self._running(x, u)))

    def _derivatives(self, *points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The gradients at ``points`` ((xs, us) or (xs, us, ks)), keeping the
        Hessians for :meth:`_hessians` at the same points."""
        gx, gu, hxx, _, hux, huu = _rows(self._both, *points)  # (gx, gu), ((xx, xu), (ux, uu))
        self._hessian_at = (tuple(np.array(p) for p in points), (hxx, huu, hux))
        return gx, gu

    def _hessians(self, *points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        kept = self._hessian_at
        if kept is not None and all(
            np.array_equal(p, q) for p, q in zip(kept[0], points, strict=True)
        ):
            hessians: tuple[np.ndarray, np.ndarray, np.ndarray] = kept[1]
            return hessians
        hxx, _, hux, huu = _rows(self._hessian, *points)  # ((xx, xu), (ux, uu))
        return hxx, huu, hux

    def gradient(self, xs: np.ndarray, us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._derivatives(xs, us)

    def hessian(self, xs: np.ndarray, us: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._hessians(xs, us)

    def running_k(self, x: np.ndarray, u: np.ndarray, k: int) -> float:
        return float(_array(self._running(x, u, k)))

    def gradient_k(
        self, xs: np.ndarray, us: np.ndarray, ks: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        return self._derivatives(xs, us, ks)

    def hessian_k(
        self, xs: np.ndarray, us: np.ndarray, ks: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._hessians(xs, us, ks)

    def terminal(self, x: np.ndarray) -> float:
        return float(_array(self._terminal(x)))

    def total(self, xs: np.ndarray, us: np.ndarray, first: int) -> float:
        return float(_array(self._total(xs, us, first)))

    def terminal_gradient(self, x: np.ndarray) -> np.ndarray:
        g, h = self._terminal_both(x)
        self._terminal_hessian_at = (np.array(x), _array(h))
        return _array(g)

    def terminal_hessian(self, x: np.ndarray) -> np.ndarray:
        kept = self._terminal_hessian_at
        if kept is not None and np.array_equal(kept[0], x):
            hessian: np.ndarray = kept[1]
            return hessian
        return _array(self._terminal_hessian(x))

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (type(self), (self.user_running, self.user_terminal))


def Cost(running: Callable[..., Any], terminal: Callable[..., Any]) -> _ilqr.Cost:
    """A cost written with ``jax.numpy``: ``running(x, u)`` or ``running(x, u, k)``
    (the whole running term of step ``k``, including any ``dt`` weight) and
    ``terminal(x)``, each returning a scalar. An ``ilqr.Cost`` whose ``running``
    and ``terminal`` are the functions jit-compiled, and whose gradients and
    Hessians are ``jax.grad`` / ``jax.hessian`` of them, those of the running
    cost vectorized over all knots (one call of each per linearisation)."""
    _require_jax("Cost")
    _check_function(running, "running")
    _check_function(terminal, "terminal")
    fns = _CostFunctions(running, terminal)
    if fns.time_indexed:
        return _ilqr.Cost(
            fns.running_k,
            fns.terminal,
            gradient=fns.gradient_k,
            hessian=fns.hessian_k,
            terminal_gradient=fns.terminal_gradient,
            terminal_hessian=fns.terminal_hessian,
            vectorized=True,
            total=fns.total,
        )
    return _ilqr.Cost(
        fns.running,
        fns.terminal,
        gradient=fns.gradient,
        hessian=fns.hessian,
        terminal_gradient=fns.terminal_gradient,
        terminal_hessian=fns.terminal_hessian,
        vectorized=True,
        total=fns.total,
    )


def solve(
    build: Callable[[dict[str, np.ndarray]], Problem], params: dict[str, Any], **options: Any
) -> tuple[Any, Any, Any]:
    """The optimal movement as a differentiable JAX function of a problem's
    parameters: ``build(values)`` makes an ``ilqr.Problem`` from a dict of
    parameter values (numpy arrays) named as :func:`ilqr.vjp` names them
    (``"x0"``, ``"cost.R"``, ``"dynamics.B"``, ``"dynamics.mass"``, ...), and
    ``solve(build, params)`` returns ``(x, u, cost)`` of ``ilqr.solve`` of
    ``build(params)`` (``options`` passed on) as JAX arrays, whose reverse-mode
    derivatives (``jax.grad``, ``jax.vjp``) with respect to ``params`` are
    :func:`ilqr.vjp`'s: one LQ solve of the expansion at the solution, by the
    implicit function theorem (a ``jax.custom_vjp``).

    The derivatives are those of a converged solution (its controls on a bound
    held there): differentiating a solve that did not converge raises
    ``ValueError``, as does a parameter name the problem does not have. The
    solver runs in Rust on concrete values, so call it, and ``jax.grad`` of a
    loss of it, outside ``jax.jit`` (under ``jit`` it raises TypeError).

    >>> import jax, jax.numpy as jnp, numpy as np, ilqr, ilqr.jax
    >>> def build(p):  # x[k+1] = x + u, cost ½ sum u^2 + ½ x_N^2: J* = x0^2 / 6
    ...     cost = ilqr.QuadraticCost(Q=[0.0], R=[1.0], Qf=[1.0], dt=1.0)
    ...     return ilqr.Problem(ilqr.LinearDynamics([[1.0]], [[1.0]]), cost,
    ...                         x0=p["x0"], horizon=2)
    >>> grad = jax.grad(lambda p: ilqr.jax.solve(build, p)[2])({"x0": jnp.array([3.0])})
    >>> bool(np.isclose(grad["x0"][0], 1.0))  # dJ*/dx0 = x0 / 3
    True
    """
    jax = _require_jax("solve")
    from ._sensitivity import parameters, vjp
    from ._solve import solve as solve_problem

    if not isinstance(params, dict) or not all(isinstance(k, str) for k in params):
        raise TypeError(
            "params must be a dict of parameter names (as ilqr.vjp names them) to arrays, "
            f"got {type(params).__name__}"
        )
    shapes = {k: np.shape(v) for k, v in params.items()}
    kept: list[Any] = []  # the problem and result of the forward pass

    def forward(values: dict[str, Any]) -> tuple[Any, Any, Any]:
        if any(isinstance(v, _jax.core.Tracer) for v in values.values()):
            raise TypeError(
                "ilqr.jax.solve runs the solver in Rust on concrete values: call it (and "
                "jax.grad of a loss of it) outside jax.jit"
            )
        problem = build({k: np.asarray(v, dtype=np.float64) for k, v in values.items()})
        result = solve_problem(problem, **options)
        kept[:] = [problem, result]
        return (_jnp.asarray(result.x), _jnp.asarray(result.u), _jnp.asarray(result.cost))

    run: Any = jax.custom_vjp(forward)

    def run_forward(values: dict[str, Any]) -> tuple[tuple[Any, Any, Any], None]:
        return forward(values), None

    def run_backward(_: None, cotangents: tuple[Any, Any, Any]) -> tuple[dict[str, Any]]:
        problem, result = kept
        x_bar, u_bar, cost_bar = (np.asarray(c, dtype=np.float64) for c in cotangents)
        names = parameters(problem)
        unknown = sorted(set(shapes) - set(names))
        if unknown:
            raise ValueError(
                f"params: the problem has no parameter {', '.join(map(repr, unknown))}; "
                f"its parameters are {', '.join(map(repr, sorted(names)))}"
            )
        grads = vjp(
            problem, result, x_bar=x_bar, u_bar=u_bar, cost_bar=float(cost_bar), params=list(shapes)
        )
        return ({k: _jnp.reshape(_jnp.asarray(grads[k]), shapes[k]) for k in shapes},)

    run.defvjp(run_forward, run_backward)
    x, u, cost = run(params)
    return x, u, cost
