"""The built-in and file models evaluated from Python: ``derivative(x, u)``
is the Rust model the solver integrates, ``jacobians(x, u)`` its exact
Jacobians, and ``hand_position(q)`` the arms' forward kinematics."""

from __future__ import annotations

import os

import numpy as np
import pytest

import ilqr

MODELS = os.path.join(os.path.dirname(__file__), "..", "..", "models")


def models():
    return {
        "pendulum": ilqr.models.Pendulum(),
        "torque arm": ilqr.models.TorqueArm(),
        "muscle arm": ilqr.models.MuscleArm(),
        "paper arm file": ilqr.models.from_file(os.path.join(MODELS, "paper_arm.json")),
        "3-segment file": ilqr.models.from_file(os.path.join(MODELS, "three_segment_arm.json")),
    }


def point(model, seed: int):
    """A state (joint angles, velocities, activations in (0, 1)) and a control."""
    rng = np.random.default_rng(seed)
    n, m = model.state_dim, model.control_dim
    x = rng.uniform(-1.0, 1.0, n)
    u = rng.uniform(0.0, 1.0, m)
    if n != 2 * m:  # a muscle model: its last m states are activations
        x[n - m :] = rng.uniform(0.05, 0.95, m)
    return x, u


def test_the_pendulums_derivative_is_eq_33_34():
    p = ilqr.models.Pendulum(mass=2.0, length=0.5, gravity=9.8, friction=0.1)
    x, u = np.array([0.3, -0.7]), np.array([0.4])
    ml2 = 2.0 * 0.5**2
    want = [x[1], 9.8 / 0.5 * np.sin(x[0]) - 0.1 / ml2 * x[1] + u[0] / ml2]
    np.testing.assert_allclose(p.derivative(x, u), want, rtol=1e-15)


@pytest.mark.parametrize("name", list(models()))
def test_the_derivative_is_the_model_the_solver_integrates(name):
    model = models()[name]
    n, m = model.state_dim, model.control_dim
    x, u = point(model, 1)
    dt = 1e-3
    cost = ilqr.QuadraticCost(Q=np.zeros(n), R=np.ones(m), Qf=np.zeros(n))
    problem = ilqr.Problem(model, cost, x0=x, horizon=1, dt=dt, integrator="euler")
    step = problem.rollout(u[None, :]).x[1]
    # Euler: x1 = x0 + dt f(x0, u0), to the rounding of x0 + dt f
    np.testing.assert_allclose(x + dt * model.derivative(x, u), step, rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", list(models()))
def test_the_jacobians_match_central_differences_of_the_derivative(name):
    model = models()[name]
    n, m = model.state_dim, model.control_dim
    x, u = point(model, 2)
    fx, fu = model.jacobians(x, u)
    assert fx.shape == (n, n) and fu.shape == (n, m)
    h = 1e-6
    fd_x = np.column_stack(
        [
            (model.derivative(x + h * e, u) - model.derivative(x - h * e, u)) / (2 * h)
            for e in np.eye(n)
        ]
    )
    fd_u = np.column_stack(
        [
            (model.derivative(x, u + h * e) - model.derivative(x, u - h * e)) / (2 * h)
            for e in np.eye(m)
        ]
    )
    scale = max(1.0, np.abs(fx).max(), np.abs(fu).max())
    np.testing.assert_allclose(fx, fd_x, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(fu, fd_u, rtol=0, atol=1e-6 * scale)


def test_the_hand_position_is_the_arms_forward_kinematics():
    q = np.array([0.4, 1.1])
    l1, l2 = ilqr.models.TorqueArm().params["length"]
    want = [l1 * np.cos(q[0]) + l2 * np.cos(q.sum()), l1 * np.sin(q[0]) + l2 * np.sin(q.sum())]
    for model in (
        ilqr.models.TorqueArm(),
        ilqr.models.MuscleArm(),
        ilqr.models.from_file(os.path.join(MODELS, "paper_arm.json")),
    ):
        np.testing.assert_allclose(model.hand_position(q), want, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(ilqr.models.TorqueArm().hand_position([0, 0]), [l1 + l2, 0.0])
    three = ilqr.models.from_file(os.path.join(MODELS, "three_segment_arm.json"))
    reach = three.hand_position([0.0, 0.0, 0.0])
    assert reach[0] > 0 and reach[1] == 0.0
    assert not hasattr(ilqr.models.Pendulum(), "hand_position")


def test_bad_points_are_named():
    arm = ilqr.models.TorqueArm()
    with pytest.raises(ValueError, match=r"^x: expected shape \(4,\)"):
        arm.derivative(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match=r"^u: expected shape \(2,\)"):
        arm.jacobians(np.zeros(4), np.zeros(3))
    with pytest.raises(ValueError, match=r"^q: expected shape \(2,\)"):
        arm.hand_position(np.zeros(3))
