"""The forms control bounds may take: ``(lower, upper)``, scipy's one
``(min, max)`` pair per control, ``scipy.optimize.Bounds``; for two controls
the ambiguous 2 x 2 case is an error where it would pin a control, and a
pinned control is warned about."""

from __future__ import annotations

import numpy as np
import pytest

import ilqr


def problem(m: int, bounds=None) -> ilqr.Problem:
    """A double integrator per control: n = 2 m, driven to x = 3 (outside
    the bounds below, so that they bind)."""
    n = 2 * m
    A, B = np.eye(n), np.zeros((n, m))
    for i in range(m):
        A[2 * i, 2 * i + 1] = 0.1
        B[2 * i + 1, i] = 0.1
    cost = ilqr.QuadraticCost(
        Q=np.zeros(n), R=np.full(m, 1e-2), Qf=np.ones(n), x_target=np.full(n, 3.0)
    )
    return ilqr.Problem(ilqr.LinearDynamics(A, B), cost, x0=np.zeros(n), horizon=20, bounds=bounds)


class ScipyLikeBounds:
    """What ilqr reads of ``scipy.optimize.Bounds``: ``lb`` and ``ub``."""

    def __init__(self, lb, ub):
        self.lb, self.ub = lb, ub


def test_scipys_pair_per_control_is_the_pair_lower_upper_for_three_controls():
    ref = ilqr.solve(problem(3, bounds=([-1.0, -0.5, 0.0], [1.0, 0.5, 1.5])))
    r = ilqr.solve(problem(3, bounds=[(-1.0, 1.0), (-0.5, 0.5), (0.0, 1.5)]))
    assert r.success and np.array_equal(r.u, ref.u)
    assert np.isclose(r.u.max(axis=0), [1.0, 0.5, 1.5]).all()  # each bound binds


def test_a_pair_per_control_may_leave_a_side_open_and_one_control_is_one_pair():
    ref = ilqr.solve(problem(3, bounds=([-np.inf, -0.5, 0.0], [1.0, np.inf, np.inf])))
    r = ilqr.solve(
        problem(3, bounds=np.array([(None, 1.0), (-0.5, None), (0.0, None)], dtype=object))
    )
    assert np.array_equal(r.u, ref.u)
    one = ilqr.solve(problem(1, bounds=[(-0.5, 0.5)]))
    assert np.array_equal(one.u, ilqr.solve(problem(1, bounds=(-0.5, 0.5))).u)


@pytest.mark.parametrize("m", [1, 2, 3])
def test_scipy_bounds_are_read_by_lb_and_ub(m):
    lo, hi = -np.linspace(0.5, 1.0, m), np.linspace(1.0, 2.0, m)
    ref = ilqr.solve(problem(m, bounds=(lo, hi)))
    assert np.array_equal(ilqr.solve(problem(m, bounds=ScipyLikeBounds(lo, hi))).u, ref.u)
    scipy_optimize = pytest.importorskip("scipy.optimize")
    real = scipy_optimize.Bounds(lo, hi)
    assert np.array_equal(ilqr.solve(problem(m, bounds=real)).u, ref.u)


def test_scipys_pairs_for_two_controls_are_an_error_where_they_would_pin_both():
    # read as (lower, upper) = ((-1, 1), (-1, 1)) this pins both controls and
    # converges: the silent wrong answer of scipy's convention
    with pytest.raises(ValueError, match=r"2 controls a 2 × 2 bounds.*scipy") as info:
        ilqr.solve(problem(2, bounds=[(-1, 1), (-1, 1)]))
    assert "control 0 in [-1, 1], control 1 in [-1, 1]" in str(info.value)
    # one inverted by the (lower, upper) reading, a range by scipy's
    with pytest.raises(ValueError, match="pins or inverts"):
        ilqr.solve(problem(2, bounds=[(1.0, 2.0), (0.0, 1.0)]))


def test_the_pair_lower_upper_for_two_controls_is_unchanged():
    r = ilqr.solve(problem(2, bounds=([-1.0, -0.5], [1.0, 0.5])))
    assert r.success and np.isclose(r.u.max(axis=0), [1.0, 0.5]).all()
    assert np.array_equal(
        ilqr.solve(problem(2, bounds=np.array([[-1.0, -0.5], [1.0, 0.5]]))).u, r.u
    )


@pytest.mark.parametrize(
    "bounds",
    [(0.25, 0.25), ([0.25, -1.0], [0.25, 1.0]), ScipyLikeBounds([0.25, -1.0], [0.25, 1.0])],
)
def test_a_pinned_control_is_warned_about_and_stays_pinned(bounds):
    with pytest.warns(UserWarning, match=r"lower = upper pins control\(s\) \[0"):
        r = ilqr.solve(problem(2, bounds=bounds))
    assert (r.u[:, 0] == 0.25).all()


def test_a_pair_per_control_with_a_bad_entry_names_it():
    with pytest.raises(TypeError, match=r"bounds\[1\]"):
        ilqr.solve(problem(3, bounds=[(-1.0, 1.0), ("a", 1.0), (0.0, 1.0)]))
