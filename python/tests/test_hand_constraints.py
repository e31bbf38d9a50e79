"""``ilqr.constraints.hand`` / ``HandConstraint``: the hand of the arms and of a
model-file chain at a point, under a ceiling, around an obstacle, to 1e-8;
pickling; named errors."""

from __future__ import annotations

import pathlib
import pickle

import numpy as np
import pytest

import ilqr
from ilqr.constraints import HandConstraint, hand

MODELS = pathlib.Path(__file__).resolve().parents[2] / "models"


def hand_of(lengths: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The hands of joint angles ``theta`` (..., k)."""
    phi = np.cumsum(theta, axis=-1)
    return np.stack([np.sum(lengths * np.cos(phi), -1), np.sum(lengths * np.sin(phi), -1)], -1)


def test_the_muscle_arm_ends_with_its_hand_on_a_point() -> None:
    problem = ilqr.problems.muscle_arm_reach()
    lengths = np.asarray(problem.dynamics.params["length"])
    goal = hand_of(lengths, np.array([0.8, 1.7]))
    problem.constraints = [hand(problem, at=goal)]
    res = ilqr.solve(problem)
    assert res.success, res.status
    assert res.constraint_violation <= 1e-8
    assert np.abs(hand_of(lengths, res.x[-1, :2]) - goal).max() <= 1e-8
    assert res.multipliers[0].shape == (2,)


@pytest.mark.parametrize("region", ["ceiling", "obstacle"])
def test_the_torque_arms_hand_keeps_out_of_a_region_on_the_whole_path(region: str) -> None:
    problem = ilqr.problems.torque_arm_reach()
    lengths = np.asarray(problem.dynamics.params["length"])
    free = ilqr.solve(problem)
    path = hand_of(lengths, free.x[:, :2])
    if region == "ceiling":
        top = path[:, 1].max() - 0.02
        c = hand(problem, half_plane=((0.0, 1.0), top))  # y <= top
        margin = lambda p: top - p[:, 1]  # noqa: E731
    else:
        center = path[problem.horizon // 2]
        c = hand(problem, outside=(center, 0.02))
        margin = lambda p: np.hypot(*(p - center).T) - 0.02  # noqa: E731
    assert margin(path[:-1]).min() < -1e-3  # the free movement breaks it
    problem.constraints = [c]
    res = ilqr.solve(problem)
    assert res.success and res.constraint_violation <= 1e-8
    assert margin(hand_of(lengths, res.x[:-1, :2])).min() >= -1e-8
    assert res.multipliers[0].shape == (problem.horizon, 1)
    assert res.cost > free.cost


def test_a_model_file_chains_hand_on_a_point() -> None:
    model = ilqr.models.from_file(MODELS / "three_segment_arm.json")
    assert model.lengths == [0.3, 0.27, 0.18]
    problem = ilqr.problems.chain_reach(model, [0.2, 0.5, 0.0], target=[1.0, 1.0, 0.3])
    problem.constraints = [hand(problem, at=(-0.1, 0.5))]
    res = ilqr.solve(problem)
    assert res.success and res.constraint_violation <= 1e-8
    lengths = np.asarray(model.lengths)
    assert np.abs(hand_of(lengths, res.x[-1, :3]) - [-0.1, 0.5]).max() <= 1e-8


def test_hand_constraints_pickle_and_check_their_arguments() -> None:
    c = HandConstraint([0.3, 0.33], 4, inside=((0.0, 0.3), 0.5), knots=(5, 20))
    d = pickle.loads(pickle.dumps(c))
    assert repr(d) == repr(c) and d.dim == 1 and d.state_dim == 4
    assert HandConstraint([0.3], 2, at=(0.0, 0.3)).dim == 2
    with pytest.raises(TypeError, match="exactly one of at, half_plane, outside, inside; got none"):
        HandConstraint([0.3], 2)
    with pytest.raises(TypeError, match="got at, outside"):
        HandConstraint([0.3], 2, at=(0, 0), outside=((0, 0), 1))
    with pytest.raises(ValueError, match="normal: must be non-zero"):
        HandConstraint([0.3], 2, half_plane=((0.0, 0.0), 1.0))
    with pytest.raises(ValueError, match="radius"):
        HandConstraint([0.3], 2, outside=((0.0, 0.0), 0.0))
    with pytest.raises(ValueError, match="state_dim"):
        HandConstraint([0.3, 0.3], 3, at=(0.0, 0.0))
    with pytest.raises(TypeError, match="model: expected an arm"):
        hand(ilqr.LinearDynamics([[1.0]], [[1.0]]), at=(0.0, 0.0))
    problem = ilqr.problems.torque_arm_reach()
    with pytest.raises(ValueError, match=r"constraints\[0\]: the hand constraint is for n = 10"):
        problem.constraints = [HandConstraint([0.3, 0.33], 10, at=(0.0, 0.3))]
