"""``ilqr.solve_many`` and ``ilqr.random_initial_controls``: many solves at once."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from . import _ilqr
from ._problem import Problem
from ._result import MultiStartResult, OptimizeResult


def random_initial_controls(
    problem: Problem,
    count: int,
    seed: int = 0,
    range: tuple[float, float] | None = None,
) -> np.ndarray:
    """``count`` seeded random initial control sequences, shape (count, N, m).

    Each value is drawn i.i.d. uniform per control and time step: within the
    problem's bounds, or within ``range = (lo, hi)`` for every control if given
    (a solve clamps them into the bounds). Sequence ``i`` comes from a
    splitmix64 generator seeded with ``seed + i``, so the first ``c`` sequences
    of a larger ``count`` are the same, and a seed gives the same values on
    every platform and in Rust (``ilqr_core::random_initial_controls``).

    Raises ValueError if a control has no finite bounds and no ``range`` is
    given, or if ``range`` is not finite with ``lo <= hi``.

    >>> import ilqr
    >>> p = ilqr.problems.muscle_arm_reach()
    >>> ilqr.random_initial_controls(p, 8, seed=1).shape
    (8, 50, 6)
    """
    if not isinstance(problem, Problem):
        raise TypeError(f"problem: expected ilqr.Problem, got {type(problem).__name__}")
    return _ilqr.random_initial_controls(problem, count, seed=seed, range=range)


def _jobs(
    problems: Problem | Sequence[Problem], u_inits: Any
) -> tuple[list[Problem], list[tuple[int, Any]]]:
    """The problems and the jobs ``(problem index, u_init or None)`` of a
    batch, as :func:`solve_many` reads its arguments (also ``ilqr.dask``'s)."""
    jobs: list[tuple[int, Any]]
    if isinstance(problems, Problem):
        if u_inits is None:
            raise TypeError(
                "u_inits: needed to solve one problem many times (e.g. "
                "ilqr.random_initial_controls(problem, count, seed)); to solve many "
                "problems pass a list of problems"
            )
        if isinstance(u_inits, np.ndarray) and u_inits.ndim < 2:
            raise ValueError(
                f"u_inits: expected an array (S, N, m) or a sequence of (N, m) arrays, "
                f"got shape {u_inits.shape}"
            )
        jobs = [(0, u) for u in u_inits]
        plist = [problems]
    else:
        plist = list(problems)
        for i, p in enumerate(plist):
            if not isinstance(p, Problem):
                raise TypeError(f"problems[{i}]: expected ilqr.Problem, got {type(p).__name__}")
        if u_inits is None:
            jobs = [(i, None) for i in range(len(plist))]
        else:
            starts = list(u_inits)
            if len(starts) != len(plist):
                raise ValueError(
                    f"u_inits: expected one entry per problem ({len(plist)}), got {len(starts)}"
                )
            jobs = list(enumerate(starts))
    return plist, jobs


def solve_many(
    problems: Problem | Sequence[Problem],
    u_inits: Any = None,
    method: str = "ilqr",
    max_iter: int | None = None,
    tol: float | None = None,
    threads: int | None = None,
    callback: Callable[[dict[str, Any]], Any] | None = None,
    verbose: bool | int = False,
    **options: float,
) -> MultiStartResult:
    """Solve many problems, or one problem from many starts, in parallel.

    - ``solve_many(problem, u_inits)``: one :class:`Problem` from every initial
      control sequence of ``u_inits`` (an array (S, N, m), or a sequence of S
      arrays (N, m), such as :func:`random_initial_controls` returns);
    - ``solve_many([p1, p2, ...])``: many problems (a parameter sweep), each
      from its own default start, or from ``u_inits[i]`` (a sequence of the
      same length, entries None for the default).

    ``method``, ``max_iter``, ``tol`` and the keyword options are those of
    :func:`ilqr.solve`, the same for every solve. ``threads`` is the number of
    threads (None: one per core; at most 4 per core, at least 256: more is a
    ValueError, not a pool that takes longer to start than it saves). Each
    solve runs on one thread with a solver of its own, so the results are
    exactly those of :func:`ilqr.solve` on each start, whatever the number
    of threads (only the ``time`` fields differ).
    ``max_time`` (a keyword option, seconds) limits each solve, as in
    :func:`ilqr.solve`.

    ``callback(record)`` is called after every iteration of every solve, with
    the record of :func:`ilqr.solve`'s callback and its ``job``: the index of
    the solve in the batch's order (calls from different jobs may
    interleave; each holds the GIL). A truthy return stops that solve
    (status ``"stopped"``); an exception stops every solve and is raised
    unchanged. ``verbose=True`` prints one summary line per solve as it ends
    (``job i: ...``, the line :func:`ilqr.solve` ends its log with) and a
    closing line for the batch (how many converged, the best cost and its
    job, the wall time); ``verbose=k`` also prints every k-th iteration of
    each solve, prefixed by its job. Lines are flushed as they are printed.

    Returns a :class:`MultiStartResult`: every result in the order given, the
    best, the sorted final costs, the fraction near the best.

    The GIL is released for the whole batch (Python callables of a problem
    attach for each call, so such problems gain little from threads); Ctrl-C
    stops every running solve within an iteration and raises
    KeyboardInterrupt. Every start is checked before any solve runs; an
    exception raised by a Python callable propagates unchanged (the first
    job's that raised).

    >>> import ilqr
    >>> p = ilqr.problems.muscle_arm_reach()
    >>> batch = ilqr.solve_many(p, ilqr.random_initial_controls(p, 4, seed=0))
    >>> len(batch.results), batch.best.success
    (4, True)
    """
    if not isinstance(method, str):
        raise TypeError(f"method: expected a string, got {type(method).__name__}")
    plist, jobs = _jobs(problems, u_inits)
    wall = time.perf_counter()
    raw = _ilqr.solve_many(
        plist,
        jobs,
        method=method,
        max_iter=max_iter,
        tol=tol,
        options=options,
        threads=threads,
        callback=callback,
        verbose=verbose,
    )
    return MultiStartResult([OptimizeResult(r) for r in raw], time=time.perf_counter() - wall)
