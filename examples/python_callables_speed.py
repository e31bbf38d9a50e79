"""How much a Python model costs: the pendulum swing-up (section 3.3 of the
paper) solved with the built-in model, with the same pendulum written as
Python callables with exact Jacobians called once per knot, and with its
Jacobian callable vectorized (one call per linearisation for all knots).

Run it with the package installed (``pip install .``)::

    python examples/python_callables_speed.py [--repeat 15]

It prints the median wall time of ``ilqr.solve`` for each form, the ratio to
the built-in model, the iterations and the number of Python calls. With an
``ilqr`` that has no vectorized Jacobians the last row is skipped, so the
script also measures an older build.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import numpy as np

import ilqr

# the built-in pendulum's parameters (ilqr.models.Pendulum defaults)
MASS, LENGTH, GRAVITY, FRICTION = 1.0, 1.0, 9.8, 0.01
ML2 = MASS * LENGTH * LENGTH


class Calls:
    """Counts the calls of the wrapped callables."""

    def __init__(self) -> None:
        self.n = 0


def pendulum_callables(calls: Calls, vectorized: bool) -> Any:
    """The built-in pendulum, xdot = (w, g/l sin(th) - b/(m l^2) w + u/(m l^2)),
    as an ``ilqr.ContinuousDynamics`` of Python callables."""

    def f(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        calls.n += 1
        return np.array(
            [x[1], GRAVITY / LENGTH * np.sin(x[0]) - FRICTION / ML2 * x[1] + u[0] / ML2]
        )

    fu = np.array([[0.0], [1.0 / ML2]])

    def jacobian(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        calls.n += 1
        fx = np.array([[0.0, 1.0], [GRAVITY / LENGTH * np.cos(x[0]), -FRICTION / ML2]])
        return fx, fu

    def jacobian_along(xs: np.ndarray, us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # xs (N, n), us (N, m) -> (N, n, n), (N, n, m)
        calls.n += 1
        big_n = xs.shape[0]
        fx = np.zeros((big_n, 2, 2))
        fx[:, 0, 1] = 1.0
        fx[:, 1, 0] = GRAVITY / LENGTH * np.cos(xs[:, 0])
        fx[:, 1, 1] = -FRICTION / ML2
        return fx, np.broadcast_to(fu, (big_n, 2, 1))

    if vectorized:
        return ilqr.ContinuousDynamics(f, 2, 1, jacobian=jacobian_along, vectorized=True)
    return ilqr.ContinuousDynamics(f, 2, 1, jacobian=jacobian)


def has_vectorized() -> bool:
    try:
        ilqr.ContinuousDynamics(lambda x, u: x, 2, 1, jacobian=lambda x, u: (x, u), vectorized=True)
    except TypeError:
        return False
    return True


def measure(name: str, problem: ilqr.Problem, calls: Calls | None, repeat: int) -> float:
    times = []
    result = None
    for _ in range(repeat):
        if calls is not None:
            calls.n = 0
        t0 = time.perf_counter()
        result = ilqr.solve(problem)
        times.append(time.perf_counter() - t0)
    assert result is not None
    median = statistics.median(times)
    per_solve = "-" if calls is None else str(calls.n)
    print(
        f"{name:<28} {1e3 * median:9.2f} ms  {result.nit:4d} it  cost {result.cost:.10g}"
        f"  python calls {per_solve}",
        end="",
    )
    return median


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=15, help="solves per form (median)")
    args = parser.parse_args()
    print(f"ilqr {ilqr.__version__} ({ilqr.build_profile}); median of {args.repeat} solves")

    builtin = ilqr.problems.pendulum_swing_up()
    reference = measure("built-in Pendulum", builtin, None, args.repeat)
    print()

    forms = [("callables, per-knot jacobian", False)]
    if has_vectorized():
        forms.append(("callables, vectorized jacobian", True))
    else:
        print("(this ilqr has no vectorized Jacobians: skipped)")
    for name, vectorized in forms:
        calls = Calls()
        problem = ilqr.problems.pendulum_swing_up(dynamics=pendulum_callables(calls, vectorized))
        t = measure(name, problem, calls, args.repeat)
        print(f"  {t / reference:5.1f}x built-in")


if __name__ == "__main__":
    main()
