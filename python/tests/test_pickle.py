"""Every class of the package pickles and deep-copies (for multiprocessing and
cluster use), giving objects that solve to bit-identical results."""

from __future__ import annotations

import copy
import pathlib
import pickle

import numpy as np
import pytest
from conftest import A2, B2

import ilqr


# module-level callables pickle (by reference); lambdas do not
def step(x, u):
    return A2 @ x + B2 @ u


def step_jacobian(x, u):
    return A2, B2


def xdot(x, u):
    return np.array([x[1], u[0] - 0.1 * x[1]])


def xdot_jacobian(x, u):
    return np.array([[0.0, 1.0], [0.0, -0.1]]), np.array([[0.0], [1.0]])


def xdot_jacobian_along(xs, us):
    fx, fu = xdot_jacobian(xs[0], us[0])
    return np.broadcast_to(fx, (len(xs), 2, 2)), np.broadcast_to(fu, (len(xs), 2, 1))


def running(x, u):
    return float(0.01 * u @ u)


def terminal(x):
    return float((x - [1.0, 0.0]) @ (x - [1.0, 0.0]))


def running_k(x, u, k):
    return float(0.01 * (1.0 + k / 12) * u @ u + 0.1 * (1.0 - np.cos(x[0])))


def gradient_k(x, u, k):
    return np.array([0.1 * np.sin(x[0]), 0.0]), 0.02 * (1.0 + k / 12) * u


def hessian_k(x, u, k):
    return np.diag([0.1 * np.cos(x[0]), 0.0]), 0.02 * (1.0 + k / 12) * np.eye(1), None


def gradient_along(xs, us, ks):
    gx = np.stack([0.1 * np.sin(xs[:, 0]), np.zeros(len(xs))], axis=1)
    return gx, 0.02 * (1.0 + ks[:, None] / 12) * us


def terminal_gradient(x):
    return 2.0 * (x - [1.0, 0.0])


COST = ilqr.QuadraticCost(Q=[0.5, 0.1], R=[1e-2], Qf=[[2.0, 0.3], [0.3, 1.0]], x_target=[1, 0])


def _problem(dynamics, objective=COST, **kw):
    return ilqr.Problem(dynamics, objective, x0=[0.0, 0.0], horizon=12, **kw)


# every class: a problem that uses it
PROBLEMS = {
    "LinearDynamics": lambda: _problem(ilqr.LinearDynamics(A2, B2, c=[0.01, 0.0])),
    "LinearDynamics time-varying": lambda: _problem(
        ilqr.LinearDynamics(np.stack([A2 * (1 + 0.01 * k) for k in range(12)]), np.stack([B2] * 12))
    ),
    "LinearDynamics transposed": lambda: _problem(ilqr.LinearDynamics(A2.T.copy().T, B2)),
    "QuadraticCost dt": lambda: _problem(
        ilqr.LinearDynamics(A2, B2),
        ilqr.QuadraticCost(Q=[1, 1], R=[0.1], Qf=[1, 1], x_target=[1, 0], dt=0.1),
    ),
    "QuadraticCost reference": lambda: _problem(
        ilqr.LinearDynamics(A2, B2),
        ilqr.QuadraticCost(
            Q=[1, 1],
            R=[0.1],
            Qf=[1, 1],
            x_ref=np.linspace([0.0, 0.0], [1.0, 0.5], 13),
            u_ref=np.linspace([0.2], [-0.2], 12),
        ),
    ),
    "Cost": lambda: _problem(ilqr.LinearDynamics(A2, B2), ilqr.Cost(running, terminal)),
    "Cost with derivatives": lambda: _problem(
        ilqr.LinearDynamics(A2, B2),
        ilqr.Cost(running_k, terminal, gradient_k, hessian_k, terminal_gradient=terminal_gradient),
    ),
    "Cost vectorized": lambda: _problem(
        ilqr.LinearDynamics(A2, B2),
        ilqr.Cost(running_k, terminal, gradient=gradient_along, vectorized=True),
    ),
    "DiscreteDynamics": lambda: _problem(ilqr.DiscreteDynamics(step, 2, 1)),
    "DiscreteDynamics jacobian": lambda: _problem(
        ilqr.DiscreteDynamics(step, 2, 1, jacobian=step_jacobian)
    ),
    "ContinuousDynamics": lambda: _problem(ilqr.ContinuousDynamics(xdot, 2, 1), dt=0.1),
    "ContinuousDynamics jacobian nq": lambda: _problem(
        ilqr.ContinuousDynamics(xdot, 2, 1, jacobian=xdot_jacobian, nq=1),
        dt=0.1,
        integrator="semi-implicit-euler",
        bounds=(-2.0, [3.0]),
    ),
    "ContinuousDynamics vectorized jacobian": lambda: _problem(
        ilqr.ContinuousDynamics(xdot, 2, 1, jacobian=xdot_jacobian_along, vectorized=True),
        dt=0.1,
    ),
    "Pendulum": lambda: ilqr.problems.pendulum_swing_up(
        dynamics=ilqr.models.Pendulum(mass=1.3, friction=0.02), horizon=60
    ),
    "TorqueArm": lambda: ilqr.problems.torque_arm_reach(
        dynamics=ilqr.models.TorqueArm(mass=(1.5, 0.9))
    ),
    "MuscleArm": lambda: ilqr.problems.muscle_arm_reach(
        dynamics=ilqr.models.MuscleArm(vmax=-6.0, joint_max=(3.0, 3.1)), horizon=20
    ),
}
PROBLEMS.update(
    {
        f"problems.{name}": getattr(ilqr.problems, name)
        for name in ilqr.problems.__all__
        if name != "chain_reach"  # takes a model: below
    }
)
MODELS = pathlib.Path(__file__).resolve().parents[2] / "models"
PROBLEMS.update(
    {
        "problems.chain_reach target": lambda: ilqr.problems.chain_reach(
            ilqr.models.from_file(MODELS / "elbow.json"), [0.5], target=[1.5], horizon=30
        ),
        "problems.chain_reach hand": lambda: ilqr.problems.chain_reach(
            ilqr.models.from_file(MODELS / "paper_arm.json"),
            [0.2, 0.5],
            hand=[0.1, 0.45],
            terminal_velocity_weight=0.1,
            horizon=30,
        ),
    }
)

