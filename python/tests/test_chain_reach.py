"""Reaches of models from data: ilqr.problems.chain_reach and ilqr.HandCost
(the Rust biomech_models::reach::ChainReach and HandCost)."""

from __future__ import annotations

import copy
import doctest
import math
import pathlib
import pickle
import re
from typing import Any

import numpy as np
import pytest

import ilqr
from ilqr.problems import chain_reach

MODELS = pathlib.Path(__file__).resolve().parents[2] / "models"


def model(name: str) -> ilqr.models.ChainModel:
    return ilqr.models.from_file(MODELS / f"{name}.json")


def hand_of(theta: Any, lengths: Any) -> np.ndarray:
    """The end of the chain: sum_q l_q (cos phi_q, sin phi_q), phi the cumulative angles."""
    phi = np.cumsum(theta)
    lengths = np.asarray(lengths)
    return np.array([np.sum(lengths * np.cos(phi)), np.sum(lengths * np.sin(phi))])


def test_the_paper_arm_file_with_an_angle_target_is_the_papers_muscle_reach() -> None:
    arm = model("paper_arm")
    p = chain_reach(arm, [0.2, 0.5], target=[1.0, 1.5])
    assert isinstance(p.objective, ilqr.QuadraticCost)
    assert (p.horizon, p.dt, p.integrator) == (50, 0.01, "euler")
    np.testing.assert_array_equal(p.initial_control, np.full(6, 0.1))
    np.testing.assert_array_equal(p.bounds[0], np.zeros(6))
    np.testing.assert_array_equal(p.bounds[1], np.ones(6))
    a = ilqr.solve(p)
    b = ilqr.solve(ilqr.problems.muscle_arm_reach(dynamics=arm))
    assert (a.nit, a.status) == (b.nit, b.status)
    assert a.success
    assert a.cost == pytest.approx(b.cost, rel=1e-12)


def test_a_torque_driven_chain_starts_at_zero_unbounded() -> None:
    elbow = ilqr.models.from_dict(
        {
            "segments": [{"mass": 1.0, "length": 0.33, "com": 0.16, "inertia": 0.045}],
            "joint_range": [[0.0, 3.0]],
        }
    )
    p = chain_reach(elbow, [0.5], target=[1.5], horizon=30, dt=0.02, integrator="rk4")
    assert (p.horizon, p.dt, p.integrator, p.bounds) == (30, 0.02, "rk4", None)
    np.testing.assert_array_equal(p.initial_control, [0.0])
    r = ilqr.solve(p)
    assert r.success and abs(r.x[-1, 0] - 1.5) < 1e-3


def test_a_hand_target_of_the_two_segment_arm_is_reached_and_costs_the_formula() -> None:
    arm = model("paper_arm")
    lengths = [0.30, 0.33]
    goal = hand_of([1.0, 1.5], lengths)
    p = chain_reach(arm, [0.2, 0.5], hand=goal)
    cost = p.objective
    assert isinstance(cost, ilqr.HandCost)
    np.testing.assert_array_equal(cost.lengths, lengths)
    np.testing.assert_array_equal(cost.target, goal)
    assert (cost.state_dim, cost.joints, cost.hand_weight, cost.r) == (10, 2, 100.0, 1e-4)
    assert (cost.terminal_velocity_weight, cost.dt) == (0.0, None)
    # redundant in posture (two elbow solutions), slow to settle: more iterations
    r = ilqr.solve(p, max_iter=1000)
    assert r.success, r.status
    miss = np.linalg.norm(hand_of(r.x[-1, :2], lengths) - goal)
    assert miss < 0.01, f"misses by {miss} m"

    def formula(x: np.ndarray, u: np.ndarray, w_h: float, w_v: float, r_: float) -> float:
        e = hand_of(x[-1, :2], lengths) - goal
        return float(
            0.5 * w_h * e @ e
            + 0.5 * w_v * x[-1, 2:4] @ x[-1, 2:4]
            + np.sum(0.01 * 0.5 * r_ * np.sum(u**2, axis=1))
        )

    assert p.cost(r.x, r.u) == pytest.approx(formula(r.x, r.u, 100.0, 0.0, 1e-4), rel=1e-12)
    assert r.cost == pytest.approx(formula(r.x, r.u, 100.0, 0.0, 1e-4), rel=1e-12)
    # away from the optimum, with every term weighted
    rng = np.random.default_rng(3)
    x = rng.uniform(-1.5, 1.5, size=(51, 10))
    u = rng.uniform(0.0, 1.0, size=(50, 6))
    q = chain_reach(
        arm, [0.2, 0.5], hand=goal, hand_weight=7.0, terminal_velocity_weight=0.3, r=0.02
    )
    assert q.cost(x, u) == pytest.approx(formula(x, u, 7.0, 0.3, 0.02), rel=1e-12)


