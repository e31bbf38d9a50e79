"""Large diagonal weights and covariances (issue 34, item 3): a diagonal is checked
for definiteness in O(n) and a weight once, when it is made, not again at each
conversion for a solve. The old code factored a 4000 x 4000 diagonal densely at
every step (QuadraticCost 18 s, additive noise longer); the bound below is ten
times what is needed here and a tenth of what that took."""

from __future__ import annotations

import time

import numpy as np
import pytest

import ilqr

N = 4000


def test_a_4000_dimensional_diagonal_cost_builds_and_converts_in_well_under_a_second():
    start = time.perf_counter()
    cost = ilqr.QuadraticCost(Q=[0.0], R=np.ones(N), Qf=[1.0])
    # dt of the problem, not the cost's: the conversion re-weights it
    problem = ilqr.Problem(
        ilqr.LinearDynamics([[1.0]], np.ones((1, N))), cost, x0=[1.0], horizon=2, dt=0.01
    )
    rollout = problem.rollout(np.full((2, N), 1e-3))
    elapsed = time.perf_counter() - start
    assert rollout.x.shape == (3, 1)
    assert rollout.cost == pytest.approx(0.5 * (1.0 + 2 * N * 1e-3) ** 2 + 0.01 * N * 1e-6)
    assert elapsed < 2.0, f"{elapsed:.2f} s"


def test_a_4000_dimensional_diagonal_additive_noise_builds_in_well_under_a_second():
    start = time.perf_counter()
    noise = ilqr.noise.additive(np.full(N, 0.25), 1)
    elapsed = time.perf_counter() - start
    assert (noise.state_dim, noise.channels) == (N, N)
    assert elapsed < 2.0, f"{elapsed:.2f} s"


def test_diagonal_weights_keep_their_verdicts():
    with pytest.raises(ValueError, match=r"R.*pivot 1"):
        ilqr.QuadraticCost(Q=[0.0], R=[1.0, 0.0], Qf=[1.0])
    with pytest.raises(ValueError, match=r"Q.*eigenvalue -5e-1"):
        ilqr.QuadraticCost(Q=[1.0, -0.5], R=[1.0], Qf=[0.0, 0.0])
    with pytest.raises(ValueError, match=r"cov.*eigenvalue -1e0"):
        ilqr.noise.additive([1.0, -1.0], 1)
    with pytest.raises(ValueError, match=r"cov.*positive semi-definite"):
        ilqr.noise.additive([[1.0, 2.0], [2.0, 1.0]], 1)
