"""``ilqr.dask.solve_many``: a batch of solves spread over a Dask cluster.

Needs ``dask.distributed`` (``pip install 'ilqr[dask]'``), and ``ilqr`` of the
same version on every worker; ``import ilqr`` alone never imports Dask.

The batch is cut into chunks of consecutive jobs; each chunk is one task,
:func:`ilqr.solve_many` on a worker, and the chunks' results are joined in
order. Each solve runs on one thread with a solver of its own, so the results
are exactly those of :func:`ilqr.solve_many` (and of :func:`ilqr.solve` on
each start) on the same inputs, wherever and in whatever order the tasks ran.

What travels to the workers is pickled: built-in models, costs and problems
by their values; a problem with Python callables by its callables (Dask's
serialization falls back to cloudpickle, which also takes lambdas and
closures, while plain pickle needs module-level functions).
"""

from __future__ import annotations

import functools
import importlib.util
import math
import time
import uuid
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import _batch, _ilqr
from ._problem import Problem
from ._result import MultiStartResult

if importlib.util.find_spec("distributed") is None:
    raise ImportError(
        "ilqr.dask needs dask.distributed: pip install 'ilqr[dask]' "
        "(or pip install 'dask[distributed]')",
        name="distributed",
    )
import distributed  # noqa: E402

__all__ = ["solve_many"]

#: Default number of chunks per worker thread of the cluster: a few, so that
#: a worker that drew quick solves takes another chunk while one with slow
#: solves is still busy.
CHUNKS_PER_THREAD = 8


def solve_many(
    client: Any,
    problems: Problem | Sequence[Problem],
    u_inits: Any = None,
    *,
    chunk_size: int | None = None,
    method: str = "ilqr",
    max_iter: int | None = None,
    tol: float | None = None,
    threads: int | None = 1,
    **options: float,
) -> MultiStartResult:
    """:func:`ilqr.solve_many` with the jobs spread over a Dask cluster.

    ``client`` is a ``distributed.Client``; ``problems``, ``u_inits``,
    ``method``, ``max_iter``, ``tol`` and the keyword options mean what they
    mean for :func:`ilqr.solve_many`, and the results are exactly the same
    (only the ``time`` fields differ), in the order of the jobs.

    ``chunk_size`` is the number of jobs per task (default: the jobs split
    into about eight tasks per worker thread of the cluster at the time of
    the call; give it for a cluster that is still scaling up). ``threads``
    is the number of threads of each task's :func:`ilqr.solve_many` (default
    1: one solve per Dask worker thread; the solves release the GIL, so a
    worker's threads run tasks in parallel).

    One problem solved from many starts is scattered to the cluster once;
    the problems of a sweep travel each in its own task. The options and
    problems are checked on the client before any task is sent, so a misspelt
    option fails at once. An exception raised in a task (a bad start, an
    exception from a Python callable of the problem) reaches the caller as
    itself, of the same type, the one of the first failing chunk in the
    order of the jobs; its indices (``u_inits[i]``, ``start i``) count from
    the chunk's first job, which a note on the exception names (Python 3.11+).

    Returns a :class:`ilqr.MultiStartResult` whose ``time`` is the wall time
    of the whole call.

    >>> import ilqr, ilqr.dask
    >>> from distributed import Client, LocalCluster
    >>> p = ilqr.problems.muscle_arm_reach()
    >>> starts = ilqr.random_initial_controls(p, 100, seed=0)
    >>> cluster = LocalCluster(n_workers=2, threads_per_worker=1)  # doctest: +SKIP
    >>> with cluster, Client(cluster) as client:  # doctest: +SKIP
    ...     batch = ilqr.dask.solve_many(client, p, starts)
    >>> bool((batch.costs == ilqr.solve_many(p, starts).costs).all())  # doctest: +SKIP
    True
    """
    wall = time.perf_counter()
    if not isinstance(method, str):
        raise TypeError(f"method: expected a string, got {type(method).__name__}")
    plist, jobs = _batch._jobs(problems, u_inits)
    # the options and every problem checked here, on an empty batch
    _ilqr.solve_many(
        plist,
        [],
        method=method,
        max_iter=max_iter,
        tol=tol,
        options=options,
        threads=threads,
    )
    size = _chunk_size(client, len(jobs), chunk_size)
    if not jobs:
        return MultiStartResult([], time=time.perf_counter() - wall)
    kwargs: dict[str, Any] = dict(options, method=method, max_iter=max_iter, tol=tol)
    task = functools.partial(_batch.solve_many, threads=threads, **kwargs)
    name = f"ilqr-solve_many-{uuid.uuid4().hex}"
    bounds = [(a, min(a + size, len(jobs))) for a in range(0, len(jobs), size)]
    futures: list[Any] = []
    try:
        if isinstance(problems, Problem):
            [problem] = client.scatter([problems], hash=False)
            for k, (a, b) in enumerate(bounds):
                if isinstance(u_inits, np.ndarray):
                    starts: Any = u_inits[a:b]
                else:
                    starts = [u for _, u in jobs[a:b]]
                futures.append(client.submit(task, problem, starts, key=f"{name}-{k}", pure=False))
        else:
            for k, (a, b) in enumerate(bounds):
                chunk = plist[a:b]
                starts = None if u_inits is None else [u for _, u in jobs[a:b]]
                futures.append(client.submit(task, chunk, starts, key=f"{name}-{k}", pure=False))
        _raise_first_error(client, futures, bounds)
        parts: list[MultiStartResult] = client.gather(futures)
    except BaseException:
        if futures:
            client.cancel(futures)
        raise
    results = [r for part in parts for r in part.results]
    return MultiStartResult(results, time=time.perf_counter() - wall)


def _chunk_size(client: Any, count: int, chunk_size: int | None) -> int:
    """Jobs per task: ``chunk_size``, or about CHUNKS_PER_THREAD tasks per
    worker thread of the cluster."""
    if chunk_size is not None:
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int):
            raise TypeError(f"chunk_size: expected an integer, got {type(chunk_size).__name__}")
        if chunk_size < 1:
            raise ValueError(f"chunk_size: must be at least 1, got {chunk_size}")
        return chunk_size
    slots = int(sum(client.nthreads().values()))
    return max(1, math.ceil(count / (CHUNKS_PER_THREAD * max(slots, 1))))


def _raise_first_error(client: Any, futures: list[Any], bounds: list[tuple[int, int]]) -> None:
    """Waits for every task; if one failed, raises the exception of the first
    failing one in the order of the jobs (cancelling the tasks after it), as
    a serial batch would meet them."""
    as_completed: Any = distributed.as_completed
    wait: Any = distributed.wait
    index = {f.key: k for k, f in enumerate(futures)}
    failed = None
    finishing = as_completed(futures)
    for f in finishing:
        if f.status == "error":
            failed = index[f.key]
            finishing.clear()
            break
    if failed is None:
        return  # all done
    later = futures[failed + 1 :]
    if later:
        client.cancel(later)
    wait(futures[:failed])  # tasks before the first failure may still fail
    first = next(k for k, f in enumerate(futures) if f.status == "error")
    error = futures[first].exception()
    a, b = bounds[first]
    if hasattr(error, "add_note"):  # Python 3.11+
        error.add_note(
            f"in the task of jobs {a}..{b - 1} of ilqr.dask.solve_many "
            f"(indices in the message count from job {a})"
        )
    raise error.with_traceback(futures[first].traceback())
