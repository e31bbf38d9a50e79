"""The built-in pendulum and torque arm (docs/models.md) written as plain
functions for ``ilqr.numba``, in both forms: returning arrays, and writing
into output arrays (``inplace=True``). Module-level, so that they pickle;
shared by the tests and ``examples/python_callables_speed.py``."""

from __future__ import annotations

import numpy as np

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