@pytest.mark.parametrize(
    ("name", "theta0", "target"),
    [("elbow", [0.5], [1.5]), ("three_segment_arm", [0.2, 0.5, 0.0], [1.0, 1.5, 0.3])],
)
def test_the_elbow_and_the_three_segment_arm_reach_angle_targets(
    name: str, theta0: list[float], target: list[float]
) -> None:
    m = model(name)
    p = chain_reach(m, theta0, target=target)
    assert p.state_dim == m.state_dim and p.control_dim == m.control_dim
    r = ilqr.solve(p)
    assert r.status.startswith("converged"), r.status
    assert r.success
    assert np.abs(r.x[-1, : m.joints] - target).max() < 0.02


def test_the_three_segment_arm_brings_its_hand_to_a_point() -> None:
    m = model("three_segment_arm")
    goal = hand_of([1.0, 1.2, 0.3], [0.30, 0.27, 0.18])
    r = ilqr.solve(chain_reach(m, [0.2, 0.5, 0.0], hand=goal), max_iter=2000)
    assert r.success, r.status
    assert np.linalg.norm(hand_of(r.x[-1, :3], [0.30, 0.27, 0.18]) - goal) < 5e-3


def test_neither_or_both_targets_are_type_errors() -> None:
    arm = model("paper_arm")
    with pytest.raises(TypeError, match="target.*hand.*neither"):
        chain_reach(arm, [0.2, 0.5])
    with pytest.raises(TypeError, match="target.*hand.*both"):
        chain_reach(arm, [0.2, 0.5], target=[1.0, 1.5], hand=[0.1, 0.4])


@pytest.mark.parametrize(
    ("args", "what"),
    [
        (dict(theta0=[0.2], target=[1.0, 1.5]), "theta0"),
        (dict(theta0=[0.2, 0.5, 0.1], target=[1.0, 1.5]), "theta0"),
        (dict(theta0=[0.2, 0.5], target=[1.0]), "target"),
        (dict(theta0=[0.2, 0.5], target=[[1.0, 1.5]]), "target"),
        (dict(theta0=[0.2, 0.5], hand=[0.1, 0.2, 0.3]), "hand"),
        (dict(theta0=[0.2, math.nan], target=[1.0, 1.5]), "theta0"),
        (dict(theta0=[0.2, 0.5], target=[1.0, math.inf]), "target"),
        (dict(theta0=[0.2, 0.5], hand=[math.nan, 0.3]), "hand"),
        (dict(theta0=[0.2, 0.5], target=[1.0, 1.5], horizon=0), "horizon"),
        (dict(theta0=[0.2, 0.5], target=[1.0, 1.5], horizon=-3), "horizon"),
        (dict(theta0=[0.2, 0.5], target=[1.0, 1.5], r=-1e-4), "r"),
        (dict(theta0=[0.2, 0.5], target=[1.0, 1.5], r=0.0), "r"),
        (dict(theta0=[0.2, 0.5], target=[1.0, 1.5], dt=0.0), "dt"),
        (dict(theta0=[0.2, 0.5], target=[1.0, 1.5], dt=math.nan), "dt"),
        (dict(theta0=[0.2, 0.5], hand=[0.1, 0.4], hand_weight=-1.0), "hand_weight"),
        (
            dict(theta0=[0.2, 0.5], target=[1.0, 1.5], terminal_velocity_weight=-1.0),
            "terminal_velocity_weight",
        ),
        (dict(theta0=[0.2, 0.5], target=[1.0, 1.5], integrator="leapfrog"), "integrator"),
        (dict(theta0=[0.2, 0.5], target=[1.0, 1.5], initial_control=math.nan), "initial_control"),
    ],
)
def test_bad_settings_are_value_errors_naming_the_argument(args: dict[str, Any], what: str) -> None:
    with pytest.raises(ValueError, match=f"^{what}:"):
        chain_reach(model("paper_arm"), **args)


