"""A zero gradient is not a minimum (issue 30, item 8): every method used to
report ``success=True`` at cost 0 for ``-u**2 + u**4`` from ``u = 0``, where
the minimum is -0.75."""

from __future__ import annotations

import numpy as np
import pytest

import ilqr


def quartic(a):
    return ilqr.Problem(
        dynamics=ilqr.LinearDynamics([[1.0]], [[1.0]]),
        objective=ilqr.Cost(lambda x, u: a * u[0] ** 2 + u[0] ** 4, lambda x: 0.0),
        x0=[0.0],
        horizon=3,
    )


@pytest.mark.parametrize("method", ilqr.METHODS)
def test_a_maximum_with_zero_gradient_is_no_success(method):
    r = ilqr.solve(quartic(-1.0), method=method)
    assert r.status == "stationary_point" and not r.success
    assert r.nit == 0 and r.cost == 0.0
    assert "not a minimum" in r.message


@pytest.mark.parametrize("method", ilqr.METHODS)
def test_a_minimum_with_zero_gradient_is_still_a_success(method):
    r = ilqr.solve(quartic(1.0), method=method)
    assert r.success and r.nit == 0, r.message


def test_from_elsewhere_the_minimum_is_found():
    r = ilqr.solve(quartic(-1.0), u_init=[[0.3], [-0.2], [0.1]])
    assert r.success
    assert r.cost == pytest.approx(-0.75, abs=1e-9)
    np.testing.assert_allclose(np.abs(r.u), np.sqrt(0.5), atol=1e-6)
