"""ilqr.simulate and ilqr.noise: the noise-free closed loop is the solution,
seeds reproduce trials in any thread count, feedback beats open loop under
noise, noise models check their arguments, pickle, and Python-callable noise
matches the built-in models."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from conftest import double_integrator

import ilqr

SIGMA = np.array([0.3, 0.5])


# module-level callables pickle (by reference)
def signal_directions(x, u, k):
    return None, np.diag(SIGMA * u)


def signal_directions_du(x, u, k):
    du = np.zeros((2, 2, 2))
    du[0, 0, 0], du[1, 1, 1] = SIGMA
    return np.zeros((2, 4, 2)), du


class Boom(Exception):
    pass


RAISED: list[Exception] = []


def raising_directions(x, u, k):
    if k == 7:
        e = Boom("noise failed at step 7")
        RAISED.append(e)
        raise e
    return np.zeros((1, 4)), np.zeros((1, 2))


def arm(**kw):
    problem = ilqr.problems.torque_arm_reach(**kw)
    return problem, ilqr.solve(problem)


def endpoint_error(sim, target):
    return float(np.linalg.norm(sim.x[:, -1, :2] - target, axis=1).mean())


ARM_NOISE = ilqr.noise.additive([1e-6, 1e-6, 1e-2, 1e-2], control_dim=2)


def test_without_noise_every_trial_is_the_solution():
    for problem in (double_integrator(), ilqr.problems.torque_arm_reach()):
        r = ilqr.solve(problem)
        for open_loop in (False, True):
            sim = ilqr.simulate(problem, r, trials=3, seed=4, open_loop=open_loop)
            assert sim.x.shape == (3, *r.x.shape) and sim.u.shape == (3, *r.u.shape)
            assert np.abs(sim.x - r.x).max() <= 1e-12
            assert np.abs(sim.nominal_x - r.x).max() <= 1e-12
            np.testing.assert_array_equal(sim.u[1], r.u)
            np.testing.assert_allclose(sim.cost, r.cost, rtol=1e-12)
            assert sim.nominal_cost == pytest.approx(r.cost, rel=1e-12)
            assert sim.cost_sem == 0.0


def test_a_seed_gives_the_same_trials_on_any_number_of_threads():
    problem, r = arm()
    problem.noise = ARM_NOISE
    one = ilqr.simulate(problem, r, trials=30, seed=5, threads=1)
    two = ilqr.simulate(problem, r, trials=30, seed=5, threads=2)
    np.testing.assert_array_equal(one.x, two.x)
    np.testing.assert_array_equal(one.cost, two.cost)
    assert one.mean_cost == two.mean_cost and one.cost_sem == two.cost_sem
    other = ilqr.simulate(problem, r, trials=30, seed=6, threads=2)
    assert not np.array_equal(other.x, one.x)
    # the noise acts; the noise-free run does not see it
    assert np.abs(one.x[0] - r.x).max() > 1e-4
    assert np.abs(one.nominal_x - r.x).max() <= 1e-12


def test_feedback_brings_the_torque_arm_closer_to_the_target_under_noise():
    problem, r = arm()
    problem.noise = ARM_NOISE
    target = np.asarray(problem.target[:2])
    closed = ilqr.simulate(problem, r, trials=200, seed=14)
    open_ = ilqr.simulate(problem, r, trials=200, seed=14, open_loop=True)
    e_closed, e_open = endpoint_error(closed, target), endpoint_error(open_, target)
    assert e_closed < 0.5 * e_open, (e_closed, e_open)
    assert closed.mean_cost < open_.mean_cost


def test_a_perturbation_is_corrected_by_feedback():
    problem, r = arm()
    kick = np.zeros((50, 4))
    kick[25, 2] = -2.0  # a torque pulse as a velocity kick on the shoulder
    target = np.asarray(problem.target[:2])
    closed = ilqr.simulate(problem, r, trials=1, perturbation=kick)
    open_ = ilqr.simulate(problem, r, trials=1, perturbation=kick, open_loop=True)
    assert endpoint_error(closed, target) < 0.25 * endpoint_error(open_, target)
    # without noise the perturbed trial is the noise-free run
    np.testing.assert_array_equal(closed.x[0], closed.nominal_x)
    assert np.abs(closed.x[0, 27] - r.x[27]).max() > 0.01


def test_commanded_controls_stay_in_the_bounds():
    problem, r = arm(bounds=(-2.0, 2.0))
    problem.noise = ARM_NOISE
    sim = ilqr.simulate(problem, r, trials=40, seed=2)
    assert sim.u.min() >= -2.0 and sim.u.max() <= 2.0
    assert np.isfinite(sim.cost).all()


def test_a_callable_noise_equals_the_built_in_signal_dependent_one():
    problem, r = arm()
    problem.noise = ilqr.noise.signal_dependent(SIGMA, state_dim=4)
    built_in = ilqr.simulate(problem, r, trials=20, seed=3)
    for du in (None, signal_directions_du):
        problem.noise = ilqr.noise.Noise(signal_directions, 4, 2, 2, directions_du=du)
        callable_ = ilqr.simulate(problem, r, trials=20, seed=3, threads=2)
        np.testing.assert_allclose(callable_.x, built_in.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(callable_.cost, built_in.cost, rtol=1e-12)
    assert np.abs(built_in.x[0] - r.x).max() > 1e-4


def test_an_exception_in_a_callable_noise_reaches_the_caller_unchanged():
    problem, r = arm()
    problem.noise = ilqr.noise.Noise(raising_directions, 4, 2, 1)
    RAISED.clear()
    with pytest.raises(Boom) as info:
        ilqr.simulate(problem, r, trials=4, threads=2)
    assert info.value in RAISED


def test_a_callable_noise_of_the_wrong_shape_is_named():
    def wrong(x, u, k):
        return np.zeros((2, 4)), np.zeros((1, 2))

    problem, r = arm()
    problem.noise = ilqr.noise.Noise(wrong, 4, 2, 1)
    with pytest.raises(ValueError, match=r"noise directions\(x, u, k\) state: expected shape"):
        ilqr.simulate(problem, r, trials=1)
    problem.noise = ilqr.noise.Noise(lambda x, u, k: 3.0, 4, 2, 1)
    with pytest.raises(TypeError, match="must return a pair"):
        ilqr.simulate(problem, r, trials=1)


@pytest.mark.parametrize(
    ("make", "error", "name"),
    [
        (lambda: ilqr.noise.additive([[1.0, 0.0]], 1), ValueError, "cov"),
        (lambda: ilqr.noise.additive([1e-2, -1e-3], 1), ValueError, "cov"),
        (lambda: ilqr.noise.additive([[1.0, 0.5], [0.0, 1.0]], 1), ValueError, "cov"),
        (lambda: ilqr.noise.additive([1.0, np.nan], 1), ValueError, "cov"),
        (lambda: ilqr.noise.additive([1.0, 1.0], 0), ValueError, "control_dim"),
        (lambda: ilqr.noise.additive([1.0j, 1.0], 1), TypeError, "cov"),
        (lambda: ilqr.noise.additive([], 1), ValueError, "cov"),
        (lambda: ilqr.noise.signal_dependent([0.1, -0.2], 4), ValueError, "sigma"),
        (lambda: ilqr.noise.signal_dependent([[0.1]], 4), ValueError, "sigma"),
        (lambda: ilqr.noise.signal_dependent([0.1], 0), ValueError, "state_dim"),
        (lambda: ilqr.noise.signal_dependent([0.1], True), TypeError, "state_dim"),
        (lambda: ilqr.noise.Noise(3, 4, 2, 1), TypeError, "directions"),
        (lambda: ilqr.noise.Noise(signal_directions, 4, 2, 0), ValueError, "channels"),
        (lambda: ilqr.noise.Noise(signal_directions, 4, 2, 2, 5), TypeError, "directions_du"),
    ],
)
def test_noise_models_name_a_bad_argument(make, error, name):
    with pytest.raises(error, match=f"^{name}:"):
        make()


def test_bad_simulation_arguments_are_named():
    problem, r = arm()
    with pytest.raises(ValueError, match="^noise:"):
        ilqr.solve(ilqr.problems.torque_arm_reach(noise=ilqr.noise.additive([1.0], 2)))
    with pytest.raises(TypeError, match="^noise:"):
        problem.noise = "loud"  # checked at the assignment, which is undone
    assert problem.noise is None
    problem.noise = ARM_NOISE
    for kw, error, name in [
        ({"trials": 0}, ValueError, "trials"),
        ({"trials": -1}, ValueError, "trials"),
        ({"seed": -1}, ValueError, "seed"),
        ({"threads": 0}, ValueError, "threads"),
        ({"perturbation": np.zeros((49, 4))}, ValueError, "perturbation"),
        ({"perturbation": np.full((50, 4), np.nan)}, ValueError, "perturbation"),
    ]:
        with pytest.raises(error, match=f"^{name}:"):
            ilqr.simulate(problem, r, **kw)
    bad = dict(r)
    bad["K"] = r.K[:-1]
    with pytest.raises(ValueError, match="^K:"):
        ilqr.simulate(problem, bad)
    bad["K"] = np.where(r.K == r.K[3, 0, 0], np.inf, r.K)
    with pytest.raises(ValueError, match="^K:"):
        ilqr.simulate(problem, bad)
    with pytest.raises(TypeError, match="^result:"):
        ilqr.simulate(problem, r.x)
    with pytest.raises(TypeError, match="^problem:"):
        ilqr.simulate(r, r)


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_noise_models_and_noisy_problems_round_trip(how):
    def again(obj):
        return pickle.loads(pickle.dumps(obj)) if how == "pickle" else copy.deepcopy(obj)

    models = [
        ilqr.noise.additive([1e-6, 1e-6, 1e-2, 1e-2], 2),
        ilqr.noise.additive(np.diag([1e-6, 1e-6, 1e-2, 1e-2]).T, 2),
        ilqr.noise.signal_dependent(SIGMA, 4),
        ilqr.noise.Noise(signal_directions, 4, 2, 2, directions_du=signal_directions_du),
    ]
    problem, r = arm()
    for w in models:
        copied = again(w)
        assert type(copied) is type(w) and repr(copied) == repr(w)
        problem.noise = w
        twin = again(problem)
        assert type(twin.noise) is type(w)
        a = ilqr.simulate(problem, r, trials=5, seed=8)
        b = ilqr.simulate(twin, r, trials=5, seed=8)
        np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(again(models[0]).cov, [1e-6, 1e-6, 1e-2, 1e-2])
    np.testing.assert_array_equal(again(models[2]).sigma, SIGMA)


def test_a_noisy_problem_solves_and_batches_as_before():
    problem, r = arm()
    problem.noise = ARM_NOISE
    noisy = ilqr.solve(problem)  # the deterministic methods ignore the noise
    np.testing.assert_array_equal(noisy.u, r.u)
    batch = ilqr.solve_many([problem, ilqr.problems.torque_arm_reach()])
    np.testing.assert_array_equal(batch.results[0].u, batch.results[1].u)
    assert problem.rollout(r.u).cost == pytest.approx(r.cost, rel=1e-12)
    assert problem.cost(r.x, r.u) == pytest.approx(r.cost, rel=1e-12)
    assert "noise=AdditiveNoise(n=4, m=2)" in repr(problem)


def test_the_docstring_examples_run():
    import doctest

    import ilqr._simulate
    import ilqr.noise

    for module in (ilqr._simulate, ilqr.noise):
        result = doctest.testmod(module)
        assert result.attempted > 0 and result.failed == 0, module.__name__