@pytest.mark.parametrize(
    ("kwargs", "what"),
    [
        (dict(horizon=True), "horizon"),
        (dict(horizon=2.5), "horizon"),
        (dict(dt="0.01"), "dt"),
        (dict(integrator=4), "integrator"),
        (dict(Qf=[1.0, 1.0]), "unexpected keyword argument 'Qf'"),
        (dict(x0=[0.0] * 10), "unexpected keyword argument 'x0'"),
    ],
)
def test_bad_types_and_unknown_settings_are_type_errors(kwargs: dict[str, Any], what: str) -> None:
    with pytest.raises(TypeError, match=what):
        chain_reach(model("paper_arm"), [0.2, 0.5], target=[1.0, 1.5], **kwargs)


def test_a_model_that_is_not_from_data_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="^model: expected a ChainModel"):
        chain_reach(ilqr.models.MuscleArm(), [0.2, 0.5], target=[1.0, 1.5])  # type: ignore[arg-type]


def test_a_hand_cost_checks_its_state_dimension_against_the_dynamics() -> None:
    p = chain_reach(model("paper_arm"), [0.2, 0.5], hand=[0.1, 0.4])
    p.dynamics = model("elbow")  # n = 4, the cost is for n = 10
    p.x0 = [0.5, 0.0, 0.0, 0.0]
    p.bounds = None
    p.initial_control = None
    for call in (
        lambda: ilqr.solve(p),
        lambda: ilqr.solve(p, method="ilqg"),
        lambda: p.rollout(np.zeros((50, 2))),
        lambda: p.cost(np.zeros((51, 4)), np.zeros((50, 2))),
        lambda: ilqr.solve_many(p, [np.zeros((50, 2))]),
        lambda: ilqr.MPC(p),
    ):
        with pytest.raises(ValueError, match="^objective: the HandCost is for n = 10.*n = 4"):
            call()


@pytest.mark.parametrize(
    ("args", "what"),
    [
        (([], [0.1, 0.2], 2), "lengths"),
        (([0.1, 0.1, 0.1, 0.1], [0.1, 0.2], 8), "lengths"),
        (([0.3, -0.1], [0.1, 0.2], 4), "lengths"),
        (([0.3, 0.33], [0.1, 0.2, 0.3], 4), "target"),
        (([0.3, 0.33], [0.1, math.nan], 4), "target"),
        (([0.3, 0.33], [0.1, 0.2], 3), "state_dim"),
        (([0.3, 0.33], [0.1, 0.2], 4, 0.0), "hand_weight"),
        (([0.3, 0.33], [0.1, 0.2], 4, 1.0, -0.5), "terminal_velocity_weight"),
        (([0.3, 0.33], [0.1, 0.2], 4, 1.0, 0.0, -1.0), "r"),
        (([0.3, 0.33], [0.1, 0.2], 4, 1.0, 0.0, 1e-4, 0.0), "dt"),
    ],
)
def test_bad_hand_costs_name_the_argument(args: tuple[Any, ...], what: str) -> None:
    with pytest.raises(ValueError, match=f"^{what}:"):
        ilqr.HandCost(*args)


