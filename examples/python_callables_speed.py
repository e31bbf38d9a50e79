"""How much a Python model costs: the pendulum swing-up (section 3.3 of the
paper) solved with the built-in model, with the same pendulum written as
Python callables with exact Jacobians called once per knot, and with its
Jacobian callable vectorized (one call per linearisation for all knots).

And how much a Python cost costs: a cart-pole swing-up (n = 4, m = 1,
N = 150; Python dynamics with a vectorized Jacobian, the same in every row)
under a non-quadratic cost — ``1 + cos(theta)``, zero upright — given as an
``ilqr.Cost`` with finite-difference derivatives, with exact ``gradient`` /
``hessian`` callables per knot, vectorized over all knots, vectorized with
the gradient alone (its Hessians by differences in the same call), and the
same problem with a ``QuadraticCost`` (``1 + cos(theta)`` replaced by its
quadratic approximation about upright), in milliseconds per iteration.

Run it with the package installed (``pip install .``)::

    python examples/python_callables_speed.py [--repeat 15] [--cartpole-repeat 5]
                                              [--only pendulum|cartpole]

It prints the median wall time of ``ilqr.solve`` for each form, the ratio to
the built-in model, the iterations and the number of Python calls; for the
cart-pole the median time per iteration, the solve time and the Python calls
of the cost per iteration (and the process's CPU time per iteration, steadier
than the wall time on a loaded machine). With an ``ilqr`` that has no
vectorized Jacobians (or no cost derivatives) those rows are skipped, so the
script also measures an older build.
"""

from __future__ import annotations

import argparse
import math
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


# --- the cart-pole (Tedrake, Underactuated Robotics, ch. 3: a point mass on a
# massless pole, no friction; theta = 0 hanging, pi upright) -----------------

CART, POLE, POLE_LENGTH, CP_GRAVITY = 1.0, 0.1, 0.5, 9.81  # kg, kg, m, m/s^2
CP_DT, CP_N = 0.02, 150
# the cost: dt [W_TH (1 + cos th) + W_X p^2 + W_V (v^2 + w^2) + R_U u^2] per step,
# WF_TH (1 + cos th) + WF_X p^2 + WF_V (v^2 + w^2) at the end
W_TH, W_X, W_V, R_U = 1.0, 1.0, 0.1, 0.1
WF_TH, WF_X, WF_V = 100.0, 10.0, 1.0


