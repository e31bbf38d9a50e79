"""Tracking costs: a QuadraticCost with a per-step reference x_ref (L + 1, n),
u_ref (L, m). Tracking a feasible reference reproduces it; shifting the
reference in place is building it from the shifted rows; bad references are
named; the reference survives pickling and changes of the problem's weights;
a shifted reference warm-starts from the shifted solution."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from conftest import A2, B2
from hypothesis import given, settings
from hypothesis import strategies as st

import ilqr

WEIGHTS = {"Q": [[2.0, 0.3], [0.3, 1.0]], "R": [0.5], "Qf": [4.0, 1.0]}


def _reference(horizon: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x0, and a feasible reference of the double integrator: random controls
    rolled out from x0."""
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-1, 1, 2)
    u_ref = rng.uniform(-1, 1, (horizon, 1))
    x_ref = [x0]
    for u in u_ref:
        x_ref.append(A2 @ x_ref[-1] + B2 @ u)
    return x0, np.array(x_ref), u_ref


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), horizon=st.integers(1, 30), diagonal=st.booleans())
def test_tracking_a_feasible_reference_reproduces_it(seed: int, horizon: int, diagonal: bool):
    x0, x_ref, u_ref = _reference(horizon, seed)
    weights = {"Q": [2.0, 1.0], "R": [0.5], "Qf": [4.0, 1.0]} if diagonal else WEIGHTS
    cost = ilqr.QuadraticCost(**weights, x_target=[5.0, 5.0], x_ref=x_ref, u_ref=u_ref)
    problem = ilqr.Problem(ilqr.LinearDynamics(A2, B2), cost, x0, horizon, dt=0.1)
    res = ilqr.solve(problem)
    assert res.success, res.status
    np.testing.assert_allclose(res.u, u_ref, rtol=0, atol=1e-8)
    np.testing.assert_allclose(res.x, x_ref, rtol=0, atol=1e-8)
    assert abs(res.cost) < 1e-16


def test_the_reference_is_charged_step_by_step():
    # one state, one control, dt = 0.5: the formula by hand
    cost = ilqr.QuadraticCost(
        [2.0], [1.0], [4.0], dt=0.5, x_ref=[[1.0], [2.0], [3.0]], u_ref=[[0.5], [-0.5]]
    )
    problem = ilqr.Problem(ilqr.LinearDynamics([[1.0]], [[1.0]]), cost, [0.0], 2)
    x, u = np.array([[1.5], [2.5], [2.0]]), np.array([[0.0], [1.0]])
    expect = 0.5 * 0.5 * (2 * 0.25 + 0.25) + 0.5 * 0.5 * (2 * 0.25 + 1.5**2) + 0.5 * 4 * 1.0
    assert problem.cost(x, u) == pytest.approx(expect, rel=1e-15)


@pytest.mark.parametrize("steps", [0, 1, 3, 7, 8, 100])
def test_shifting_in_place_equals_building_from_the_shifted_rows(steps: int):
    horizon = 8
    rng = np.random.default_rng(steps)
    x_ref, u_ref = rng.normal(size=(horizon + 1, 2)), rng.normal(size=(horizon, 1))
    shifted = ilqr.QuadraticCost(**WEIGHTS, dt=0.1, x_ref=x_ref, u_ref=u_ref)
    shifted.shift_reference(steps)
    # rows move `steps` earlier, the last row fills the tail
    rows_x = np.array([x_ref[min(j + steps, horizon)] for j in range(horizon + 1)])
    rows_u = np.array([u_ref[min(i + steps, horizon - 1)] for i in range(horizon)])
    np.testing.assert_array_equal(shifted.x_ref, rows_x)
    np.testing.assert_array_equal(shifted.u_ref, rows_u)
    built = ilqr.QuadraticCost(**WEIGHTS, dt=0.1, x_ref=rows_x, u_ref=rows_u)
    dynamics = ilqr.LinearDynamics(A2, B2)
    a = ilqr.Problem(dynamics, shifted, [0.0, 0.0], horizon)
    b = ilqr.Problem(dynamics, built, [0.0, 0.0], horizon)
    for _ in range(5):
        x, u = rng.normal(size=(horizon + 1, 2)), rng.normal(size=(horizon, 1))
        assert a.cost(x, u) == b.cost(x, u)
    assert shifted.reference_steps == horizon


def test_the_getters_are_copies():
    cost = ilqr.QuadraticCost(**WEIGHTS, x_ref=np.zeros((3, 2)), u_ref=np.zeros((2, 1)))
    cost.x_ref[0, 0] = 7.0
    cost.u_ref[0, 0] = 7.0
    assert not cost.x_ref.any() and not cost.u_ref.any()
    plain = ilqr.QuadraticCost(**WEIGHTS)
    assert plain.x_ref is None and plain.u_ref is None and plain.reference_steps is None


