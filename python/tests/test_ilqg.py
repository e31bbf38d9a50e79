"""method="ilqg": ILQR without noise, the closed form on a linear system with
multiplicative noise, a callable noise equal to the built-in one, and the
simulated cost of its policy equal to its expected cost."""

from __future__ import annotations

import numpy as np
import pytest

import ilqr

A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])


def linear(noise=None, horizon=30):
    return ilqr.Problem(
        ilqr.LinearDynamics(A, B),
        ilqr.QuadraticCost(Q=[0.0, 0.0], R=[1e-2], Qf=[10.0, 1.0], x_target=[1.0, 0.0]),
        x0=[0.0, 0.0],
        horizon=horizon,
        dt=0.1,
        noise=noise,
    )


def test_without_noise_ilqg_is_ilqr():
    for p in (ilqr.problems.pendulum_swing_up(), ilqr.problems.muscle_arm_reach()):
        a, b = ilqr.solve(p, method="ilqr"), ilqr.solve(p, method="ilqg")
        for key in ("x", "u", "K", "cost_history"):
            np.testing.assert_array_equal(a[key], b[key])
        assert (a.nit, a.status) == (b.nit, b.status)
        assert a.expected_cost is None and b.expected_cost is None
    assert "ilqg" in ilqr.METHODS


def closed_form(sigma: float, horizon: int, dt: float = 0.1):
    """Gains and control penalty of x' = A x + B u (1 + σ ξ), cost as in linear()."""
    q, r, qf = np.zeros((2, 2)), np.array([[1e-2]]), np.diag([10.0, 1.0])
    s, gains, penalty = qf, [], []
    for _ in range(horizon):
        c = sigma * B
        w = c.T @ s @ c
        h = r * dt + B.T @ s @ B + w
        g = B.T @ s @ A
        gains.append(-np.linalg.solve(h, g))
        penalty.append(w)
        s = q * dt + A.T @ s @ A - g.T @ np.linalg.solve(h, g)
    return gains[::-1], penalty[::-1]


@pytest.mark.parametrize("sigma", [0.2, 0.8])
def test_multiplicative_noise_matches_the_closed_form(sigma):
    p = linear(ilqr.noise.signal_dependent([sigma], 2))
    res = ilqr.solve(p, method="ilqg")
    assert res.success
    gains, penalty = closed_form(sigma, 30)
    np.testing.assert_allclose(res.K, np.array(gains), rtol=1e-9, atol=1e-12)
    extra = sum(0.5 * float(u @ w @ u) for u, w in zip(res.u, penalty))
    assert res.expected_cost == pytest.approx(res.cost + extra, rel=1e-9)
    # ILQR ignores the noise: a lower cost, a higher expected one
    plain = ilqr.solve(p, method="ilqr")
    assert plain.expected_cost is None and plain.cost < res.cost
    assert plain.cost + sum(0.5 * float(u @ w @ u) for u, w in zip(plain.u, penalty)) > (
        res.expected_cost
    )


def test_a_callable_noise_gives_the_built_in_result():
    sigma = 0.5

    def directions(x, u, k):
        return None, np.array([[sigma * u[0]]])

    built_in = ilqr.solve(linear(ilqr.noise.signal_dependent([sigma], 2)), method="ilqg")
    by_callable = ilqr.solve(linear(ilqr.noise.Noise(directions, 2, 1, 1)), method="ilqg")
    np.testing.assert_allclose(by_callable.u, built_in.u, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(by_callable.K, built_in.K, rtol=1e-6, atol=1e-9)
    assert by_callable.expected_cost == pytest.approx(built_in.expected_cost, rel=1e-8)


def test_the_simulated_cost_is_the_expected_cost():
    p = linear(ilqr.noise.signal_dependent([0.6], 2))
    res = ilqr.solve(p, method="ilqg")
    sim = ilqr.simulate(p, res, trials=20000, seed=3)
    assert abs(sim.mean_cost - res.expected_cost) < 3 * sim.cost_sem
    assert res.expected_cost - res.cost > 10 * sim.cost_sem


def test_an_exception_in_a_callable_noise_reaches_the_caller():
    class Boom(Exception):
        pass

    def directions(x, u, k):
        raise Boom("from the noise")

    with pytest.raises(Boom, match="from the noise"):
        ilqr.solve(linear(ilqr.noise.Noise(directions, 2, 1, 1)), method="ilqg")


def test_the_objective_history_and_the_deterministic_one_beside_it():
    p = ilqr.problems.muscle_arm_reach()
    p.noise = ilqr.noise.signal_dependent([0.5] * 6, state_dim=len(p.x0))
    res = ilqr.solve(p, method="ilqg", mu_init=1.0)
    history, deterministic = res.cost_history, res.deterministic_cost_history
    assert history.shape == deterministic.shape == (res.nit + 1,)
    assert np.all(np.diff(history) <= 0.0)
    assert history[-1] == res.expected_cost and deterministic[-1] == res.cost
    assert res.expected_cost_estimate == "linearized" and res.expected_cost_std_error is None
    # the same controls report the same expected cost at any mu
    at = [
        ilqr.solve(p, res.u, method="ilqg", max_iter=0, mu_init=mu).expected_cost
        for mu in (0.0, 1e4)
    ]
    assert at[0] == at[1]
    plain = ilqr.solve(p)
    np.testing.assert_array_equal(plain.cost_history, plain.deterministic_cost_history)
    assert plain.expected_cost_estimate is None and plain.expected_cost_std_error is None


def test_the_sampled_objective_is_simulates_mean_on_its_seed():
    p = linear(ilqr.noise.signal_dependent([0.6], 2))
    p.bounds = ([-0.5], [0.5])
    warm = ilqr.solve(p, method="ilqg")
    res = ilqr.solve(p, warm.u, method="ilqg", noise_samples=64)
    assert not res.success and res.expected_cost_estimate == "sampled"
    own = ilqr.simulate(p, res, trials=64, seed=ilqr.noise.SAMPLE_SEED)
    assert res.cost_history[-1] == pytest.approx(own.mean_cost, rel=1e-12)
    assert np.all(np.diff(res.cost_history) <= 0.0)
    # the reported expected cost: fresh trials, with their standard error
    assert res.expected_cost_std_error > 0.0
    check = ilqr.simulate(p, res, trials=4000, seed=5)
    both = np.hypot(res.expected_cost_std_error, check.cost_sem)
    assert abs(res.expected_cost - check.mean_cost) < 3 * both
    with pytest.raises(ValueError, match="noise_samples"):
        ilqr.solve(p, method="ilqg", noise_samples=2.5)
