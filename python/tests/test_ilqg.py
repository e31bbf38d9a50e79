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
