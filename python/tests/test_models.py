"""The paper's models and problems: Python results equal the Rust solver's."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import ilqr
from ilqr import _ilqr

# the paper's three (chain_reach takes a model from data: test_chain_reach.py)
PROBLEMS = [name for name in ilqr.problems.__all__ if name != "chain_reach"]


@pytest.mark.parametrize("name", PROBLEMS)
@pytest.mark.parametrize("method", ilqr.METHODS)
def test_python_solve_equals_rust_solve(name, method):
    ref = _ilqr._testing.reference_solve(name, method)
    r = ilqr.solve(getattr(ilqr.problems, name)(), method=method)
    assert r.nit == ref["nit"]
    assert r.status == ref["status"]
    assert abs(r.cost - ref["cost"]) <= 1e-12 * max(1.0, abs(ref["cost"]))
    np.testing.assert_allclose(r.u, ref["u"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.x, ref["x"], rtol=0, atol=1e-12)


def test_the_reference_solve_is_a_private_test_helper():
    assert not hasattr(_ilqr, "reference_solve") and not hasattr(ilqr, "reference_solve")
    assert _ilqr._testing.__name__ == "ilqr._ilqr._testing"
    assert not any("testing" in name for name in ilqr.__all__)
    with pytest.raises(ValueError, match="moon_landing.*pendulum_swing_up"):
        _ilqr._testing.reference_solve("moon_landing")


@pytest.mark.parametrize("name", PROBLEMS)
def test_paper_problems_converge(name):
    r = ilqr.solve(getattr(ilqr.problems, name)())
    assert r.success, r.message
    p = getattr(ilqr.problems, name)()
    assert np.abs(r.x[-1, : len(p.target)] - p.target)[:2].max() < 0.05


def test_rollout_check_values_of_docs_models_md():
    p = ilqr.problems.pendulum_swing_up()
    ro = p.rollout(np.zeros((200, 1)))
    assert ro.cost == pytest.approx(math.pi**2 / 2, abs=1e-9)
    np.testing.assert_allclose(ro.x[-1], [math.pi, 0.0], atol=1e-12)
    arm = ilqr.problems.torque_arm_reach()
    assert arm.rollout(np.zeros((50, 2))).cost == pytest.approx(0.82, abs=1e-12)
    ro = arm.rollout(np.tile([1.0, -0.5], (50, 1)))
    assert ro.cost == pytest.approx(10.66451962, abs=1e-6)
    np.testing.assert_allclose(ro.x[-1], [2.136694, -2.976260, 7.063249, -6.416770], atol=1e-6)
    mus = ilqr.problems.muscle_arm_reach()
    ro = mus.rollout(np.full((50, 6), 0.1))
    assert ro.cost == pytest.approx(1.023968282, abs=1e-6)
    np.testing.assert_allclose(ro.x[-1, :4], [0.589892, 0.128962, 1.373360, -0.749124], atol=1e-6)
    np.testing.assert_allclose(ro.x[-1, 4:], 0.099978, atol=1e-6)


def test_pendulum_written_in_python_matches_the_builtin():
    g, mu = 9.8, 0.01

    def f(x, u):
        return np.array([x[1], g * np.sin(x[0]) - mu * x[1] + u[0]])

    def jac(x, u):
        return np.array([[0.0, 1.0], [g * np.cos(x[0]), -mu]]), np.array([[0.0], [1.0]])

    builtin = ilqr.solve(ilqr.problems.pendulum_swing_up())
    for j in (jac, None):
        p = ilqr.problems.pendulum_swing_up(dynamics=ilqr.ContinuousDynamics(f, 2, 1, jacobian=j))
        r = ilqr.solve(p)
        assert r.success
        assert r.cost == pytest.approx(builtin.cost, rel=1e-6, abs=1e-9)
        np.testing.assert_allclose(r.u, builtin.u, atol=1e-6 * max(1, np.abs(builtin.u).max()))
        np.testing.assert_allclose(r.x, builtin.x, atol=1e-6)


def test_model_parameters_are_keywords_with_defaults():
    assert ilqr.models.Pendulum().params == dict(mass=1.0, length=1.0, gravity=9.8, friction=0.01)
    assert ilqr.models.Pendulum(gravity=3.7).params["gravity"] == 3.7
    arm = ilqr.models.TorqueArm().params
    assert arm["mass"] == [1.4, 1.0] and arm["inertia"] == [0.025, 0.045]
    np.testing.assert_array_equal(arm["friction"], [[0.05, 0.025], [0.025, 0.05]])
    mus = ilqr.models.MuscleArm().params
    assert mus["pcsa"] == [18.0, 14.0, 22.0, 12.0, 5.0, 10.0]
    assert mus["specific_tension"] == 31.8 and mus["t_act"] == 0.05 and mus["t_deact"] == 0.066
    assert mus["moment_arms"].shape == (6, 2, 3)
    np.testing.assert_allclose(mus["moment_arms"][0, 1], [0.030, -0.011, 1.9])
    assert mus["vmax"] == -5.72
    m2 = ilqr.models.MuscleArm(moment_arms=mus["moment_arms"], pcsa=np.array(mus["pcsa"]) * 2)
    assert m2.params["pcsa"][0] == 36.0
    assert "Pendulum(mass=1.0" in repr(ilqr.models.Pendulum())
    assert ilqr.models.MuscleArm().state_dim == 10 and ilqr.models.MuscleArm().control_dim == 6


MODELS = [ilqr.models.Pendulum, ilqr.models.TorqueArm, ilqr.models.MuscleArm]


@pytest.mark.parametrize("model", MODELS)
def test_every_parameter_is_a_keyword_that_round_trips(model):
    # the keywords, the params dict and the repr all read one table per
    # parameter struct of biomech-models
    defaults = model().params
    assert model(**defaults).params.keys() == defaults.keys()
    for key, value in defaults.items():
        changed = np.asarray(value, dtype=float) * 1.01
        p = model(**{key: changed}).params
        np.testing.assert_allclose(p[key], changed, err_msg=key)
        assert type(p[key]) is type(value), key
        for other in defaults.keys() - {key}:
            np.testing.assert_array_equal(p[other], defaults[other], err_msg=f"{key} moved {other}")
        assert f"{key}=" in repr(model(**{key: changed}))


def test_the_models_docs_name_every_parameter():
    doc = ilqr.models.__doc__
    for model in MODELS:
        for key in model().params:
            assert re.search(rf"\b{key}\b", doc), (model.__name__, key)


def test_changed_model_parameters_change_the_solution():
    weak = ilqr.problems.pendulum_swing_up(dynamics=ilqr.models.Pendulum(gravity=1.0))
    assert ilqr.solve(weak).cost != pytest.approx(
        ilqr.solve(ilqr.problems.pendulum_swing_up()).cost
    )


@pytest.mark.parametrize(
    "make, exc, words",
    [
        (lambda: ilqr.models.Pendulum(mas=1.0), TypeError, ["mas", "params"]),
        (lambda: ilqr.models.Pendulum(mass=-1.0), ValueError, ["mass"]),
        (lambda: ilqr.models.Pendulum(mass="heavy"), TypeError, ["mass"]),
        (lambda: ilqr.models.TorqueArm(mass=[1.0]), ValueError, ["mass", "(2,)"]),
        (
            lambda: ilqr.models.TorqueArm(friction=[0.1, 0.1, 0.1, 0.1]),
            ValueError,
            ["friction", "(2, 2)"],
        ),
        (lambda: ilqr.models.MuscleArm(pcsa=[1.0] * 5), ValueError, ["pcsa", "(6,)"]),
        (
            lambda: ilqr.models.MuscleArm(moment_arms=np.zeros((6, 2))),
            ValueError,
            ["moment_arms", "(6, 2, 3)"],
        ),
        (lambda: ilqr.models.MuscleArm(t_act=0.0), ValueError, ["t_act"]),
        (lambda: ilqr.problems.torque_arm_reach(horizn=5), TypeError, ["horizn"]),
        (
            lambda: ilqr.solve(ilqr.problems.torque_arm_reach(target=[1, 2])),
            ValueError,
            ["x_target", "Q"],
        ),
        (
            lambda: ilqr.solve(ilqr.problems.muscle_arm_reach(bounds=(1.0, 0.0))),
            ValueError,
            ["bounds"],
        ),
        (
            lambda: ilqr.solve(ilqr.problems.muscle_arm_reach(initial_control=[0.1] * 5)),
            ValueError,
            ["initial_control"],
        ),
        (lambda: ilqr.solve(ilqr.problems.pendulum_swing_up(dt=-0.01)), ValueError, ["dt"]),
        (lambda: _ilqr.paper_problem("moon_landing"), ValueError, ["moon_landing"]),
    ],
)
def test_bad_model_and_problem_inputs(make, exc, words):
    with pytest.raises(exc) as info:
        make()
    for w in words:
        assert w in str(info.value), str(info.value)


def test_problem_settings_of_the_paper_problems():
    p = ilqr.problems.torque_arm_reach()
    assert p.horizon == 50 and p.dt == 0.01 and p.integrator == "euler" and p.bounds is None
    np.testing.assert_array_equal(p.x0, [0.2, 0.5, 0, 0])
    np.testing.assert_array_equal(p.target, [1.0, 1.5, 0, 0])
    np.testing.assert_array_equal(np.diag(p.R), [1e-4, 1e-4])
    m = ilqr.problems.muscle_arm_reach()
    np.testing.assert_array_equal(m.bounds[0], np.zeros(6))
    np.testing.assert_array_equal(m.bounds[1], np.ones(6))
    np.testing.assert_array_equal(m.initial_control, np.full(6, 0.1))
    # change settings
    p.integrator = "rk4"
    p.horizon = 80
    p.dt = 0.005
    p.target = [0.5, 0.5, 0, 0]
    r = ilqr.solve(p)
    assert r.success and r.x.shape == (81, 4)
    np.testing.assert_allclose(r.x[-1, :2], [0.5, 0.5], atol=1e-2)
    p.integrator = "semi-implicit-euler"
    assert ilqr.solve(p).success
    m.bounds = (0.0, 0.5)
    r = ilqr.solve(m)
    assert r.u.max() <= 0.5 and r.u.min() >= 0.0


def test_muscle_arm_u_init_zero_is_stationary():
    # docs/models.md: from a = 0, u = 0 is a stationary point of the cost
    r = ilqr.solve(ilqr.problems.muscle_arm_reach(initial_control=0.0))
    assert r.nit <= 1
    np.testing.assert_array_equal(r.u, 0.0)
