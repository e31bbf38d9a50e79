"""A problem's settings are checked at construction and on assignment, with
the solve's messages (naming the argument), not first at the solve."""

from __future__ import annotations

import numpy as np
import pytest

import ilqr

A2 = np.array([[1.0, 0.1], [0.0, 1.0]])
B2 = np.array([[0.0], [0.1]])
COST = ilqr.QuadraticCost(Q=[0.0, 0.0], R=[1e-2], Qf=[1.0, 1.0], x_target=[1.0, 0.0])


def make(**kw) -> ilqr.Problem:
    args = dict(dynamics=ilqr.LinearDynamics(A2, B2), objective=COST, x0=[0.0, 0.0], horizon=10)
    args.update(kw)
    return ilqr.Problem(**args)


def pendulum(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    return np.array([x[1], 9.8 * np.sin(x[0]) + u[0]])


@pytest.mark.parametrize(
    "kw, exc, words",
    [
        (dict(x0=[0.0, 0.0, 0.0]), ValueError, ["x0", "(2,)", "(3,)"]),
        (dict(horizon=0), ValueError, ["horizon"]),
        (dict(bounds=([-1.0, -1.0], [1.0, 1.0])), ValueError, ["bounds.lower", "control"]),
        (dict(initial_control=np.nan), ValueError, ["initial_control"]),
        (dict(noise="loud"), TypeError, ["noise"]),
        (
            dict(dynamics=ilqr.ContinuousDynamics(pendulum, 2, 1), dt=0.01, integrator="rk5"),
            ValueError,
            ["integrator", "rk5"],
        ),
    ],
)
def test_a_bad_setting_raises_at_construction_naming_it(kw, exc, words):
    with pytest.raises(exc) as info:
        make(**kw)
    for w in words:
        assert w in str(info.value), str(info.value)


def test_state_sized_bounds_say_that_bounds_apply_to_the_controls():
    with pytest.raises(ValueError, match=r"bounds apply to the 1 control\(s\), not to the states"):
        make(bounds=([-1.0, -1.0], [1.0, 1.0]))


def test_a_bad_assignment_raises_naming_it_and_is_undone():
    p = make()
    for name, value, exc in [
        ("x0", [0.0], ValueError),
        ("horizon", -1, ValueError),
        ("bounds", (1.0, -1.0), ValueError),
        ("integrator", "rk4", ValueError),  # discrete dynamics are not integrated
        ("objective", "quadratic", TypeError),
    ]:
        before = getattr(p, name)
        with pytest.raises(exc, match=f"^{name}"):
            setattr(p, name, value)
        assert getattr(p, name) is before
    assert ilqr.solve(p).success


def test_settings_that_change_together_may_be_assigned_one_by_one_or_at_once():
    p = make()
    four = ilqr.LinearDynamics(np.eye(4), np.ones((4, 1)))
    cost4 = ilqr.QuadraticCost(Q=np.zeros(4), R=[1e-2], Qf=np.ones(4), x_target=np.ones(4))
    # the new dynamics make x0 and the objective wrong: their own assignments
    # follow, so the dynamics' assignment stands
    p.dynamics = four
    p.x0 = np.zeros(4)
    p.objective = cost4
    ref = ilqr.solve(make(dynamics=four, objective=cost4, x0=np.zeros(4)))
    assert np.array_equal(ilqr.solve(p).u, ref.u)
    # at once, checked together; a bad update changes nothing
    q = make()
    q.update(dynamics=four, x0=np.zeros(4), objective=cost4)
    assert np.array_equal(ilqr.solve(q).u, ref.u)
    with pytest.raises(ValueError, match="^x0"):
        q.update(dynamics=ilqr.LinearDynamics(A2, B2), x0=[0.0, 0.0, 0.0], objective=COST)
    assert q.dynamics is four and q.objective is cost4
    with pytest.raises(TypeError, match="update: unknown setting.*x_0"):
        q.update(x_0=[0.0])
