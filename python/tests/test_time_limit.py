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


def _batch():
    problem = ilqr.problems.torque_arm_reach()
    return problem, ilqr.random_initial_controls(problem, 4, seed=3, range=(-1.0, 1.0))


def test_solve_many_calls_back_with_the_job_and_a_truthy_return_stops_that_job():
    problem, starts = _batch()
    seen = {}

    def callback(record):
        seen.setdefault(record["job"], []).append(record["iteration"])
        return record["job"] == 2 and record["iteration"] == 3

    batch = ilqr.solve_many(problem, starts, callback=callback, threads=2)
    assert sorted(seen) == [0, 1, 2, 3]
    for job, r in enumerate(batch.results):
        assert seen[job] == list(range(1, r.nit + 1))
    assert batch.results[2].status == "stopped" and batch.results[2].nit == 3
    alone = [ilqr.solve(problem, u_init=u) for u in starts]
    for job in (0, 1, 3):
        assert batch.results[job].status == alone[job].status
        np.testing.assert_array_equal(batch.results[job].u, alone[job].u)


def test_an_exception_in_solve_manys_callback_stops_the_batch_and_is_raised():
    problem, starts = _batch()

    class Mine(Exception):
        pass

    def callback(record):
        if record["job"] == 1:
            raise Mine("from job 1")

    with pytest.raises(Mine, match="from job 1"):
        ilqr.solve_many(problem, starts, callback=callback, threads=2)
    with pytest.raises(TypeError, match="callback"):
        ilqr.solve_many(problem, starts, callback=3)


def test_solve_manys_verbose_log_has_a_line_per_job_and_a_summary(capsys):
    problem, starts = _batch()
    batch = ilqr.solve_many(problem, starts, verbose=True, threads=2)
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 5
    jobs = sorted(int(line.split(":")[0].split()[1]) for line in lines[:4])
    assert jobs == [0, 1, 2, 3]
    for line in lines[:4]:
        job = int(line.split(":")[0].split()[1])
        assert f"after {batch.results[job].nit} iterations" in line
    converged = sum(r.success for r in batch.results)
    assert lines[4].startswith(f"solve_many: 4 solves, {converged} converged, best cost")
    # every k-th iteration of each job, prefixed by it
    ilqr.solve_many(problem, starts[:1], verbose=2)
    lines = capsys.readouterr().out.splitlines()
    assert all(line.startswith("job 0: ") for line in lines[:-1])
    assert sum(line.split()[2] == "2" for line in lines[:-1]) == 1
    ilqr.solve_many(problem, starts[:1], verbose=False)
    assert capsys.readouterr().out == ""
    with pytest.raises(TypeError, match="verbose"):
        ilqr.solve_many(problem, starts, verbose=-1)
