"""Many random starts of the muscle-arm reach (section 3.2 of the paper)
spread over a Dask cluster with ``ilqr.dask.solve_many``.

Needs ``pip install 'ilqr[dask]'``. By default the script starts a
``LocalCluster`` of worker processes on this machine; ``--scheduler ADDRESS``
connects to a running cluster instead (every worker needs the same ``ilqr``)::

    python examples/dask_multistart.py [--starts 100] [--seed 0] [--workers 2]
    python examples/dask_multistart.py --scheduler tcp://10.0.0.5:8786

It prints the summary of the batch (best cost, the fraction of starts within
1e-3 of it, iterations) and checks it against ``ilqr.solve_many`` on this
machine. ``--compare R`` times instead, R times each (minimum and median
wall time): a serial loop of ``ilqr.solve``, ``ilqr.solve_many`` on 1 and 2
threads, the cluster in its default chunks and in chunks of one start, and
chunks of one trivial solve (a horizon of 1, one iteration), whose wall time
per task is the cluster's overhead per task (the numbers of BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from typing import Any, Callable

import numpy as np
from distributed import Client, LocalCluster

import ilqr
import ilqr.dask


def timed(run: Callable[[], Any], repeat: int) -> list[float]:
    """Wall times of ``repeat`` calls of ``run``, in seconds."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return times


def compare(client: Client, starts_count: int, seed: int, repeat: int) -> None:
    p = ilqr.problems.muscle_arm_reach()
    starts = ilqr.random_initial_controls(p, starts_count, seed=seed)
    tiny = ilqr.problems.torque_arm_reach(horizon=1)
    tiny_starts = np.zeros((starts_count, 1, 2))
    slots = sum(client.nthreads().values())
    # the default chunks: about ilqr.dask.CHUNKS_PER_THREAD tasks per worker thread
    size = math.ceil(starts_count / (ilqr.dask.CHUNKS_PER_THREAD * slots))
    chunks = math.ceil(starts_count / size)
    # label, the serial case it is measured against (None: itself one), tasks, run
    cases: list[tuple[str, str | None, int, Callable[[], Any]]] = [
        ("serial: ilqr.solve in a loop", None, 0, lambda: [ilqr.solve(p, u) for u in starts]),
        ("ilqr.solve_many, threads=1", None, 0, lambda: ilqr.solve_many(p, starts, threads=1)),
        (
            "ilqr.solve_many, threads=2",
            "ilqr.solve_many, threads=1",
            0,
            lambda: ilqr.solve_many(p, starts, threads=2),
        ),
        (
            f"ilqr.dask.solve_many, {chunks} chunks",
            "ilqr.solve_many, threads=1",
            chunks,
            lambda: ilqr.dask.solve_many(client, p, starts),
        ),
        (
            "ilqr.dask.solve_many, chunk_size=1",
            "ilqr.solve_many, threads=1",
            starts_count,
            lambda: ilqr.dask.solve_many(client, p, starts, chunk_size=1),
        ),
        (
            "trivial solves, threads=1",
            None,
            0,
            lambda: ilqr.solve_many(tiny, tiny_starts, threads=1, max_iter=1),
        ),
        (
            "trivial solves, dask, chunk_size=1",
            "trivial solves, threads=1",
            starts_count,
            lambda: ilqr.dask.solve_many(client, tiny, tiny_starts, chunk_size=1, max_iter=1),
        ),
    ]
    print(f"{starts_count} starts (seed {seed}), {repeat} runs each, wall time in seconds;")
    print(f"ideal: the serial time / {slots} worker threads; overhead: (min - ideal) / tasks")
    print(f"{'':38} {'min':>7} {'median':>7} {'ideal':>7} {'overhead/task':>14}")
    best: dict[str, float] = {}
    for label, serial, tasks, run in cases:
        t = timed(run, repeat)
        best[label] = min(t)
        row = f"{label:38} {min(t):7.3f} {statistics.median(t):7.3f}"
        if serial is not None:
            ideal = best[serial] / slots
            row += f" {ideal:7.3f}"
            if tasks:
                row += f" {(min(t) - ideal) / tasks * 1e3:11.2f} ms"
        print(row)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scheduler", help="address of a running Dask scheduler")
    parser.add_argument("--workers", type=int, default=2, help="worker processes of a LocalCluster")
    parser.add_argument("--chunk-size", type=int, default=None, help="starts per task")
    parser.add_argument("--compare", type=int, metavar="R", help="time each way R times")
    args = parser.parse_args()

    cluster = None
    if args.scheduler is None:
        start = time.perf_counter()
        cluster = LocalCluster(
            n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        print(f"LocalCluster of {args.workers} processes: {time.perf_counter() - start:.2f} s")
    with Client(args.scheduler or cluster) as client:
        if args.compare:
            compare(client, args.starts, args.seed, args.compare)
        else:
            p = ilqr.problems.muscle_arm_reach()
            starts = ilqr.random_initial_controls(p, args.starts, seed=args.seed)
            batch = ilqr.dask.solve_many(client, p, starts, chunk_size=args.chunk_size)
            print(batch)
            print("sorted costs:", np.array2string(batch.sorted_costs[:5], precision=9), "...")
            local = ilqr.solve_many(p, starts)
            same = all(np.array_equal(a.u, b.u) and a.cost == b.cost for a, b in zip(batch, local))
            print(f"the same as ilqr.solve_many here: {same} (here {local.time:.3g} s)")
    if cluster is not None:
        cluster.close()


if __name__ == "__main__":
    main()