def test_a_hand_cost_of_its_own_is_a_problem_objective() -> None:
    arm = model("paper_arm")
    goal = hand_of([1.0, 1.5], [0.30, 0.33])
    built = chain_reach(arm, [0.2, 0.5], hand=goal)
    own = ilqr.HandCost([0.30, 0.33], goal, state_dim=10)
    x0 = np.r_[0.2, 0.5, np.zeros(8)]
    p = ilqr.Problem(arm, own, x0, 50, dt=0.01, bounds=(0.0, 1.0), initial_control=0.1)
    a, b = ilqr.solve(p, max_iter=5), ilqr.solve(built, max_iter=5)
    assert (a.nit, a.cost) == (b.nit, b.cost)
    # its dt replaces the problem's in the running cost only
    u = np.full((50, 6), 0.5)
    x = p.rollout(u).x
    fixed = ilqr.Problem(
        arm, ilqr.HandCost([0.30, 0.33], goal, 10, dt=0.02), x0, 50, dt=0.01, bounds=(0, 1)
    )
    running = 50 * 0.5 * 1e-4 * 6 * 0.25
    assert fixed.cost(x, u) - p.cost(x, u) == pytest.approx(running * (0.02 - 0.01), rel=1e-9)
    # and it simulates, under noise and by MPC
    p.noise = ilqr.noise.additive(np.full(10, 1e-8), control_dim=6)
    sim = ilqr.simulate(p, a, trials=3, seed=1)
    assert sim.cost.shape == (3,) and np.all(np.isfinite(sim.cost))
    mpc = ilqr.MPC(p)
    assert mpc.step(x0, 0).shape == (6,)


def test_a_chain_reach_with_a_hand_cost_pickles_and_solves_the_same() -> None:
    p = chain_reach(model("paper_arm"), [0.2, 0.5], hand=[0.1, 0.45], terminal_velocity_weight=0.1)
    q = pickle.loads(pickle.dumps(p))
    assert isinstance(q.objective, ilqr.HandCost)
    assert repr(q.objective) == repr(p.objective)
    assert repr(copy.deepcopy(p.objective)) == repr(p.objective)
    a, b = ilqr.solve(p, max_iter=20), ilqr.solve(q, max_iter=20)
    assert (a.nit, a.status) == (b.nit, b.status)
    assert a.cost == b.cost
    np.testing.assert_array_equal(a.u, b.u)


def test_the_hand_cost_repr_rebuilds_it() -> None:
    c = ilqr.HandCost([0.3, 0.33], [0.1, 0.4], 10, hand_weight=50, r=2e-4, dt=0.02)
    assert repr(c) == (
        "HandCost(lengths=[0.3, 0.33], target=[0.1, 0.4], state_dim=10, hand_weight=50.0, "
        "terminal_velocity_weight=0.0, r=0.0002, dt=0.02)"
    )
    d = eval(repr(c), {"HandCost": ilqr.HandCost})  # noqa: S307
    assert repr(d) == repr(c)


def test_problem_settings_of_a_quadratic_cost_refuse_a_hand_cost() -> None:
    p = chain_reach(model("elbow"), [0.5], hand=[0.0, 0.33])
    with pytest.raises(TypeError, match="objective"):
        p.target  # noqa: B018
    with pytest.raises(TypeError, match="objective: expected QuadraticCost, HandCost or Cost"):
        ilqr.solve(ilqr.Problem(p.dynamics, "cost", p.x0, p.horizon, dt=p.dt))


def test_the_docstring_example_runs() -> None:
    result = doctest.testmod(ilqr.problems)
    assert result.attempted > 0 and result.failed == 0


def test_the_readme_example_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    root = MODELS.parent
    blocks = re.findall(r"```python\n(.*?)```", (root / "README.md").read_text(), flags=re.S)
    example = [b for b in blocks if "chain_reach" in b]
    assert example, "README has no chain_reach example"
    monkeypatch.chdir(root)  # the example's path is relative to the repository
    namespace: dict[str, Any] = {}
    exec(compile("import ilqr\n" + example[0], "README.md", "exec"), namespace)  # noqa: S102
    res, reach = namespace["res"], namespace["reach"]
    assert res.success
    hand = hand_of(res.x[-1, :2], reach.objective.lengths)
    assert np.linalg.norm(hand - reach.objective.target) < 0.01
    assert repr(reach.objective).startswith("HandCost(lengths=[0.3, 0.33], target=[-0.2, 0.3], ")
