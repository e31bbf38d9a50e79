"""Threads: concurrent solves, the GIL released during built-in solves, Ctrl-C."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import ilqr


def test_concurrent_solves_of_builtin_problems_are_correct():
    makers = [
        ilqr.problems.pendulum_swing_up,
        ilqr.problems.torque_arm_reach,
        ilqr.problems.muscle_arm_reach,
    ]
    serial = [ilqr.solve(make()) for make in makers]
    with ThreadPoolExecutor(max_workers=4) as pool:
        futures = [pool.submit(lambda mk=mk: ilqr.solve(mk())) for mk in makers * 4]
        results = [f.result() for f in futures]
    for i, r in enumerate(results):
        ref = serial[i % 3]
        assert r.nit == ref.nit and r.cost == ref.cost
        np.testing.assert_array_equal(r.u, ref.u)


def test_one_problem_object_shared_by_threads():
    p = ilqr.problems.torque_arm_reach()
    ref = ilqr.solve(p)
    with ThreadPoolExecutor(max_workers=3) as pool:
        costs = list(pool.map(lambda _: ilqr.solve(p).cost, range(6)))
    assert costs == [ref.cost] * 6


def test_gil_is_released_during_a_builtin_solve():
    p = ilqr.problems.muscle_arm_reach(horizon=3000)
    ticks = []
    stop = threading.Event()

    def counter():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=counter)
    t.start()
    try:
        time.sleep(0.05)
        start = time.perf_counter()
        r = ilqr.solve(p, max_iter=10, tol=0.0, grad_tol=0.0)
        end = time.perf_counter()
    finally:
        stop.set()
        t.join()
    assert r.nit == 10
    assert end - start > 0.1, "the solve was too short to tell"
    during = [x for x in ticks if start < x < end]
    # with the GIL held the other thread could not tick at all
    assert len(during) >= 20, len(during)


CTRL_C = textwrap.dedent(
    """
    import os, signal, sys, threading, time
    import ilqr
    # Python's handler even if the test runs where SIGINT is ignored (a
    # background job of a non-interactive shell inherits it ignored)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    p = ilqr.problems.muscle_arm_reach(horizon=3000)
    def interrupt():
        time.sleep(0.5)
        global sent
        sent = time.perf_counter()
        os.kill(os.getpid(), signal.SIGINT)
    threading.Thread(target=interrupt, daemon=True).start()
    try:
        ilqr.solve(p, max_iter=10**6, tol=0.0, grad_tol=0.0)
    except KeyboardInterrupt:
        print(f"interrupted after {time.perf_counter() - sent:.3f}")
        sys.exit(0)
    print("not interrupted")
    sys.exit(1)
    """
)


def test_ctrl_c_stops_a_long_builtin_solve_quickly():
    out = subprocess.run(
        [sys.executable, "-c", CTRL_C], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stdout + out.stderr
    delay = float(out.stdout.split()[-1])
    assert delay < 0.5, delay
