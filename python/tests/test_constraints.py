"""ilqr.constraints: terminal equalities and state bounds met to 1e-8 on the
paper's problems, infeasible sets reported as such, and bad input named."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import ilqr
from ilqr.constraints import Constraint, LinearConstraint, StateBounds, terminal_state

UPRIGHT = [0.0, 0.0]


def test_a_terminal_equality_holds_on_the_pendulum():
    p = ilqr.problems.pendulum_swing_up()
    p.constraints = [terminal_state(UPRIGHT)]
    r = ilqr.solve(p)
    assert r.success, r.message
    assert r.constraint_violation <= 1e-8
    np.testing.assert_allclose(r.x[-1], UPRIGHT, rtol=0, atol=1e-8)
    assert r.outer_iterations >= 2 and r.nit >= r.outer_iterations
    assert r.multipliers[0].shape == (2,)
    # the cost is the problem's own objective at the returned controls
    assert r.cost == pytest.approx(p.rollout(r.u).cost, rel=1e-14)


def test_the_muscle_arm_ends_exactly_at_the_target_at_rest_with_its_joints_in_range():
    p = ilqr.problems.muscle_arm_reach()
    free = ilqr.solve(p)
    assert free.success and free.x[:, 1].min() < -0.5  # the elbow leaves [0, pi]
    end = np.concatenate([p.target[:2], np.zeros(8)])
    inf = np.inf
    p.constraints = [
        terminal_state(end, indices=[0, 1, 2, 3]),
        StateBounds([0, 0, -inf, -inf] + [-inf] * 6, [np.pi, np.pi, inf, inf] + [inf] * 6),
    ]
    r = ilqr.solve(p)
    assert r.success, r.message
    assert r.constraint_violation <= 1e-8
    np.testing.assert_allclose(r.x[-1, :4], end[:4], rtol=0, atol=1e-8)
    assert r.x[:, :2].min() >= -1e-8 and r.x[:, :2].max() <= np.pi + 1e-8
    assert np.all((r.u >= 0) & (r.u <= 1))  # the box bounds stay exact
    assert r.cost > free.cost
    assert r.multipliers[1].shape == (50, 4)  # the four finite sides, knot by knot
    assert np.all(r.multipliers[1] >= 0)


def test_infeasible_constraints_end_infeasible_not_converged():
    p = ilqr.problems.pendulum_swing_up()
    # upright at the end, and the final angle at least 0.5
    p.constraints = [
        terminal_state(UPRIGHT),
        StateBounds([0.5, -np.inf], [np.inf, np.inf], knots="terminal"),
    ]
    r = ilqr.solve(p, max_outer=12)
    assert r.status == "infeasible" and not r.success
    assert r.constraint_violation > 1e-3
    assert "constraint_tol" in r.message


def test_a_callable_constraint_equals_the_built_in_one_with_or_without_its_jacobian():
    p = ilqr.problems.pendulum_swing_up()
    p.constraints = [StateBounds([-np.inf, -3.5], [np.inf, 3.5])]
    reference = ilqr.solve(p)
    assert reference.success and np.abs(reference.x[:, 1]).max() <= 3.5 + 1e-8

    def speed(x, u):
        return np.array([-3.5 - x[1], x[1] - 3.5])

    def speed_jacobian(x, u):
        return np.array([[0.0, -1.0], [0.0, 1.0]]), np.zeros((2, 1))

    for jacobian in (None, speed_jacobian):
        p.constraints = [Constraint(speed, 2, kind="ineq", jacobian=jacobian)]
        r = ilqr.solve(p)
        assert r.success and r.constraint_violation <= 1e-8
        np.testing.assert_allclose(r.u, reference.u, rtol=0, atol=1e-6)
    # a terminal callable: fn(x)
    p.constraints = [Constraint(lambda x: np.asarray(x) - UPRIGHT, 2, kind="eq", stage="terminal")]
    r = ilqr.solve(p)
    assert r.success and abs(r.x[-1]).max() <= 1e-8


def test_a_linear_constraint_on_states_and_controls_at_a_range_of_knots():
    p = ilqr.problems.torque_arm_reach()
    free = ilqr.solve(p)
    # the two torques equal (u0 - u1 = 0) on knots 10 .. 19, and u0 <= 0.2 everywhere
    p.constraints = [
        LinearConstraint(np.zeros((1, 4)), [[1.0, -1.0]], kind="eq", knots=(10, 20)),
        LinearConstraint(np.zeros((1, 4)), [[1.0, 0.0]], [-0.2]),
    ]
    r = ilqr.solve(p)
    assert r.success, r.message
    assert np.abs(r.u[10:20, 0] - r.u[10:20, 1]).max() <= 1e-8
    assert r.u[:, 0].max() <= 0.2 + 1e-8 < free.u[:, 0].max()
    assert [m.shape for m in r.multipliers] == [(50, 1), (50, 1)]


def test_constraints_pickle_and_show_their_settings():
    p = ilqr.problems.pendulum_swing_up()
    p.constraints = [
        terminal_state(UPRIGHT, indices=[0]),
        StateBounds([-np.inf, -3.5], [np.inf, 3.5], knots=(0, 100)),
        LinearConstraint([[0.0, 1.0]], None, [-3.0], kind="ineq"),
    ]
    again = pickle.loads(pickle.dumps(p))
    a, b = ilqr.solve(p), ilqr.solve(again)
    np.testing.assert_array_equal(a.u, b.u)
    assert a.success and "constraints=[LinearConstraint(" in repr(p)
    assert repr(p.constraints[1]) == "StateBounds(n=2, dim=2, knots=Range(0, 100))"


def test_unconstrained_results_have_the_constrained_keys():
    r = ilqr.solve(ilqr.problems.pendulum_swing_up())
    assert r.constraint_violation == 0.0 and r.multipliers == [] and r.outer_iterations == 0


def test_bad_constraints_and_options_are_named():
    p = ilqr.problems.pendulum_swing_up()
    with pytest.raises(ValueError, match=r"constraints\[0\]: the bounds are for n = 3"):
        p.constraints = [StateBounds([0, 0, 0], [1, 1, 1])]
    with pytest.raises(ValueError, match=r"constraints\[1\]: C has 3 columns"):
        p.constraints = [terminal_state(UPRIGHT), LinearConstraint(np.eye(3))]
    with pytest.raises(ValueError, match=r"constraints\[0\]: D has 2 columns"):
        p.constraints = [LinearConstraint(np.eye(2), np.ones((2, 2)))]
    with pytest.raises(TypeError, match=r"constraints\[0\]: expected StateBounds"):
        p.constraints = [(0, 1)]
    with pytest.raises(ValueError, match="state bounds: component 0: lower = 1"):
        StateBounds([1.0, 0.0], [0.0, 1.0])
    with pytest.raises(ValueError, match="kind: expected 'eq'"):
        LinearConstraint(np.eye(2), kind="le")
    with pytest.raises(ValueError, match="knots: expected 'path', 'terminal'"):
        StateBounds([0.0], [1.0], knots="end")
    with pytest.raises(ValueError, match="knots: the range"):
        StateBounds([0.0], [1.0], knots=(5, 5))
    with pytest.raises(ValueError, match="stage: expected 'path'"):
        Constraint(lambda x, u: x, 2, stage="end")
    with pytest.raises(ValueError, match="linear constraint D: a terminal constraint"):
        LinearConstraint(np.eye(2), np.ones((2, 1)), knots="terminal")
    with pytest.raises(ValueError, match="indices: each must be in 0 .. 1"):
        terminal_state(UPRIGHT, indices=[2])
    with pytest.raises(TypeError, match="constraint_tol: an option of constrained solves"):
        ilqr.solve(p, constraint_tol=1e-6)
    p.constraints = [terminal_state(UPRIGHT)]
    with pytest.raises(ValueError, match="penalty_factor: must be finite and > 1"):
        ilqr.solve(p, penalty_factor=1.0)
    with pytest.raises(ValueError, match="constraints: solve_many does not support"):
        ilqr.solve_many(p, [np.zeros((200, 1))])
    with pytest.raises(ValueError, match="constraints: MPC does not support"):
        ilqr.MPC(p)
    with pytest.raises(ValueError, match="x_init: a guess of the states is not supported"):
        ilqr.solve(p, x_init=np.zeros((201, 2)))


def test_a_constraint_callable_that_raises_reaches_the_caller_unchanged():
    class Boom(Exception):
        pass

    def boom(x, u):
        raise Boom("from the constraint")

    p = ilqr.problems.pendulum_swing_up()
    p.constraints = [Constraint(boom, 1)]
    with pytest.raises(Boom, match="from the constraint"):
        ilqr.solve(p)
    p.constraints = [Constraint(lambda x, u: np.zeros(3), 1)]
    with pytest.raises(ValueError, match=r"constraint fn\(x, u\)"):
        ilqr.solve(p)
