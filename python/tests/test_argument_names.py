"""Errors name the arguments as the Python functions take them, and threads are
bounded (issue 34, item 6): ``simulate``'s ``x``, ``u``, ``K`` (not the core's
``states``, ``controls``, ``gains``), ``solve_many``'s ``u_inits[i]`` (not
``u_inits: start i``), and ``threads`` above 4 per core (at least 256) a ValueError
instead of a pool of that many threads (5,000 took 42 s for 50 trials)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from conftest import double_integrator

import ilqr


@pytest.fixture(scope="module")
def solved():
    problem = double_integrator(10)
    return problem, ilqr.solve(problem)


@pytest.mark.parametrize("key", ["x", "u", "K"])
def test_simulate_names_a_non_finite_input_as_its_argument(solved, key):
    problem, result = solved
    parts = {"x": np.array(result.x), "u": np.array(result.u), "K": np.array(result.K)}
    parts[key].flat[1] = np.nan
    with pytest.raises(ValueError, match=rf"^{key}: entry 1 is not finite \(NaN\)"):
        ilqr.simulate(problem, parts, trials=2)


def test_solve_many_names_a_non_finite_start_by_its_index(solved):
    problem, _ = solved
    u = np.zeros((3, 10, 1))
    u[1, 3, 0] = np.nan
    with pytest.raises(ValueError, match=r"^u_inits\[1\]: .*entry 3 is not finite") as e:
        ilqr.solve_many(problem, u_inits=u)
    assert "start 1" not in str(e.value)


@pytest.mark.parametrize("call", ["simulate", "solve_many"])
def test_threads_beyond_the_limit_are_a_value_error_naming_threads(solved, call):
    problem, result = solved
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"^threads: must be at most \d+ .*got 5000"):
        if call == "simulate":
            ilqr.simulate(problem, result, trials=50, threads=5000)
        else:
            ilqr.solve_many(problem, u_inits=np.zeros((2, 10, 1)), threads=5000)
    assert time.perf_counter() - start < 5.0


def test_threads_up_to_the_limit_still_run(solved):
    problem, result = solved
    sim = ilqr.simulate(problem, result, trials=4, threads=256)
    assert sim.trials == 4
