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
                                              [--only pendulum|cartpole|models]
                                              [--models-repeat 15] [--no-numba] [--markdown]

And the three models side by side (``--only models``, issue 29): the pendulum
swing-up, the torque-arm reach (the paper's problems, ``ilqr.problems``) and
trajax's acrobot test (``tests/optimizers_test.py::testAcrobotSolve`` of
google/trajax: Euler, dt = 0.1, T = 50, from rest, goal (pi, 0, 0, 0),
stage cost 0.05 |x - goal|^2 + 0.005 u^2, terminal 500 |x - goal|^2), each
written every way a user can: the built-in model (where one exists), plain
callables (``f`` only, finite-difference Jacobians in Rust), vectorized
callables (``f`` and a Jacobian for all knots at once in numpy: exact for the
pendulum, central differences of a vectorized ``f`` for the others), numba
(``ilqr.numba.ContinuousDynamics(f, n, m)`` of the plain ``f``, of an
``f(x, u, out)`` writing into ``out`` with ``inplace=True``, and of that with
a hand-written ``jacobian(x, u, A, B)`` compiled too; those rows are
skipped, saying why, when ``import ilqr.numba`` fails; ``--no-numba`` skips
them), JAX (``ilqr.jax`` dynamics with the built-in
``QuadraticCost``, and with an ``ilqr.jax.Cost`` too), and trajax's own iLQR
(``trajax.optimizers.ilqr``, the whole solve under ``jax.jit``, float64, with
its test's options, which stop at a gradient norm of 1e-4, and once more to a
gradient norm of 1e-9, ilqr's minimum; rows skipped when trajax is not
installed), all from zero controls with the same cost, in one sitting: per
problem one warm-up solve of each form (it compiles the JAX functions and
trajax's solve; numba compiles at construction), timed as "first solve", then
``--models-repeat`` rounds that time every form once, the median per form.
``--markdown`` prints the table as Markdown (``benches/peers/python_models.py``
writes it to ``benches/peers/TRAJAX.md``).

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
import importlib
import importlib.util
import math
import statistics
import time
from typing import Any, Callable, NamedTuple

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


# --- the three models, every way a user can write them (issue 29) -----------
#
# Each model once per-point for plain callables and numba (scalars, ``math``:
# the fastest plain Python), and once for arrays of any leading shape in the
# array module ``xp`` (numpy for the vectorized callables, ``jax.numpy`` for
# ilqr.jax and trajax; ``x[..., i]`` is a scalar at one point).

# the torque arm of ilqr.models.TorqueArm (docs/models.md section 2)
ARM_A1, ARM_A2, ARM_A3 = 0.025 + 0.045 + 1.0 * 0.3**2, 1.0 * 0.3 * 0.16, 0.045
ARM_B11, ARM_B12, ARM_B21, ARM_B22 = 0.05, 0.025, 0.025, 0.05
# trajax's acrobot (Acrobot-v2 of OpenAI gym): masses, lengths, centres, inertias
ACRO_M1, ACRO_M2, ACRO_L1, ACRO_LC1, ACRO_LC2, ACRO_I1, ACRO_I2 = 1.0, 1.0, 1.0, 0.5, 0.5, 1.0, 1.0
ACRO_G = 9.8


def pendulum_xdot(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    return np.array([x[1], GRAVITY / LENGTH * math.sin(x[0]) - FRICTION / ML2 * x[1] + u[0] / ML2])


def pendulum_xdot_xp(x: Any, u: Any, xp: Any = np) -> Any:
    th, w = x[..., 0], x[..., 1]
    acc = GRAVITY / LENGTH * xp.sin(th) - FRICTION / ML2 * w + u[..., 0] / ML2
    return xp.stack([w, acc], axis=-1)


def pendulum_jacobian_along(xs: np.ndarray, us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    fx = np.zeros((len(xs), 2, 2))
    fx[:, 0, 1] = 1.0
    fx[:, 1, 0] = GRAVITY / LENGTH * np.cos(xs[:, 0])
    fx[:, 1, 1] = -FRICTION / ML2
    fu = np.zeros((len(xs), 2, 1))
    fu[:, 1, 0] = 1.0 / ML2
    return fx, fu


def arm_xdot(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """theta'' = M(theta)^-1 (tau - C(theta, theta') - B theta'), the 2 x 2
    inverse written out."""
    c2, s2 = math.cos(x[1]), math.sin(x[1])
    w1, w2 = x[2], x[3]
    m11, m12 = ARM_A1 + 2.0 * ARM_A2 * c2, ARM_A3 + ARM_A2 * c2
    r1 = u[0] + ARM_A2 * s2 * w2 * (2.0 * w1 + w2) - ARM_B11 * w1 - ARM_B12 * w2
    r2 = u[1] - ARM_A2 * s2 * w1 * w1 - ARM_B21 * w1 - ARM_B22 * w2
    det = m11 * ARM_A3 - m12 * m12
    return np.array([w1, w2, (ARM_A3 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det])


def arm_xdot_xp(x: Any, u: Any, xp: Any = np) -> Any:
    c2, s2 = xp.cos(x[..., 1]), xp.sin(x[..., 1])
    w1, w2 = x[..., 2], x[..., 3]
    m11, m12 = ARM_A1 + 2.0 * ARM_A2 * c2, ARM_A3 + ARM_A2 * c2
    r1 = u[..., 0] + ARM_A2 * s2 * w2 * (2.0 * w1 + w2) - ARM_B11 * w1 - ARM_B12 * w2
    r2 = u[..., 1] - ARM_A2 * s2 * w1 * w1 - ARM_B21 * w1 - ARM_B22 * w2
    det = m11 * ARM_A3 - m12 * m12
    return xp.stack([w1, w2, (ARM_A3 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det], axis=-1)


def acrobot_xdot(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """trajax's ``acrobot`` (tests/optimizers_test.py), term by term."""
    th1, th2, w1, w2 = x[0], x[1], x[2], x[3]
    m2, l1, lc2 = ACRO_M2, ACRO_L1, ACRO_LC2
    d1 = (
        ACRO_M1 * ACRO_LC1**2
        + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * math.cos(th2))
        + ACRO_I1
        + ACRO_I2
    )
    d2 = m2 * (lc2**2 + l1 * lc2 * math.cos(th2)) + ACRO_I2
    phi2 = m2 * lc2 * ACRO_G * math.cos(th1 + th2 - math.pi / 2.0)
    phi1 = (
        -m2 * l1 * lc2 * w2**2 * math.sin(th2)
        - 2 * m2 * l1 * lc2 * w2 * w1 * math.sin(th2)
        + (ACRO_M1 * ACRO_LC1 + m2 * l1) * ACRO_G * math.cos(th1 - math.pi / 2)
        + phi2
    )
    acc2 = (u[0] + d2 / d1 * phi1 - m2 * l1 * lc2 * w1**2 * math.sin(th2) - phi2) / (
        m2 * lc2**2 + ACRO_I2 - d2**2 / d1
    )
    acc1 = -(d2 * acc2 + phi1) / d1
    return np.array([w1, w2, acc1, acc2])


def acrobot_xdot_xp(x: Any, u: Any, xp: Any = np) -> Any:
    th1, th2, w1, w2 = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
    m2, l1, lc2 = ACRO_M2, ACRO_L1, ACRO_LC2
    d1 = (
        ACRO_M1 * ACRO_LC1**2
        + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * xp.cos(th2))
        + ACRO_I1
        + ACRO_I2
    )
    d2 = m2 * (lc2**2 + l1 * lc2 * xp.cos(th2)) + ACRO_I2
    phi2 = m2 * lc2 * ACRO_G * xp.cos(th1 + th2 - math.pi / 2.0)
    phi1 = (
        -m2 * l1 * lc2 * w2**2 * xp.sin(th2)
        - 2 * m2 * l1 * lc2 * w2 * w1 * xp.sin(th2)
        + (ACRO_M1 * ACRO_LC1 + m2 * l1) * ACRO_G * xp.cos(th1 - math.pi / 2)
        + phi2
    )
    acc2 = (u[..., 0] + d2 / d1 * phi1 - m2 * l1 * lc2 * w1**2 * xp.sin(th2) - phi2) / (
        m2 * lc2**2 + ACRO_I2 - d2**2 / d1
    )
    acc1 = -(d2 * acc2 + phi1) / d1
    return xp.stack([w1, w2, acc1, acc2], axis=-1)


# the same three in place, f(x, u, out) writing xdot into out (ilqr.numba's
# inplace=True: no array allocated per call)
def pendulum_xdot_out(x: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
    out[0] = x[1]
    out[1] = GRAVITY / LENGTH * math.sin(x[0]) - FRICTION / ML2 * x[1] + u[0] / ML2


def arm_xdot_out(x: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
    c2, s2 = math.cos(x[1]), math.sin(x[1])
    w1, w2 = x[2], x[3]
    m11, m12 = ARM_A1 + 2.0 * ARM_A2 * c2, ARM_A3 + ARM_A2 * c2
    r1 = u[0] + ARM_A2 * s2 * w2 * (2.0 * w1 + w2) - ARM_B11 * w1 - ARM_B12 * w2
    r2 = u[1] - ARM_A2 * s2 * w1 * w1 - ARM_B21 * w1 - ARM_B22 * w2
    det = m11 * ARM_A3 - m12 * m12
    out[0], out[1] = w1, w2
    out[2], out[3] = (ARM_A3 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


def acrobot_xdot_out(x: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
    th1, th2, w1, w2 = x[0], x[1], x[2], x[3]
    m2, l1, lc2 = ACRO_M2, ACRO_L1, ACRO_LC2
    d1 = (
        ACRO_M1 * ACRO_LC1**2
        + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * math.cos(th2))
        + ACRO_I1
        + ACRO_I2
    )
    d2 = m2 * (lc2**2 + l1 * lc2 * math.cos(th2)) + ACRO_I2
    phi2 = m2 * lc2 * ACRO_G * math.cos(th1 + th2 - math.pi / 2.0)
    phi1 = (
        -m2 * l1 * lc2 * w2**2 * math.sin(th2)
        - 2 * m2 * l1 * lc2 * w2 * w1 * math.sin(th2)
        + (ACRO_M1 * ACRO_LC1 + m2 * l1) * ACRO_G * math.cos(th1 - math.pi / 2)
        + phi2
    )
    acc2 = (u[0] + d2 / d1 * phi1 - m2 * l1 * lc2 * w1**2 * math.sin(th2) - phi2) / (
        m2 * lc2**2 + ACRO_I2 - d2**2 / d1
    )
    out[0], out[1] = w1, w2
    out[2], out[3] = -(d2 * acc2 + phi1) / d1, acc2


# the three Jacobians, written by hand in place (ilqr.numba's jacobian with
# inplace=True: jacobian(x, u, A, B) writes dxdot/dx into A (n, n) and
# dxdot/du into B (n, m), both zero-filled); tests/test_numba.py checks them
# against finite differences
def pendulum_jacobian_out(x: np.ndarray, u: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    a[0, 1] = 1.0
    a[1, 0] = GRAVITY / LENGTH * math.cos(x[0])
    a[1, 1] = -FRICTION / ML2
    b[1, 0] = 1.0 / ML2


def arm_jacobian_out(x: np.ndarray, u: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    """The torque arm's: M depends on theta_2 only, r on theta_2, theta' and tau."""
    c2, s2 = math.cos(x[1]), math.sin(x[1])
    w1, w2 = x[2], x[3]
    m11, m12 = ARM_A1 + 2.0 * ARM_A2 * c2, ARM_A3 + ARM_A2 * c2
    r1 = u[0] + ARM_A2 * s2 * w2 * (2.0 * w1 + w2) - ARM_B11 * w1 - ARM_B12 * w2
    r2 = u[1] - ARM_A2 * s2 * w1 * w1 - ARM_B21 * w1 - ARM_B22 * w2
    det = m11 * ARM_A3 - m12 * m12
    acc1, acc2 = (ARM_A3 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det
    a[0, 2], a[1, 3] = 1.0, 1.0
    # theta_2: M, det and r change
    dm11, dm12 = -2.0 * ARM_A2 * s2, -ARM_A2 * s2
    dr1, dr2 = ARM_A2 * c2 * w2 * (2.0 * w1 + w2), -ARM_A2 * c2 * w1 * w1
    ddet = dm11 * ARM_A3 - 2.0 * m12 * dm12
    a[2, 1] = (ARM_A3 * dr1 - dm12 * r2 - m12 * dr2 - acc1 * ddet) / det
    a[3, 1] = (dm11 * r2 + m11 * dr2 - dm12 * r1 - m12 * dr1 - acc2 * ddet) / det
    # theta'_1, theta'_2, tau_1, tau_2: r only
    for col, (d1, d2) in enumerate(
        (
            (2.0 * ARM_A2 * s2 * w2 - ARM_B11, -2.0 * ARM_A2 * s2 * w1 - ARM_B21),
            (2.0 * ARM_A2 * s2 * (w1 + w2) - ARM_B12, -ARM_B22),
            (1.0, 0.0),
            (0.0, 1.0),
        )
    ):
        g1, g2 = (ARM_A3 * d1 - m12 * d2) / det, (m11 * d2 - m12 * d1) / det
        if col < 2:
            a[2, 2 + col], a[3, 2 + col] = g1, g2
        else:
            b[2, col - 2], b[3, col - 2] = g1, g2


def acrobot_jacobian_out(x: np.ndarray, u: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    """The acrobot's, term by term along acrobot_xdot: each intermediate's
    derivative with respect to z = (theta_1, theta_2, theta'_1, theta'_2, u)."""
    th1, th2, w1, w2 = x[0], x[1], x[2], x[3]
    m2, l1, lc2 = ACRO_M2, ACRO_L1, ACRO_LC2
    c2, s2 = math.cos(th2), math.sin(th2)
    k = m2 * l1 * lc2
    d1 = ACRO_M1 * ACRO_LC1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + ACRO_I1 + ACRO_I2
    d2 = m2 * (lc2**2 + l1 * lc2 * c2) + ACRO_I2
    phi2 = m2 * lc2 * ACRO_G * math.cos(th1 + th2 - math.pi / 2.0)
    g1 = (ACRO_M1 * ACRO_LC1 + m2 * l1) * ACRO_G
    phi1 = -k * w2**2 * s2 - 2 * k * w2 * w1 * s2 + g1 * math.cos(th1 - math.pi / 2) + phi2
    den = m2 * lc2**2 + ACRO_I2 - d2**2 / d1
    num = u[0] + d2 / d1 * phi1 - k * w1**2 * s2 - phi2
    acc2 = num / den
    acc1 = -(d2 * acc2 + phi1) / d1
    sp2 = -m2 * lc2 * ACRO_G * math.sin(th1 + th2 - math.pi / 2.0)
    a[0, 2], a[1, 3] = 1.0, 1.0
    for j in range(5):
        dd1 = -2 * k * s2 if j == 1 else 0.0
        dd2 = -k * s2 if j == 1 else 0.0
        dphi2 = sp2 if j <= 1 else 0.0
        if j == 0:
            dphi1 = -g1 * math.sin(th1 - math.pi / 2) + dphi2
        elif j == 1:
            dphi1 = -k * w2**2 * c2 - 2 * k * w2 * w1 * c2 + dphi2
        elif j == 2:
            dphi1 = -2 * k * w2 * s2
        elif j == 3:
            dphi1 = -2 * k * w2 * s2 - 2 * k * w1 * s2
        else:
            dphi1 = 0.0
        dden = -2 * d2 * dd2 / d1 + d2**2 * dd1 / d1**2
        dnum = (dd2 / d1 - d2 * dd1 / d1**2) * phi1 + d2 / d1 * dphi1 - dphi2
        if j == 1:
            dnum -= k * w1**2 * c2
        elif j == 2:
            dnum -= 2 * k * w1 * s2
        elif j == 4:
            dnum += 1.0
        dacc2 = (dnum - acc2 * dden) / den
        dacc1 = -(dd2 * acc2 + d2 * dacc2 + dphi1) / d1 - acc1 * dd1 / d1
        if j < 4:
            a[2, j], a[3, j] = dacc1, dacc2
        else:
            b[2, 0], b[3, 0] = dacc1, dacc2


def differences_along(xdot_xp: Callable[..., Any], n: int, m: int) -> Callable[..., Any]:
    """A vectorized Jacobian callable: central differences of the vectorized
    ``xdot_xp`` (numpy), all knots and directions in one evaluation."""

    def jacobian(xs: np.ndarray, us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = np.concatenate([xs, us], axis=1)  # (K, n + m)
        h = 1e-6 * np.maximum(1.0, np.abs(z))
        eye = np.eye(n + m)
        zp = z[:, None, :] + h[:, :, None] * eye  # (K, n + m directions, n + m)
        zm = z[:, None, :] - h[:, :, None] * eye
        diff = xdot_xp(zp[..., :n], zp[..., n:]) - xdot_xp(zm[..., :n], zm[..., n:])
        jac = np.swapaxes(diff / (2.0 * h[:, :, None]), 1, 2)  # (K, n, n + m)
        return np.ascontiguousarray(jac[:, :, :n]), np.ascontiguousarray(jac[:, :, n:])

    return jacobian


class Model(NamedTuple):
    """A problem of the comparison: continuous dynamics under explicit Euler
    and the quadratic cost ``weight * ½ [(x - t)' Q (x - t) + u' R u]`` per step,
    ``½ (x - t)' Qf (x - t)`` at the end, from zero controls."""

    name: str
    n: int
    m: int
    horizon: int
    dt: float
    x0: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    Qf: np.ndarray
    target: np.ndarray
    weight: float
    xdot: Callable[..., Any]
    xdot_out: Callable[..., Any]
    xdot_xp: Callable[..., Any]
    jacobian_along: Callable[..., Any]
    jacobian_kind: str
    jacobian_out: Callable[..., Any]
    builtin: ilqr.Problem | None

    def problem(self, dynamics: Any, objective: Any = None) -> ilqr.Problem:
        if objective is None:
            objective = ilqr.QuadraticCost(
                Q=self.Q, R=self.R, Qf=self.Qf, x_target=self.target, dt=self.weight
            )
        return ilqr.Problem(dynamics, objective, x0=self.x0, horizon=self.horizon, dt=self.dt)


def paper_model(
    name: str,
    builtin: ilqr.Problem,
    xdot: Any,
    xdot_out: Any,
    xdot_xp: Any,
    jac: Any,
    jacobian_out: Any,
) -> Model:
    c = builtin.objective
    n, m = builtin.dynamics.state_dim, builtin.dynamics.control_dim
    return Model(
        name, n, m, builtin.horizon, builtin.dt, np.asarray(builtin.x0, dtype=float),
        c.Q, c.R, c.Qf, c.x_target, builtin.dt, xdot, xdot_out, xdot_xp,
        jac if jac is not None else differences_along(xdot_xp, n, m),
        "exact" if jac is not None else "central differences", jacobian_out, builtin,
    )  # fmt: skip


def three_models() -> list[Model]:
    acrobot = Model(
        "acrobot (trajax's test)", 4, 1, 50, 0.1, np.zeros(4), 0.1 * np.eye(4),
        np.array([[0.01]]), 1000.0 * np.eye(4), np.array([math.pi, 0.0, 0.0, 0.0]), 1.0,
        acrobot_xdot, acrobot_xdot_out, acrobot_xdot_xp, differences_along(acrobot_xdot_xp, 4, 1),
        "central differences", acrobot_jacobian_out, None,
    )  # fmt: skip
    return [
        paper_model(
            "pendulum swing-up",
            ilqr.problems.pendulum_swing_up(),
            pendulum_xdot,
            pendulum_xdot_out,
            pendulum_xdot_xp,
            pendulum_jacobian_along,
            pendulum_jacobian_out,
        ),
        paper_model(
            "torque-arm reach",
            ilqr.problems.torque_arm_reach(),
            arm_xdot,
            arm_xdot_out,
            arm_xdot_xp,
            None,
            arm_jacobian_out,
        ),
        acrobot,
    ]


#: A form's solve: () -> (iterations, final cost, status).
Solve = Callable[[], "tuple[int, float, str]"]


def ilqr_solve(problem: ilqr.Problem) -> Solve:
    def solve() -> tuple[int, float, str]:
        r = ilqr.solve(problem)
        return int(r.nit), float(r.cost), str(r.status)

    return solve


def numba_module() -> tuple[Any, str]:
    """``ilqr.numba`` or None and why not."""
    try:
        return importlib.import_module("ilqr.numba"), ""
    except Exception as exc:  # any failure of the optional part skips its rows
        return None, f"{type(exc).__name__}: {exc}"


def jax_modules() -> tuple[Any, Any, str]:
    """``ilqr.jax`` and ``jax.numpy``, or None and why not."""
    try:
        ijax = importlib.import_module("ilqr.jax")
        jnp = importlib.import_module("jax.numpy")
    except ImportError as exc:
        return None, None, str(exc)
    return ijax, jnp, ""


def trajax_solve(model: Model, jnp: Any, **options: float) -> Solve:
    """trajax's iLQR on the model (its integrator ``euler``; the options of its
    acrobot test and ``options``), the whole solve under ``jax.jit``."""
    jax = importlib.import_module("jax")
    optimizers = importlib.import_module("trajax.optimizers")
    euler = importlib.import_module("trajax.integrators").euler
    horizon = model.horizon
    q, r, qf = (jnp.asarray(a) for a in (model.Q, model.R, model.Qf))
    target, weight = jnp.asarray(model.target), model.weight

    def xdot(x: Any, u: Any, t: Any) -> Any:
        return model.xdot_xp(x, u, jnp)

    def cost(x: Any, u: Any, t: Any) -> Any:
        d = x - target
        stage = weight * 0.5 * (d @ q @ d + u @ r @ u)
        return jnp.where(t == horizon, 0.5 * d @ qf @ d, stage)

    dynamics = euler(xdot, dt=model.dt)
    solve_jit = jax.jit(
        lambda x0, u0: optimizers.ilqr(
            cost, dynamics, x0, u0, maxiter=100, make_psd=False, **options
        )
    )
    x0, u0 = jnp.asarray(model.x0), jnp.zeros((horizon, model.m))

    def solve() -> tuple[int, float, str]:
        out = jax.block_until_ready(solve_jit(x0, u0))
        gradient_norm = float(jnp.linalg.norm(out[3]))
        return int(out[6]), float(out[2]), f"gradient norm {gradient_norm:.1e}"

    return solve


def model_forms(model: Model, use_numba: bool) -> list[tuple[str, Solve | str]]:
    """The forms of a model: (name, solve), or (name, why it is skipped)."""
    n, m = model.n, model.m
    forms: list[tuple[str, Solve | str]] = []
    if model.builtin is not None:
        forms.append(("built-in model", ilqr_solve(model.builtin)))
    plain = ilqr.ContinuousDynamics(model.xdot, n, m)
    forms.append(("callables, f only (FD in Rust)", ilqr_solve(model.problem(plain))))
    vectorized = ilqr.ContinuousDynamics(
        model.xdot, n, m, jacobian=model.jacobian_along, vectorized=True
    )
    forms.append(
        (f"vectorized Jacobian ({model.jacobian_kind})", ilqr_solve(model.problem(vectorized)))
    )
    if use_numba:
        numba, why = numba_module()
        for name, f, kw in (
            ("numba", model.xdot, {}),
            ("numba, in place (f(x, u, out))", model.xdot_out, {"inplace": True}),
            (
                "numba, in place, with its Jacobian",
                model.xdot_out,
                {"inplace": True, "jacobian": model.jacobian_out},
            ),
        ):
            if numba is None:
                forms.append((name, f"skipped: import ilqr.numba failed ({why})"))
                continue
            try:
                dynamics = numba.ContinuousDynamics(f, n, m, **kw)
            except Exception as exc:  # reported in its row, the others still run
                forms.append((name, f"skipped: {type(exc).__name__}: {exc}"))
            else:
                forms.append((name, ilqr_solve(model.problem(dynamics))))
    ijax, jnp, why = jax_modules()
    if ijax is None:
        forms.append(("ilqr.jax", f"skipped: {why}"))
        return forms
    dynamics = ijax.ContinuousDynamics(lambda x, u: model.xdot_xp(x, u, jnp), n, m)
    forms.append(("ilqr.jax dynamics", ilqr_solve(model.problem(dynamics))))
    q, r, qf = (jnp.asarray(a) for a in (model.Q, model.R, model.Qf))
    target, weight = jnp.asarray(model.target), model.weight

    def running(x: Any, u: Any) -> Any:
        d = x - target
        return weight * 0.5 * (d @ q @ d + u @ r @ u)

    def terminal(x: Any) -> Any:
        d = x - target
        return 0.5 * d @ qf @ d

    with_cost = model.problem(dynamics, ijax.Cost(running, terminal))
    forms.append(("ilqr.jax dynamics + ilqr.jax.Cost", ilqr_solve(with_cost)))
    if importlib.util.find_spec("trajax") is None:
        forms.append(("trajax ilqr (jit)", "skipped: trajax is not installed"))
    else:
        forms.append(("trajax ilqr (jit)", trajax_solve(model, jnp)))
        # trajax stops at a gradient norm of 1e-4 (absolute): also to ilqr's minimum
        tight = trajax_solve(model, jnp, grad_norm_threshold=1e-9)
        forms.append(("trajax ilqr (jit), gradient norm < 1e-9", tight))
    return forms


class Row(NamedTuple):
    problem: str
    form: str
    nit: int = 0
    cost: float = math.nan
    status: str = ""
    ms: float = math.nan
    skipped: str = ""
    ratio_builtin: float = math.nan
    ratio_trajax: float = math.nan
    first_ms: float = math.nan


def compare_models(repeat: int, use_numba: bool) -> list[Row]:
    """Every form of the three models, in one sitting: per model one warm-up
    solve of each form (compiles the JAX functions), timed on its own, then
    ``repeat`` rounds timing each form once; the median per form."""
    rows: list[Row] = []
    for model in three_models():
        forms = model_forms(model, use_numba)
        solves = {name: s for name, s in forms if not isinstance(s, str)}
        results, first = {}, {}
        for name, solve in solves.items():  # the warm-up, timed on its own
            t0 = time.perf_counter()
            results[name] = solve()
            first[name] = time.perf_counter() - t0
        times: dict[str, list[float]] = {name: [] for name in solves}
        for _ in range(repeat):
            for name, solve in solves.items():
                t0 = time.perf_counter()
                results[name] = solve()
                times[name].append(time.perf_counter() - t0)
        medians = {name: statistics.median(t) for name, t in times.items()}
        builtin = medians.get("built-in model")
        trajax = medians.get("trajax ilqr (jit)")
        for name, s in forms:
            if isinstance(s, str):
                rows.append(Row(model.name, name, skipped=s))
                continue
            nit, cost, status = results[name]
            ms = medians[name]
            rows.append(
                Row(
                    model.name, name, nit, cost, status, 1e3 * ms,
                    ratio_builtin=ms / builtin if builtin else math.nan,
                    ratio_trajax=ms / trajax if trajax else math.nan,
                    first_ms=1e3 * first[name],
                )
            )  # fmt: skip
    return rows


def ratio(x: float) -> str:
    return "-" if math.isnan(x) else f"{x:.2f}"


def print_rows(rows: list[Row], markdown: bool) -> None:
    head = ["problem", "form", "it", "final cost", "median ms", "x built-in", "x trajax"]
    head += ["first solve ms", "status"]
    if markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
    else:
        print(
            f"{'problem':<24} {'form':<46} {'it':>4} {'final cost':>20} {'median ms':>10}"
            f" {'x built-in':>10} {'x trajax':>8} {'first ms':>9}  status"
        )
    for r in rows:
        if r.skipped:
            cells = [r.problem, r.form, "", "", "", "", "", "", r.skipped]
        else:
            cells = [
                r.problem, r.form, str(r.nit), f"{r.cost:.12g}", f"{r.ms:.3g}",
                ratio(r.ratio_builtin), ratio(r.ratio_trajax), f"{r.first_ms:.3g}", r.status,
            ]  # fmt: skip
        if markdown:
            print("| " + " | ".join(cells) + " |")
        else:
            print(
                f"{cells[0]:<24} {cells[1]:<46} {cells[2]:>4} {cells[3]:>20} {cells[4]:>10}"
                f" {cells[5]:>10} {cells[6]:>8} {cells[7]:>9}  {cells[8]}"
            )


def models(repeat: int, use_numba: bool, markdown: bool) -> None:
    print(
        f"\nthe three models, every form (median of {repeat} rounds after one warm-up solve; "
        "cost = the final objective)"
    )
    print_rows(compare_models(repeat, use_numba), markdown)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=15, help="pendulum solves per form (median)")
    parser.add_argument(
        "--cartpole-repeat", type=int, default=5, help="cart-pole solves per form (median)"
    )
    parser.add_argument(
        "--only", choices=["pendulum", "cartpole", "models"], help="one of the three parts"
    )
    parser.add_argument(
        "--models-repeat", type=int, default=15, help="rounds of the three models (median)"
    )
    parser.add_argument(
        "--no-numba", action="store_true", help="skip the ilqr.numba rows of the three models"
    )
    parser.add_argument(
        "--markdown", action="store_true", help="the three models' table as Markdown"
    )
    args = parser.parse_args()
    print(f"ilqr {ilqr.__version__} ({ilqr.build_profile})")
    if args.only in (None, "pendulum"):
        pendulum(args.repeat)
    if args.only in (None, "cartpole"):
        cartpole(args.cartpole_repeat)
    if args.only in (None, "models"):
        models(args.models_repeat, not args.no_numba, args.markdown)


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
