"""Inputs that used to be accepted wrongly or rejected with unhelpful
messages: complex and boolean data, huge or boolean counts, bad
initial controls, inverted joint ranges, mismatched time-varying dynamics."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import A2, B2, double_integrator

import ilqr

COST = ilqr.QuadraticCost(Q=[0, 0], R=[1e-2], Qf=[1, 1], x_target=[1, 0])
LIN = ilqr.LinearDynamics(A2, B2)


def problem(**kw):
    args = dict(dynamics=LIN, objective=COST, x0=[0.0, 0.0], horizon=10)
    args.update(kw)
    return ilqr.Problem(**args)


def _complex(a):
    return np.asarray(a, dtype=float) + 0j


def _bool(a):
    return np.ones_like(np.asarray(a, dtype=float), dtype=bool)


# every array argument: (name, a call taking the value)
ARRAY_ARGUMENTS = {
    "A": lambda v: ilqr.LinearDynamics(v, B2),
    "B": lambda v: ilqr.LinearDynamics(A2, v),
    "c": lambda v: ilqr.LinearDynamics(A2, B2, c=v),
    "Q": lambda v: ilqr.QuadraticCost(Q=v, R=[1], Qf=[1, 1]),
    "R": lambda v: ilqr.QuadraticCost(Q=[1, 1], R=v, Qf=[1, 1]),
    "Qf": lambda v: ilqr.QuadraticCost(Q=[1, 1], R=[1], Qf=v),
    "x_target": lambda v: ilqr.QuadraticCost(Q=[1, 1], R=[1], Qf=[1, 1], x_target=v),
    "x0": lambda v: ilqr.solve(problem(x0=v)),
    "bounds.lower": lambda v: ilqr.solve(problem(bounds=(v, None))),
    "bounds.upper": lambda v: ilqr.solve(problem(bounds=(None, v))),
    "initial_control": lambda v: ilqr.solve(problem(initial_control=v)),
    "u_init": lambda v: ilqr.solve(problem(), u_init=v),
    "u": lambda v: problem().rollout(v),
    "x": lambda v: problem().cost(v, np.zeros((10, 1))),
    "mass": lambda v: ilqr.models.TorqueArm(mass=v),
    "gravity": lambda v: ilqr.models.Pendulum(gravity=v),
}
VALID = {
    "A": A2,
    "B": B2,
    "c": [0.0, 0.0],
    "Q": [1.0, 1.0],
    "R": [1.0],
    "Qf": [1.0, 1.0],
    "x_target": [1.0, 0.0],
    "x0": [0.0, 0.0],
    "bounds.lower": [-1.0],
    "bounds.upper": [1.0],
    "initial_control": [0.5],
    "u_init": np.zeros((10, 1)),
    "u": np.zeros((10, 1)),
    "x": np.zeros((11, 2)),
    "mass": [1.4, 1.0],
    "gravity": 9.8,
}


@pytest.mark.parametrize("name", ARRAY_ARGUMENTS)
@pytest.mark.parametrize("kind", ["complex", "bool"])
def test_complex_and_boolean_arrays_are_rejected_naming_the_argument(name, kind):
    value = _complex(VALID[name]) if kind == "complex" else _bool(VALID[name])
    with pytest.raises(TypeError, match=kind if kind == "complex" else "bool") as info:
        ARRAY_ARGUMENTS[name](value)
    assert name.split(".")[0] in str(info.value)


@pytest.mark.parametrize("name", ARRAY_ARGUMENTS)
def test_integer_arrays_stay_accepted(name):
    value = VALID[name]
    if name in ("Q", "R", "Qf", "B", "u", "u_init", "x", "x0"):
        value = np.asarray(value).astype(np.int64)
    ARRAY_ARGUMENTS[name](value)


@pytest.mark.parametrize("value", [1j, complex(1, 0), np.complex128(2), True, np.bool_(True)])
def test_complex_and_boolean_scalars_are_rejected(value):
    with pytest.raises(TypeError, match="gravity"):
        ilqr.models.Pendulum(gravity=value)
    with pytest.raises(TypeError, match="x0"):
        ilqr.solve(problem(x0=value))


def _ret(kind, a):
    return _complex(a) if kind == "complex" else _bool(a)


@pytest.mark.parametrize("kind", ["complex", "bool"])
def test_complex_and_boolean_callable_results_are_rejected(kind):
    f = ilqr.DiscreteDynamics(lambda x, u: _ret(kind, A2 @ x + B2 @ u), 2, 1)
    with pytest.raises(TypeError, match="dynamics f"):
        ilqr.solve(problem(dynamics=f))
    fc = ilqr.ContinuousDynamics(lambda x, u: _ret(kind, x), 2, 1)
    with pytest.raises(TypeError, match="dynamics f"):
        ilqr.solve(problem(dynamics=fc, dt=0.1))
    jac = ilqr.DiscreteDynamics(
        lambda x, u: A2 @ x + B2 @ u, 2, 1, jacobian=lambda x, u: (_ret(kind, A2), B2)
    )
    with pytest.raises(TypeError, match="jacobian"):
        ilqr.solve(problem(dynamics=jac))
    for scalar in [1.0 + 0j, np.complex128(1.0)] if kind == "complex" else [True, np.bool_(1)]:
        cost = ilqr.Cost(lambda x, u, s=scalar: s, lambda x: float(x @ x))
        with pytest.raises(TypeError, match="running"):
            ilqr.solve(problem(objective=cost))
        cost = ilqr.Cost(lambda x, u: float(u @ u), lambda x, s=scalar: s)
        with pytest.raises(TypeError, match="terminal"):
            ilqr.solve(problem(objective=cost))


def test_numpy_and_integer_cost_values_stay_accepted():
    cost = ilqr.Cost(lambda x, u: np.array(u @ u), lambda x: np.float64((x - 1) @ (x - 1)))
    assert ilqr.solve(problem(objective=cost)).success
    cost = ilqr.Cost(lambda x, u: np.float32(u @ u), lambda x: 0)
    assert ilqr.solve(problem(objective=cost), max_iter=2).status in ilqr._ilqr.STATUSES


# --- counts ------------------------------------------------------------------


@pytest.mark.parametrize("value", [10**9, 10**10, 2**63, 2**64, 2**70])
def test_a_huge_horizon_is_a_value_error_saying_it_is_too_large(value):
    # 10**9 used to abort the interpreter in the allocator; the core now
    # checks the memory first (from Solver::new), naming the horizon
    pattern = "horizon.*(too large|more memory than can be addressed|GiB)"
    with pytest.raises(ValueError, match=pattern):
        ilqr.solve(problem(horizon=value))


@pytest.mark.parametrize("value", [2**53, 2**53 + 1, 2**63, 2**64, 2**70])
def test_a_huge_max_iter_is_a_value_error_saying_it_is_too_large(value):
    with pytest.raises(ValueError, match="max_iter.*too large") as info:
        ilqr.solve(problem(), max_iter=value)
    assert str(value) in str(info.value)  # not rounded


def test_max_iter_up_to_2_53_minus_1_is_accepted():
    assert ilqr.solve(problem(), max_iter=2**53 - 1).success


@pytest.mark.parametrize("value", [True, False, np.bool_(True)])
def test_a_bool_is_not_a_count(value):
    with pytest.raises(TypeError, match="horizon.*bool"):
        ilqr.solve(problem(horizon=value))
    with pytest.raises(TypeError, match="max_iter.*bool"):
        ilqr.solve(problem(), max_iter=value)


def test_numpy_integers_stay_counts():
    r = ilqr.solve(problem(horizon=np.int64(10)), max_iter=np.int32(5))
    assert r.u.shape == (10, 1)


@pytest.mark.parametrize("value", [2.0, "10", None])
def test_a_non_integer_horizon_is_a_type_error(value):
    with pytest.raises(TypeError, match="horizon"):
        ilqr.solve(problem(horizon=value))


# --- initial_control -----------------------------------------------------------


@pytest.mark.parametrize("value", ["abc", {}, {"a": 1}, object(), [[0.1, 0.2]]])
def test_a_bad_initial_control_is_an_error_naming_it(value):
    with pytest.raises((TypeError, ValueError), match="initial_control"):
        ilqr.solve(problem(initial_control=value))


@pytest.mark.parametrize("value", [np.nan, np.inf, [np.nan]])
def test_a_non_finite_initial_control_is_reported_as_initial_control(value):
    with pytest.raises(ValueError, match="initial_control") as info:
        ilqr.solve(problem(initial_control=value))
    assert "u_init" not in str(info.value)


def test_initial_control_is_still_used_when_u_init_is_none():
    p = problem(initial_control=0.3)
    ref = ilqr.solve(problem(), u_init=np.full((10, 1), 0.3), max_iter=0)
    r = ilqr.solve(p, max_iter=0)
    assert r.cost == ref.cost
    # a bad initial_control is refused at its assignment, which is undone
    with pytest.raises(ValueError, match="initial_control: must be finite"):
        p.initial_control = np.nan
    assert p.initial_control == 0.3


# --- other messages --------------------------------------------------------------


@pytest.mark.parametrize("vmax", [0, 0.0, 1.0, np.nan])
def test_a_non_negative_vmax_names_vmax_and_says_it_must_be_negative(vmax):
    with pytest.raises(ValueError, match="vmax: must be negative") as info:
        ilqr.models.MuscleArm(vmax=vmax)
    assert "-vmax" not in str(info.value)


@pytest.mark.parametrize("bounds", [[-1, 1], (-1, 1), np.array([-1.0, 1.0]), [[-1.0], [1.0]]])
def test_bounds_are_any_pair(bounds):
    ref = ilqr.solve(problem(bounds=(-1.0, 1.0)))
    r = ilqr.solve(problem(bounds=bounds))
    assert r.cost == ref.cost


@pytest.mark.parametrize("bounds", [[-1, 0, 1], "ab", {"lower": -1, "upper": 1}, 1.0])
def test_bounds_that_are_not_a_pair_are_rejected(bounds):
    with pytest.raises(TypeError, match="bounds"):
        ilqr.solve(problem(bounds=bounds))


def test_tol_and_cost_tol_together_are_rejected_as_the_same_option():
    with pytest.raises(TypeError, match="tol.*cost_tol.*same option"):
        ilqr.solve(problem(), tol=1e-9, cost_tol=1e-9)
    assert ilqr.solve(problem(), tol=1e-9).success
    assert ilqr.solve(problem(), cost_tol=1e-9).success


@pytest.mark.parametrize("value", [True, 1j, "small", [1.0]])
def test_an_option_must_be_a_real_number(value):
    with pytest.raises(TypeError, match="mu_init"):
        ilqr.solve(problem(), mu_init=value)
    with pytest.raises(TypeError, match="tol"):
        ilqr.solve(problem(), tol=value)


# --- values that are rejected --------------------------------------------------


@pytest.mark.parametrize(
    "joint_min, joint_max", [((2, 2), (0, 0)), ((0, 1), (1, 1)), ((0, 0), (3, -1))]
)
def test_an_inverted_joint_range_is_rejected_naming_joint_min(joint_min, joint_max):
    with pytest.raises(ValueError, match="joint_min.*joint_max"):
        ilqr.models.MuscleArm(joint_min=joint_min, joint_max=joint_max)


def _time_varying(steps):
    return ilqr.LinearDynamics(np.stack([A2] * steps), np.stack([B2] * steps))


@pytest.mark.parametrize("steps", [1, 5, 11])
def test_time_varying_dynamics_must_have_horizon_steps(steps):
    def check(call):
        with pytest.raises(ValueError, match="steps") as info:
            call()
        msg = str(info.value)
        assert "horizon" in msg and f"{steps} steps" in msg and "10" in msg, msg

    check(lambda: problem(dynamics=_time_varying(steps), horizon=10))
    # a horizon changed later: the error names the dynamics, so it waits for
    # the solve or the rollout
    p = problem(dynamics=_time_varying(steps), horizon=steps)
    p.horizon = 10
    for call in (lambda: ilqr.solve(p), lambda: p.rollout(np.zeros((10, 1)))):
        check(call)


def test_time_varying_dynamics_with_horizon_steps_solve_like_time_invariant():
    ref = ilqr.solve(problem())
    r = ilqr.solve(problem(dynamics=_time_varying(10)))
    np.testing.assert_allclose(r.u, ref.u, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_rollout_with_non_finite_controls_raises_like_solve(bad):
    u = np.zeros((10, 1))
    u[3, 0] = bad
    with pytest.raises(ValueError, match="u") as rollout_error:
        problem().rollout(u)
    with pytest.raises(ValueError) as solve_error:
        ilqr.solve(problem(), u_init=u)
    assert "not finite" in str(rollout_error.value)
    assert "not finite" in str(solve_error.value)


def test_double_integrator_still_solves():
    assert ilqr.solve(double_integrator()).success


# --- found by test_fuzz.py ---------------------------------------------------------


@pytest.mark.parametrize("value", ["abc", True, 1j, [0.1]])
def test_a_bad_dt_is_a_type_error_naming_dt(value):
    with pytest.raises(TypeError, match="dt"):
        ilqr.solve(problem(dt=value))
    with pytest.raises(TypeError, match="dt"):
        ilqr.QuadraticCost(Q=[1, 1], R=[1], Qf=[1, 1], dt=value)


@pytest.mark.parametrize("name", ["Q", "R", "Qf"])
def test_an_empty_weight_is_rejected_naming_it(name):
    parts = dict(Q=[1.0, 1.0], R=[1.0], Qf=[1.0, 1.0])
    parts[name] = np.ones((0,))
    with pytest.raises(ValueError, match=name):
        ilqr.QuadraticCost(**parts)
