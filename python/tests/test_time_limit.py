"""``max_time``: a wall-clock limit that ends the solve within one iteration,
with status ``time_limit`` and the best iterate so far."""

from __future__ import annotations

import numpy as np
import pytest

import ilqr


def test_max_time_ends_the_solve_after_one_iteration_past_it():
    problem = ilqr.problems.muscle_arm_reach()
    start = problem.rollout(np.full((problem.horizon, 6), 0.1)).cost
    r = ilqr.solve(problem, max_time=1e-9)
    assert r.status == "time_limit" and not r.success and r.nit == 1
    assert r.cost <= start
    assert "time limit" in r.message


def test_a_limit_not_reached_changes_nothing_and_a_bad_one_is_named():
    problem = ilqr.problems.pendulum_swing_up()
    free, limited = ilqr.solve(problem), ilqr.solve(problem, max_time=1e6)
    assert (limited.status, limited.nit, limited.cost) == (free.status, free.nit, free.cost)
    assert "time_limit" in ilqr._ilqr.STATUSES
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(ValueError, match="max_time"):
            ilqr.solve(problem, max_time=bad)


def test_solve_many_takes_max_time_and_names_itself_in_its_messages():
    problem = ilqr.problems.muscle_arm_reach()
    starts = ilqr.random_initial_controls(problem, 3, seed=1)
    batch = ilqr.solve_many(problem, starts, max_time=1e-9, threads=2)
    assert [r.status for r in batch.results] == ["time_limit"] * 3
    assert all(r.nit == 1 for r in batch.results)
    with pytest.raises(TypeError, match=r"^solve_many\(\) got an unexpected keyword argument"):
        ilqr.solve_many(problem, starts, speed=2.0)
    with pytest.raises(TypeError, match=r"^solve\(\) got an unexpected keyword argument"):
        ilqr.solve(problem, speed=2.0)
