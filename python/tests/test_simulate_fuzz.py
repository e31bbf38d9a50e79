"""A fuzz suite for ``ilqr.simulate`` under random noise models (issue 34,
item 7): random linear-quadratic problems, bounded or not, with random
additive (dense or per-state) or signal-dependent noise, simulated under a
solve's feedback law. Every simulation has the documented shapes, commanded
controls inside the bounds, finite costs (a linear system does not leave
its domain), a mean and standard error that are those of the trial costs, a
noise-free run equal to the rollout of the same law, and results that do not
depend on the thread count; random bad noise arguments raise ValueError or
TypeError naming the argument, never anything else.

``ILQR_FUZZ_EXAMPLES`` scales it (a tenth of the LQ fuzz's examples, at
least 10); ``scripts/fuzz`` runs it long.
"""

from __future__ import annotations

import math
import os

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ilqr

EXAMPLES = max(int(os.environ.get("ILQR_FUZZ_EXAMPLES", "300")) // 10, 10)
SETTINGS = dict(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=list(HealthCheck),
)


def random_problem(seed):
    rng = np.random.default_rng(seed)
    n, m, horizon = int(rng.integers(1, 4)), int(rng.integers(1, 3)), int(rng.integers(2, 16))
    a = np.eye(n) + 0.2 * rng.uniform(-1, 1, (n, n))
    b = rng.uniform(-1, 1, (n, m))
    kind = int(rng.integers(0, 3))
    if kind == 0:
        root = rng.uniform(-1, 1, (n, n)) * 10 ** rng.uniform(-3, 0)
        noise = ilqr.noise.additive(root @ root.T, m)
    elif kind == 1:
        noise = ilqr.noise.additive(rng.uniform(0, 1e-2, n), m)
    else:
        noise = ilqr.noise.signal_dependent(rng.uniform(0, 0.5, m), n)
    bounded = bool(rng.integers(0, 2))
    problem = ilqr.Problem(
        ilqr.LinearDynamics(a, b),
        ilqr.QuadraticCost(
            Q=rng.uniform(0, 1, n),
            R=rng.uniform(0.05, 1, m),
            Qf=rng.uniform(0.5, 5, n),
            x_target=rng.uniform(-1, 1, n),
            dt=0.1,
        ),
        x0=rng.uniform(-1, 1, n),
        horizon=horizon,
        bounds=(-0.5, 0.5) if bounded else None,
        noise=noise,
    )
    return problem, bounded, int(rng.integers(1, 12))


@settings(**SETTINGS)
@given(seed=st.integers(0, 2**32 - 1), sim_seed=st.integers(0, 2**63 - 1), open_loop=st.booleans())
def test_simulations_under_random_noise_keep_every_property(seed, sim_seed, open_loop):
    problem, bounded, trials = random_problem(seed)
    r = ilqr.solve(problem)
    n, m, horizon = len(problem.x0), r.u.shape[1], problem.horizon
    sim = ilqr.simulate(problem, r, trials=trials, seed=sim_seed, open_loop=open_loop, threads=1)
    assert sim.x.shape == (trials, horizon + 1, n) and sim.u.shape == (trials, horizon, m)
    assert sim.cost.shape == (trials,) and np.all(np.isfinite(sim.cost))
    if bounded:
        assert np.all(np.abs(sim.u) <= 0.5)
    np.testing.assert_array_equal(sim.x[:, 0], np.broadcast_to(problem.x0, (trials, n)))
    assert sim.mean_cost == np.mean(sim.cost) or math.isclose(
        sim.mean_cost, np.mean(sim.cost), rel_tol=1e-12
    )
    if trials > 1:
        sem = np.std(sim.cost, ddof=1) / math.sqrt(trials)
        assert math.isclose(sim.cost_sem, sem, rel_tol=1e-9, abs_tol=1e-300)
    else:
        assert math.isnan(sim.cost_sem)
    # the noise-free run: the open-loop rollout of its own commanded controls
    rollout = problem.rollout(sim.nominal_u)
    np.testing.assert_allclose(sim.nominal_x, rollout.x, rtol=1e-12, atol=1e-12)
    assert math.isclose(sim.nominal_cost, rollout.cost, rel_tol=1e-12, abs_tol=1e-300)
    # the same seed on two threads: the same trials
    again = ilqr.simulate(problem, r, trials=trials, seed=sim_seed, open_loop=open_loop, threads=2)
    np.testing.assert_array_equal(again.x, sim.x)
    np.testing.assert_array_equal(again.cost, sim.cost)


BAD_NOISE = [
    lambda rng, n, m: ilqr.noise.additive(-rng.uniform(0.1, 1, n), m),
    lambda rng, n, m: ilqr.noise.additive(rng.uniform(-1, 1, (n, n)) - 2 * np.eye(n), m),
    lambda rng, n, m: ilqr.noise.additive(np.full(n, np.nan), m),
    lambda rng, n, m: ilqr.noise.additive(np.ones((n, n + 1)), m),
    lambda rng, n, m: ilqr.noise.additive(np.ones(n), 0),
    lambda rng, n, m: ilqr.noise.signal_dependent(-rng.uniform(0.1, 1, m), n),
    lambda rng, n, m: ilqr.noise.signal_dependent(np.full(m, np.inf), n),
    lambda rng, n, m: ilqr.noise.signal_dependent("abc", n),
    lambda rng, n, m: ilqr.noise.signal_dependent(np.ones(m), 0),
]


@settings(**SETTINGS)
@given(seed=st.integers(0, 2**32 - 1), which=st.integers(0, len(BAD_NOISE) - 1))
def test_bad_noise_arguments_are_named_errors(seed, which):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 5)), int(rng.integers(1, 4))
    try:
        BAD_NOISE[which](rng, n, m)
    except (ValueError, TypeError) as e:
        message = str(e)
        assert any(word in message for word in ("cov", "sigma", "control_dim", "state_dim")), (
            message
        )
        assert len(message) < 400
    else:
        raise AssertionError(f"bad noise argument {which} accepted")


@settings(**SETTINGS)
@given(seed=st.integers(0, 2**32 - 1))
def test_noise_of_other_dimensions_is_refused_by_the_problem(seed):
    problem, _, _ = random_problem(seed)
    n = len(problem.x0)
    wrong = ilqr.noise.additive(np.ones(n + 1), 1)
    try:
        problem.noise = wrong
    except ValueError as e:
        assert "noise" in str(e)
    else:
        raise AssertionError("noise of another state dimension accepted")