def test_bad_references_are_named():
    good_x, good_u = np.zeros((4, 2)), np.zeros((3, 1))
    # x_ref alone tracks u_ref = 0 (test_cost_callables.py); u_ref alone has no states
    with pytest.raises(TypeError, match="x_ref: .*needs x_ref, got u_ref without x_ref"):
        ilqr.QuadraticCost(**WEIGHTS, u_ref=good_u)
    for x_ref in [np.zeros((4, 3)), np.zeros(8), np.zeros((1, 2)), np.zeros((4, 2, 1))]:
        with pytest.raises(ValueError, match=r"x_ref: expected shape \(L \+ 1, n\)"):
            ilqr.QuadraticCost(**WEIGHTS, x_ref=x_ref, u_ref=good_u)
    for u_ref in [np.zeros((4, 1)), np.zeros((3, 2)), np.zeros(3)]:
        with pytest.raises(ValueError, match=r"u_ref: expected shape \(L, m\) = \(3, 1\)"):
            ilqr.QuadraticCost(**WEIGHTS, x_ref=good_x, u_ref=u_ref)
    bad = good_x.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="x_ref: entry 5 is not finite"):
        ilqr.QuadraticCost(**WEIGHTS, x_ref=bad, u_ref=good_u)
    with pytest.raises(ValueError, match="u_ref: entry 1 is not finite"):
        ilqr.QuadraticCost(**WEIGHTS, x_ref=good_x, u_ref=[[0.0], [np.inf], [0.0]])
    with pytest.raises(TypeError, match="x_ref: expected real numbers"):
        ilqr.QuadraticCost(**WEIGHTS, x_ref=good_x.astype(complex), u_ref=good_u)
    # a reference of L steps needs a horizon of L
    cost = ilqr.QuadraticCost(**WEIGHTS, x_ref=good_x, u_ref=good_u)
    with pytest.raises(ValueError, match=r"objective: .*x_ref has L = 3 steps .*horizon = 5"):
        ilqr.Problem(ilqr.LinearDynamics(A2, B2), cost, [0.0, 0.0], 5)
    # a horizon set later: the error names the objective, so the assignment
    # stands (the objective may be replaced next) and the solve reports it
    problem = ilqr.Problem(ilqr.LinearDynamics(A2, B2), cost, [0.0, 0.0], 3)
    problem.horizon = 5
    with pytest.raises(ValueError, match=r"objective: .*x_ref has L = 3 steps .*horizon = 5"):
        ilqr.solve(problem)
    with pytest.raises(ValueError, match="objective"):
        problem.cost(np.zeros((6, 2)), np.zeros((5, 1)))
    # the shift
    with pytest.raises(ValueError, match="shift_reference: .*no tracking reference"):
        ilqr.QuadraticCost(**WEIGHTS).shift_reference(1)
    with pytest.raises(ValueError, match="steps"):
        cost.shift_reference(-1)
    with pytest.raises(TypeError, match="steps"):
        cost.shift_reference(True)


def test_the_reference_survives_pickling_and_changes_of_the_weights():
    x0, x_ref, u_ref = _reference(6, 0)
    cost = ilqr.QuadraticCost(**WEIGHTS, dt=0.2, x_ref=x_ref, u_ref=u_ref)
    cost.shift_reference(2)
    back = pickle.loads(pickle.dumps(cost))
    np.testing.assert_array_equal(back.x_ref, cost.x_ref)
    np.testing.assert_array_equal(back.u_ref, cost.u_ref)
    assert back.dt == 0.2
    assert "reference of 6 steps" in repr(back)
    problem = ilqr.Problem(ilqr.LinearDynamics(A2, B2), cost, x0, 6)
    problem.Q = [1.0, 1.0]
    np.testing.assert_array_equal(problem.objective.x_ref, cost.x_ref)
    np.testing.assert_array_equal(problem.objective.u_ref, cost.u_ref)
    problem.target = [3.0, 0.0]
    assert problem.objective.reference_steps == 6


def test_a_shifted_reach_warm_starts_from_the_shifted_solution():
    reach = ilqr.problems.torque_arm_reach()
    first = ilqr.solve(reach)
    assert first.success
    horizon, s = reach.horizon, 10
    # track the reach's own trajectory: reproduced, at a cost of ~0
    cost = ilqr.QuadraticCost(
        Q=[100.0, 100.0, 1.0, 1.0],
        R=[1e-2, 1e-2],
        Qf=[100.0, 100.0, 1.0, 1.0],
        x_ref=first.x,
        u_ref=first.u,
    )
    tracking = ilqr.Problem(reach.dynamics, cost, reach.x0, horizon, dt=reach.dt)
    again = ilqr.solve(tracking)
    np.testing.assert_allclose(again.u, first.u, atol=1e-6)
    assert again.cost < 1e-12
    # s steps later: the reference shifted in place, the solution shifted
    cost.shift_reference(s)
    tracking.x0 = first.x[s]
    u_shifted = np.concatenate([first.u[s:], np.repeat(first.u[-1:], s, axis=0)])
    warm = ilqr.solve(tracking, u_init=u_shifted)
    cold = ilqr.solve(tracking)
    assert warm.success and cold.success
    assert warm.cost == pytest.approx(cold.cost, rel=1e-8)
    np.testing.assert_allclose(warm.u, cold.u, atol=1e-6)
    assert warm.nit <= cold.nit
    # the warm start begins at the shifted solution and improves on it
    assert warm.cost < tracking.cost(tracking.rollout(u_shifted).x, u_shifted)