def cartpole_xdot(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """xdot of the state (p, th, v, w) under the force u on the cart."""
    th, v, w = x[1], x[2], x[3]
    s, c = math.sin(th), math.cos(th)
    d = CART + POLE * s * s
    acc = (u[0] + POLE * s * (POLE_LENGTH * w * w + CP_GRAVITY * c)) / d
    alpha = (-u[0] * c - POLE * POLE_LENGTH * w * w * c * s - (CART + POLE) * CP_GRAVITY * s) / (
        POLE_LENGTH * d
    )
    return np.array([v, w, acc, alpha])


def cartpole_xdot_along(xs: np.ndarray, us: np.ndarray) -> np.ndarray:
    th, v, w, u = xs[:, 1], xs[:, 2], xs[:, 3], us[:, 0]
    s, c = np.sin(th), np.cos(th)
    d = CART + POLE * s * s
    acc = (u + POLE * s * (POLE_LENGTH * w * w + CP_GRAVITY * c)) / d
    alpha = (-u * c - POLE * POLE_LENGTH * w * w * c * s - (CART + POLE) * CP_GRAVITY * s) / (
        POLE_LENGTH * d
    )
    return np.stack([v, w, acc, alpha], axis=1)


def cartpole_jacobian_along(xs: np.ndarray, us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dF/dx (K, 4, 4) and dF/du (K, 4, 1) by central differences, vectorized."""
    z = np.concatenate([xs, us], axis=1)
    h = 1e-6 * np.maximum(1.0, np.abs(z))
    jac = np.empty((len(z), 4, 5))
    for j in range(5):
        zp, zm = z.copy(), z.copy()
        zp[:, j] += h[:, j]
        zm[:, j] -= h[:, j]
        diff = cartpole_xdot_along(zp[:, :4], zp[:, 4:]) - cartpole_xdot_along(zm[:, :4], zm[:, 4:])
        jac[:, :, j] = diff / (2.0 * h[:, j : j + 1])
    return jac[:, :, :4], jac[:, :, 4:]


def cartpole_costs(calls: Calls) -> dict[str, dict[str, Any]]:
    """The cart-pole's cost callables, each call counted: the arguments of
    ``ilqr.Cost`` for each form."""

    def running(x: np.ndarray, u: np.ndarray) -> float:
        calls.n += 1
        return CP_DT * (
            W_TH * (1.0 + math.cos(x[1]))
            + W_X * x[0] ** 2
            + W_V * (x[2] ** 2 + x[3] ** 2)
            + R_U * u[0] ** 2
        )

    def terminal(x: np.ndarray) -> float:
        calls.n += 1
        return WF_TH * (1.0 + math.cos(x[1])) + WF_X * x[0] ** 2 + WF_V * (x[2] ** 2 + x[3] ** 2)

    def gradient(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        calls.n += 1
        gx = [2 * W_X * x[0], -W_TH * math.sin(x[1]), 2 * W_V * x[2], 2 * W_V * x[3]]
        return CP_DT * np.array(gx), np.array([CP_DT * 2 * R_U * u[0]])

    hessian_u = np.array([[CP_DT * 2 * R_U]])

    def hessian(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, None]:
        calls.n += 1
        return CP_DT * np.diag([2 * W_X, -W_TH * math.cos(x[1]), 2 * W_V, 2 * W_V]), hessian_u, None

    def gradient_along(xs: np.ndarray, us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # xs (K, 4), us (K, 1) -> l_x (K, 4), l_u (K, 1)
        calls.n += 1
        gx = np.stack(
            [2 * W_X * xs[:, 0], -W_TH * np.sin(xs[:, 1]), 2 * W_V * xs[:, 2], 2 * W_V * xs[:, 3]],
            axis=1,
        )
        return CP_DT * gx, CP_DT * 2 * R_U * us

    def hessian_along(xs: np.ndarray, us: np.ndarray) -> tuple[np.ndarray, np.ndarray, None]:
        calls.n += 1
        hxx = np.zeros((len(xs), 4, 4))
        hxx[:, 0, 0] = CP_DT * 2 * W_X
        hxx[:, 1, 1] = -CP_DT * W_TH * np.cos(xs[:, 1])
        hxx[:, 2, 2] = hxx[:, 3, 3] = CP_DT * 2 * W_V
        return hxx, np.broadcast_to(hessian_u, (len(xs), 1, 1)), None

    def terminal_gradient(x: np.ndarray) -> np.ndarray:
        calls.n += 1
        return np.array(
            [2 * WF_X * x[0], -WF_TH * math.sin(x[1]), 2 * WF_V * x[2], 2 * WF_V * x[3]]
        )

    def terminal_hessian(x: np.ndarray) -> np.ndarray:
        calls.n += 1
        return np.diag([2 * WF_X, -WF_TH * math.cos(x[1]), 2 * WF_V, 2 * WF_V])

    values = {"running": running, "terminal": terminal}
    end = {"terminal_gradient": terminal_gradient, "terminal_hessian": terminal_hessian}
    return {
        "Cost, finite differences": values,
        "Cost, gradient + hessian": {**values, "gradient": gradient, "hessian": hessian, **end},
        "Cost, vectorized grad + hess": {
            **values,
            "gradient": gradient_along,
            "hessian": hessian_along,
            "vectorized": True,
            **end,
        },
        "Cost, vectorized gradient": {
            **values,
            "gradient": gradient_along,
            "vectorized": True,
            "terminal_gradient": terminal_gradient,
        },
    }


def has_cost_derivatives() -> bool:
    try:
        ilqr.Cost(lambda x, u: 0.0, lambda x: 0.0, gradient=lambda x, u: (x, u))
    except TypeError:
        return False
    return True


def cartpole(repeat: int) -> None:
    print(
        f"\ncart-pole swing-up (n = 4, m = 1, N = {CP_N}, Python dynamics with a vectorized "
        f"Jacobian); median of {repeat} solves"
    )
    dynamics = ilqr.ContinuousDynamics(
        cartpole_xdot, 4, 1, jacobian=cartpole_jacobian_along, vectorized=True
    )
    calls = Calls()
    forms = cartpole_costs(calls)
    if not has_cost_derivatives():
        print("(this ilqr has no cost derivatives: only finite differences)")
        forms = {k: v for k, v in forms.items() if k == "Cost, finite differences"}
    objectives: dict[str, Any] = {name: ilqr.Cost(**kw) for name, kw in forms.items()}
    # 1 + cos(th) ~ (th - pi)^2 / 2 about upright
    objectives["QuadraticCost (quadratic approx.)"] = ilqr.QuadraticCost(
        Q=[2 * W_X, W_TH, 2 * W_V, 2 * W_V],
        R=[2 * R_U],
        Qf=[2 * WF_X, WF_TH, 2 * WF_V, 2 * WF_V],
        x_target=[0.0, math.pi, 0.0, 0.0],
    )
    for name, objective in objectives.items():
        problem = ilqr.Problem(dynamics, objective, x0=[0.0, 0.3, 0.0, 0.0], horizon=CP_N, dt=CP_DT)
        per_iteration, per_solve, cpu_per_iteration = [], [], []
        result = None
        for _ in range(repeat):
            calls.n = 0
            t0, c0 = time.perf_counter(), time.process_time()
            result = ilqr.solve(problem, max_iter=500)
            elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
            per_solve.append(elapsed)
            per_iteration.append(elapsed / max(result.nit, 1))
            cpu_per_iteration.append(cpu / max(result.nit, 1))
        assert result is not None
        cost_calls = "-" if name.startswith("Quadratic") else f"{calls.n / max(result.nit, 1):.0f}"
        print(
            f"{name:<34} {1e3 * statistics.median(per_iteration):8.2f} ms/it"
            f" (cpu {1e3 * statistics.median(cpu_per_iteration):6.2f})"
            f"  {result.nit:4d} it  {1e3 * statistics.median(per_solve):8.1f} ms/solve"
            f"  {result.status:<18} cost {result.cost:.10g}  cost calls/it {cost_calls}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=15, help="pendulum solves per form (median)")
    parser.add_argument(
        "--cartpole-repeat", type=int, default=5, help="cart-pole solves per form (median)"
    )
    parser.add_argument("--only", choices=["pendulum", "cartpole"], help="one of the two parts")
    args = parser.parse_args()
    print(f"ilqr {ilqr.__version__} ({ilqr.build_profile})")
    if args.only != "cartpole":
        pendulum(args.repeat)
    if args.only != "pendulum":
        cartpole(args.cartpole_repeat)


def pendulum(repeat: int) -> None:
    print(f"pendulum swing-up; median of {repeat} solves")
    builtin = ilqr.problems.pendulum_swing_up()
    reference = measure("built-in Pendulum", builtin, None, repeat)
    print()

    forms = [("callables, per-knot jacobian", False)]
    if has_vectorized():
        forms.append(("callables, vectorized jacobian", True))
    else:
        print("(this ilqr has no vectorized Jacobians: skipped)")
    for name, vectorized in forms:
        calls = Calls()
        problem = ilqr.problems.pendulum_swing_up(dynamics=pendulum_callables(calls, vectorized))
        t = measure(name, problem, calls, repeat)
        print(f"  {t / reference:5.1f}x built-in")


if __name__ == "__main__":
    main()