ROUND_TRIPS = {
    "pickle": lambda obj: pickle.loads(pickle.dumps(obj)),
    "pickle protocol 2": lambda obj: pickle.loads(pickle.dumps(obj, protocol=2)),
    "deepcopy": copy.deepcopy,
}


def _same(a, b):
    assert a.status == b.status and a.nit == b.nit
    assert a.cost == b.cost
    for key in ("x", "u", "K", "k", "cost_history"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


@pytest.mark.parametrize("how", ROUND_TRIPS)
@pytest.mark.parametrize("name", PROBLEMS)
def test_a_problem_round_trips_and_solves_bit_identically(name, how):
    p = PROBLEMS[name]()
    q = ROUND_TRIPS[how](p)
    assert q is not p and type(q.dynamics) is type(p.dynamics)
    assert type(q.objective) is type(p.objective)
    assert repr(q) == repr(p)
    _same(ilqr.solve(p, max_iter=30), ilqr.solve(q, max_iter=30))


@pytest.mark.parametrize("how", ROUND_TRIPS)
@pytest.mark.parametrize("name", PROBLEMS)
def test_each_part_round_trips_on_its_own(name, how):
    p = PROBLEMS[name]()
    for part in (p.dynamics, p.objective):
        q = ROUND_TRIPS[how](part)
        assert type(q) is type(part) and q is not part
        assert repr(q) == repr(part)
        for attr in (
            "state_dim",
            "control_dim",
            "steps",
            "params",
            "Q",
            "R",
            "Qf",
            "x_target",
            "x_ref",
            "u_ref",
        ):
            if hasattr(part, attr):
                a, b = getattr(part, attr), getattr(q, attr)
                if isinstance(a, dict):
                    assert a.keys() == b.keys()
                    for k in a:
                        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
                else:
                    np.testing.assert_array_equal(a, b, err_msg=attr)


@pytest.mark.parametrize(
    "model", [ilqr.models.Pendulum, ilqr.models.TorqueArm, ilqr.models.MuscleArm]
)
def test_models_pickle_by_their_parameters(model):
    m = model()
    data = pickle.dumps(m)
    assert b"lambda" not in data
    assert pickle.loads(data).params.keys() == m.params.keys()


@pytest.mark.parametrize(
    "make",
    [
        lambda: ilqr.DiscreteDynamics(lambda x, u: x, 2, 1),
        lambda: ilqr.ContinuousDynamics(lambda x, u: x, 2, 1),
        lambda: ilqr.DiscreteDynamics(step, 2, 1, jacobian=lambda x, u: (A2, B2)),
        lambda: ilqr.Cost(lambda x, u: 0.0, terminal),
    ],
)
def test_objects_holding_lambdas_raise_the_usual_pickling_error(make):
    with pytest.raises((pickle.PicklingError, AttributeError, TypeError)):
        pickle.dumps(make())


def test_copies_share_the_callables():
    d = ilqr.DiscreteDynamics(step, 2, 1)
    assert pickle.loads(pickle.dumps(d)).state_dim == 2
    # deepcopy of a function is the function itself
    ilqr.solve(_problem(copy.deepcopy(d)), max_iter=2)
