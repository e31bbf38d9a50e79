"""A guess of the movement's states (issue 27, ``x_init``): tracked from x0
by the feedback of its own linearisation into the first nominal."""

from __future__ import annotations

import numpy as np
import pytest

import ilqr


def test_the_optimum_as_a_guess_is_kept_and_its_states_alone_guide_the_solve():
    p = ilqr.problems.pendulum_swing_up()
    cold = ilqr.solve(p)
    kept = ilqr.solve(p, u_init=cold.u, x_init=cold.x)
    assert kept.success and kept.nit <= 1
    assert kept.cost_history[0] == cold.cost
    guided = ilqr.solve(p, x_init=cold.x)
    assert guided.success
    assert guided.cost_history[0] < 0.01 * cold.cost_history[0]
    assert guided.nit < cold.nit
    assert guided.cost == pytest.approx(cold.cost, rel=1e-8)


def test_an_unstable_system_from_a_guess_starts_near_it():
    # x' = 1.5 x + u from 1: zero controls run away to 1.5**40
    p = ilqr.Problem(
        ilqr.LinearDynamics([[1.5]], [[1.0]]),
        ilqr.QuadraticCost(Q=[1.0], R=[0.1], Qf=[1.0], x_target=[0.0], dt=1.0),
        x0=[1.0],
        horizon=40,
    )
    guess = 0.5 ** np.arange(41.0)[:, None]
    r = ilqr.solve(p, x_init=guess)
    assert r.success and r.cost_history[0] < 10.0
    assert ilqr.solve(p).cost_history[0] > 1e10


def test_a_bad_guess_is_named():
    p = ilqr.problems.pendulum_swing_up()
    with pytest.raises(ValueError, match=r"x_init: expected shape \(201, 2\)"):
        ilqr.solve(p, x_init=np.zeros((5, 2)))
    bad = np.zeros((201, 2))
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="x_init"):
        ilqr.solve(p, x_init=bad)
