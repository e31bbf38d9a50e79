"""Shared helpers: small linear-quadratic problems and their closed-form optimum."""

from __future__ import annotations

import numpy as np

import ilqr

A2 = np.array([[1.0, 0.1], [0.0, 1.0]])
B2 = np.array([[0.0], [0.1]])


def double_integrator(horizon: int = 30, **kw) -> ilqr.Problem:
    cost = ilqr.QuadraticCost(Q=[0.0, 0.0], R=[1e-2], Qf=[1.0, 1.0], x_target=[1.0, 0.0])
    return ilqr.Problem(ilqr.LinearDynamics(A2, B2), cost, x0=[0.0, 0.0], horizon=horizon, **kw)


def lq_optimum(A, B, c, Q, R, Qf, target, x0, N, dt):
    """The exact minimiser of the linear-quadratic problem by one dense solve
    over the stacked control vector (independent of the Riccati recursion).

    A, B, c are per-step lists of length N. Returns (u*, J*)."""
    n, m = B[0].shape
    # x = G u + h, stacked x[0..N]
    G = np.zeros(((N + 1) * n, N * m))
    h = np.zeros((N + 1) * n)
    h[:n] = x0
    for k in range(N):
        rows, prev = slice((k + 1) * n, (k + 2) * n), slice(k * n, (k + 1) * n)
        G[rows] = A[k] @ G[prev]
        G[rows, k * m : (k + 1) * m] += B[k]
        h[rows] = A[k] @ h[prev] + c[k]
    h = h - np.tile(target, N + 1)
    W = np.zeros(((N + 1) * n, (N + 1) * n))
    for k in range(N):
        W[k * n : (k + 1) * n, k * n : (k + 1) * n] = dt * Q
    W[N * n :, N * n :] = Qf
    Rb = np.kron(np.eye(N), dt * R)
    H = G.T @ W @ G + Rb
    g = G.T @ W @ h
    u = -np.linalg.solve(H, g)
    J = 0.5 * h @ W @ h + g @ u + 0.5 * u @ H @ u
    return u.reshape(N, m), J


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """Prints the fuzz counts (test, method, status) of test_fuzz.py, if it ran."""
    import sys

    fuzz = sys.modules.get("test_fuzz")
    counts = getattr(fuzz, "FUZZ_COUNTS", None)
    if not counts:
        return
    tr = terminalreporter
    tr.section("fuzz counts")
    # cases: solves of the lq, nonlinear (also with NaN Jacobians) and
    # bad-input tests; "lq-loose" and "KNOWN-DEFECT" rows re-count some of
    # them, skipped ones are not cases
    cases = {"lq", "nonlinear", "nonlinear-nan", "bad-input"}
    per_method: dict[str, int] = {}
    for (test, method, status), k in sorted(counts.items()):
        tr.write_line(f"{test:14} {method:11} {status:40} {k}")
        if test in cases and not status.startswith("skipped"):
            per_method[method] = per_method.get(method, 0) + k
    for method, k in sorted(per_method.items()):
        tr.write_line(f"cases {method:11} {k}")
    tr.write_line(f"cases total {sum(per_method.values())}")
