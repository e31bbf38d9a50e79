"""The built-in pendulum and torque arm (docs/models.md) written as plain
functions for ``ilqr.numba``, in both forms: returning arrays, and writing
into output arrays (``inplace=True``). Module-level, so that they pickle;
shared by the tests and ``examples/python_callables_speed.py``."""

from __future__ import annotations

import numpy as np

try:
    from numba import njit
except ImportError:  # the plain functions still run as Python

    def njit(f):
        return f


# ilqr.models.Pendulum's defaults
MASS, LENGTH, GRAVITY, FRICTION = 1.0, 1.0, 9.8, 0.01
ML2 = MASS * LENGTH * LENGTH


def pendulum(x, u):
    return np.array([x[1], GRAVITY / LENGTH * np.sin(x[0]) - FRICTION / ML2 * x[1] + u[0] / ML2])


def pendulum_jacobian(x, u):
    fx = np.array([[0.0, 1.0], [GRAVITY / LENGTH * np.cos(x[0]), -FRICTION / ML2]])
    fu = np.array([[0.0], [1.0 / ML2]])
    return fx, fu


def pendulum_inplace(x, u, xdot):
    xdot[0] = x[1]
    xdot[1] = GRAVITY / LENGTH * np.sin(x[0]) - FRICTION / ML2 * x[1] + u[0] / ML2


def pendulum_jacobian_inplace(x, u, fx, fu):
    fx[0, 1] = 1.0
    fx[1, 0] = GRAVITY / LENGTH * np.cos(x[0])
    fx[1, 1] = -FRICTION / ML2
    fu[1, 0] = 1.0 / ML2


# ilqr.models.TorqueArm's defaults (docs/models.md, section 2)
M1, M2 = 1.4, 1.0
L1 = 0.30
S2 = 0.16
I1, I2 = 0.025, 0.045
B11, B12, B22 = 0.05, 0.025, 0.05
A1 = I1 + I2 + M2 * L1 * L1
A2 = M2 * L1 * S2
A3 = I2


def torque_arm_inplace(x, u, xdot):
    """xdot = (thdot, M(th)^-1 (tau - C(th, thdot) - B thdot))."""
    c, s = np.cos(x[1]), np.sin(x[1])
    w1, w2 = x[2], x[3]
    m11, m12, m22 = A1 + 2.0 * A2 * c, A3 + A2 * c, A3
    r1 = u[0] + w2 * (2.0 * w1 + w2) * A2 * s - B11 * w1 - B12 * w2
    r2 = u[1] - w1 * w1 * A2 * s - B12 * w1 - B22 * w2
    det = m11 * m22 - m12 * m12
    xdot[0] = w1
    xdot[1] = w2
    xdot[2] = (m22 * r1 - m12 * r2) / det
    xdot[3] = (m11 * r2 - m12 * r1) / det


def torque_arm_jacobian_inplace(x, u, fx, fu):
    c, s = np.cos(x[1]), np.sin(x[1])
    w1, w2 = x[2], x[3]
    m11, m12, m22 = A1 + 2.0 * A2 * c, A3 + A2 * c, A3
    det = m11 * m22 - m12 * m12
    i11, i12, i22 = m22 / det, -m12 / det, m11 / det
    r1 = u[0] + w2 * (2.0 * w1 + w2) * A2 * s - B11 * w1 - B12 * w2
    r2 = u[1] - w1 * w1 * A2 * s - B12 * w1 - B22 * w2
    a1 = i11 * r1 + i12 * r2
    a2 = i12 * r1 + i22 * r2
    # d/dth2: M^-1 (dr/dth2 - dM/dth2 thddot)
    d1 = w2 * (2.0 * w1 + w2) * A2 * c - (-2.0 * A2 * s * a1 - A2 * s * a2)
    d2 = -w1 * w1 * A2 * c - (-A2 * s * a1)
    # d/dw1 and d/dw2 of the right-hand side r
    e1, e2 = 2.0 * w2 * A2 * s - B11, -2.0 * w1 * A2 * s - B12
    g1, g2 = (2.0 * w1 + 2.0 * w2) * A2 * s - B12, -B22
    fx[0, 2] = 1.0
    fx[1, 3] = 1.0
    fx[2, 1] = i11 * d1 + i12 * d2
    fx[3, 1] = i12 * d1 + i22 * d2
    fx[2, 2] = i11 * e1 + i12 * e2
    fx[3, 2] = i12 * e1 + i22 * e2
    fx[2, 3] = i11 * g1 + i12 * g2
    fx[3, 3] = i12 * g1 + i22 * g2
    fu[2, 0], fu[2, 1] = i11, i12
    fu[3, 0], fu[3, 1] = i12, i22


# trajax's acrobot (tests/optimizers_test.py of google/trajax, after OpenAI
# gym's Acrobot): masses, length, centres of mass, inertias, gravity
AM1, AM2, AL1, ALC1, ALC2, AI1, AI2, AG = 1.0, 1.0, 1.0, 0.5, 0.5, 1.0, 1.0, 9.8


def _acrobot_accelerations(x, u):
    th1, th2, w1, w2 = x[0], x[1], x[2], x[3]
    d1 = AM1 * ALC1**2 + AM2 * (AL1**2 + ALC2**2 + 2 * AL1 * ALC2 * np.cos(th2)) + AI1 + AI2
    d2 = AM2 * (ALC2**2 + AL1 * ALC2 * np.cos(th2)) + AI2
    phi2 = AM2 * ALC2 * AG * np.cos(th1 + th2 - np.pi / 2.0)
    phi1 = (
        -AM2 * AL1 * ALC2 * w2**2 * np.sin(th2)
        - 2 * AM2 * AL1 * ALC2 * w2 * w1 * np.sin(th2)
        + (AM1 * ALC1 + AM2 * AL1) * AG * np.cos(th1 - np.pi / 2)
        + phi2
    )
    acc2 = (u[0] + d2 / d1 * phi1 - AM2 * AL1 * ALC2 * w1**2 * np.sin(th2) - phi2) / (
        AM2 * ALC2**2 + AI2 - d2**2 / d1
    )
    return -(d2 * acc2 + phi1) / d1, acc2


# a function that the compiled ones call must be compiled too
acrobot_accelerations = njit(_acrobot_accelerations)


def acrobot(x, u):
    acc1, acc2 = acrobot_accelerations(x, u)
    return np.array([x[2], x[3], acc1, acc2])


def acrobot_inplace(x, u, xdot):
    xdot[0], xdot[1] = x[2], x[3]
    xdot[2], xdot[3] = acrobot_accelerations(x, u)
