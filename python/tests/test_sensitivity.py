"""ilqr.vjp and ilqr.jvp against central differences of full re-solves: a random
LQ problem (LinearDynamics with an offset, dense QuadraticCost weights), the
built-in pendulum and torque arm (x0, the cost's weights and target, the
model's parameters) and a hand reach of a 2-segment chain from a model file (the HandCost's
parameters, exact, and the chain's, by differences of the model); the VJP and
the JVP against each other; the errors."""

from __future__ import annotations

import pathlib
from typing import Any

import numpy as np
import pytest

import ilqr

TIGHT = {"cost_tol": 1e-15, "grad_tol": 1e-13}
MODELS = pathlib.Path(__file__).resolve().parents[2] / "models"


def lq_parts() -> dict[str, Any]:
    rng = np.random.default_rng(3)
    n, m = 3, 2
    a = 0.9 * np.eye(n) + 0.2 * rng.uniform(-1, 1, (n, n))
    g = rng.uniform(-1, 1, (n, n))
    return {
        "x0": rng.uniform(-1, 1, n),
        "cost.Q": g @ g.T * 0.5 + 0.2 * np.eye(n),
        "cost.R": np.array([[0.3, 0.05], [0.05, 0.2]]),
        "cost.Qf": np.diag([2.0, 1.0, 1.5]),
        "cost.x_target": rng.uniform(-1, 1, n),
        "dynamics.A": a,
        "dynamics.B": rng.uniform(-1, 1, (n, m)),
        "dynamics.c": rng.uniform(-0.2, 0.2, n),
    }


def lq_problem(p: dict[str, Any]) -> ilqr.Problem:
    return ilqr.Problem(
        ilqr.LinearDynamics(p["dynamics.A"], p["dynamics.B"], p["dynamics.c"]),
        ilqr.QuadraticCost(
            Q=p["cost.Q"], R=p["cost.R"], Qf=p["cost.Qf"], x_target=p["cost.x_target"], dt=0.1
        ),
        x0=p["x0"],
        horizon=8,
    )


def pendulum_parts() -> dict[str, Any]:
    return {
        "x0": np.array([2.0, -0.5]),
        "cost.R": np.array([[1e-3]]),
        "cost.Qf": np.diag([2.0, 0.5]),
        "cost.x_target": np.array([0.1, 0.0]),
        "dynamics.mass": 1.0,
        "dynamics.length": 1.0,
        "dynamics.gravity": 9.8,
        "dynamics.friction": 0.01,
    }


def pendulum_problem(p: dict[str, Any]) -> ilqr.Problem:
    model = ilqr.models.Pendulum(
        mass=p["dynamics.mass"],
        length=p["dynamics.length"],
        gravity=p["dynamics.gravity"],
        friction=p["dynamics.friction"],
    )
    cost = ilqr.QuadraticCost(
        Q=np.zeros((2, 2)), R=p["cost.R"], Qf=p["cost.Qf"], x_target=p["cost.x_target"]
    )
    return ilqr.Problem(model, cost, x0=p["x0"], horizon=80, dt=0.01)


def chain_parts() -> dict[str, Any]:
    # a reach the effort keeps from the target: every cost weight matters
    return {
        "x0": np.array([0.3, 1.2, 0.0, 0.0]),
        "cost.target": np.array([0.15, 0.5]),
        "cost.hand_weight": 100.0,
        "cost.terminal_velocity_weight": 0.3,
        "cost.r": 0.05,
        "cost.lengths": np.array([0.3, 0.33]),
        "dynamics.mass": np.array([1.9, 1.1]),
        "dynamics.length": np.array([0.3, 0.33]),
        "dynamics.com": np.array([0.16, 0.16]),
        "dynamics.inertia": np.array([0.06, 0.045]),
        "dynamics.viscosity": np.array([[0.05, 0.02], [0.02, 0.05]]),
    }


def chain_model(p: dict[str, Any]) -> ilqr.models.ChainModel:
    fields = ("mass", "length", "com", "inertia")
    return ilqr.models.from_dict(
        {
            "segments": [{f: float(p["dynamics." + f][i]) for f in fields} for i in range(2)],
            "viscosity": np.asarray(p["dynamics.viscosity"]).tolist(),
            "joint_range": [[-1.0, 3.0], [0.0, 3.0]],
        }
    )


def chain_reach(p: dict[str, Any]) -> ilqr.Problem:
    """``chain_reach`` of the parameters: its HandCost has the model's lengths."""
    weights = {k: p["cost." + k] for k in ("hand_weight", "terminal_velocity_weight", "r")}
    return ilqr.problems.chain_reach(
        chain_model(p), p["x0"][:2], hand=p["cost.target"], horizon=60, integrator="rk4", **weights
    )


def chain_problem(p: dict[str, Any]) -> ilqr.Problem:
    problem = chain_reach(p)
    # the cost's own copy of the lengths, apart from the model's
    weights = {k: p["cost." + k] for k in ("hand_weight", "terminal_velocity_weight", "r")}
    problem.objective = ilqr.HandCost(p["cost.lengths"], p["cost.target"], 4, **weights)
    problem.x0 = p["x0"]
    return problem


def torque_arm_parts() -> dict[str, Any]:
    # the paper's reach with an effort weight that keeps it from the target
    return {
        "x0": np.array([0.2, 0.5, 0.0, 0.0]),
        "cost.R": 0.1 * np.eye(2),
        "cost.Qf": np.diag([1.0, 1.0, 0.1, 0.1]),
        "cost.x_target": np.array([1.0, 1.5, 0.0, 0.0]),
        "dynamics.mass": np.array([1.4, 1.0]),
        "dynamics.length": np.array([0.3, 0.33]),
        "dynamics.com": np.array([0.11, 0.16]),
        "dynamics.inertia": np.array([0.025, 0.045]),
        "dynamics.friction": np.array([[0.05, 0.025], [0.025, 0.05]]),
    }


def torque_arm_problem(p: dict[str, Any]) -> ilqr.Problem:
    fields = ("mass", "length", "com", "inertia", "friction")
    model = ilqr.models.TorqueArm(**{f: p["dynamics." + f] for f in fields})
    return ilqr.problems.torque_arm_reach(
        dynamics=model, x0=p["x0"], R=p["cost.R"], Qf=p["cost.Qf"], target=p["cost.x_target"]
    )


CASES = {
    "lq": (lq_parts, lq_problem),
    "pendulum": (pendulum_parts, pendulum_problem),
    "chain": (chain_parts, chain_problem),
    "torque_arm": (torque_arm_parts, torque_arm_problem),
}


def solved(problem: ilqr.Problem, warm: Any = None) -> ilqr.OptimizeResult:
    result = ilqr.solve(problem, u_init=warm, method="ddp", max_iter=1000, **TIGHT)
    assert result.success, result.status
    return result


def directions(parts: dict[str, Any]) -> list[tuple[str, tuple[int, ...], dict[str, Any]]]:
    """Unit changes of every parameter (symmetric ones of the weights)."""
    out = []
    for name, value in parts.items():
        value = np.asarray(value, dtype=float)
        for index in np.ndindex(value.shape):
            d = np.zeros_like(value)
            if name in ("cost.Q", "cost.R", "cost.Qf"):
                i, j = index
                d[i, j] += 0.5
                d[j, i] += 0.5
            else:
                d[index] = 1.0
            out.append((name, index, {name: d}))
    return out


def resolve_difference(
    parts: dict[str, Any], make: Any, change: dict[str, Any], warm: Any
) -> tuple[np.ndarray, np.ndarray, float]:
    ((name, d),) = change.items()
    size = np.max(np.abs(np.asarray(parts[name], dtype=float)))
    h = 1e-5 * (size if size > 0 else 1.0)

    def at(sign: float) -> ilqr.OptimizeResult:
        p = dict(parts)
        p[name] = np.asarray(parts[name], dtype=float) + sign * h * d
        return solved(make(p), warm)

    plus, minus = at(1.0), at(-1.0)
    return (
        (plus.x - minus.x) / (2 * h),
        (plus.u - minus.u) / (2 * h),
        (plus.cost - minus.cost) / (2 * h),
    )


@pytest.mark.parametrize("case", sorted(CASES))
def test_vjp_and_jvp_equal_differences_of_re_solves(case: str) -> None:
    make_parts, make = CASES[case]
    parts = make_parts()
    problem = make(parts)
    result = solved(problem)
    rng = np.random.default_rng(5)
    x_bar = rng.uniform(-1, 1, result.x.shape)
    u_bar = rng.uniform(-1, 1, result.u.shape)
    cost_bar = 0.4
    grads = ilqr.vjp(problem, result, x_bar=x_bar, u_bar=u_bar, cost_bar=cost_bar)
    for name in parts:
        assert grads[name].shape == np.shape(parts[name]), name
    for name, index, change in directions(parts):
        dx, du, dcost = resolve_difference(parts, make, change, result.u)
        d = ilqr.jvp(problem, result, change)
        scale = max(np.max(np.abs(dx)), np.max(np.abs(du)), 1e-8)
        err = max(np.max(np.abs(d["x"] - dx)), np.max(np.abs(d["u"] - du))) / scale
        assert err < 1e-6, (name, index, err)
        assert abs(d["cost"] - dcost) <= 1e-6 * max(abs(dcost), 1e-8), (name, index)
        fd = float(np.sum(x_bar * dx) + np.sum(u_bar * du) + cost_bar * dcost)
        assert abs(grads[name][index] - fd) <= 1e-6 * max(abs(fd), scale), (name, index)


@pytest.mark.parametrize("case", sorted(CASES))
def test_jvp_and_vjp_are_adjoint(case: str) -> None:
    make_parts, make = CASES[case]
    parts = make_parts()
    problem = make(parts)
    result = solved(problem)
    rng = np.random.default_rng(6)
    x_bar = rng.uniform(-1, 1, result.x.shape)
    u_bar = rng.uniform(-1, 1, result.u.shape)
    grads = ilqr.vjp(problem, result, x_bar, u_bar, cost_bar=-0.7)
    tangents = {}
    for name, value in parts.items():
        t = rng.uniform(-1, 1, np.shape(value))
        if name in ("cost.Q", "cost.R", "cost.Qf"):
            t = 0.5 * (t + t.T)
        tangents[name] = t
    d = ilqr.jvp(problem, result, tangents)
    lhs = np.sum(x_bar * d["x"]) + np.sum(u_bar * d["u"]) - 0.7 * d["cost"]
    rhs = sum(float(np.sum(grads[name] * t)) for name, t in tangents.items())
    # the pendulum's model parameters are differenced differently each way
    tol = 1e-10 if case == "lq" else 1e-7
    assert abs(lhs - rhs) <= tol * max(abs(lhs), 1.0)


def test_the_gradients_are_named_by_the_problem() -> None:
    problem = lq_problem(lq_parts())
    result = solved(problem)
    assert sorted(ilqr.vjp(problem, result)) == sorted(lq_parts())
    pendulum = pendulum_problem(pendulum_parts())
    names = set(ilqr.vjp(pendulum, solved(pendulum)))
    assert {"x0", "cost.Q", "dynamics.mass", "dynamics.friction"} <= names
    # no weights: zero gradients
    zero = ilqr.vjp(problem, result)
    assert all(np.all(g == 0.0) for g in zero.values())
    # ilqr.parameters lists the names and shapes vjp returns
    full = ilqr.vjp(pendulum, solved(pendulum), cost_bar=1.0)
    assert ilqr.parameters(pendulum) == {k: np.shape(v) for k, v in full.items()}


def test_a_selection_of_parameters_is_the_same_gradient_for_less() -> None:
    pendulum = pendulum_problem(pendulum_parts())
    result = solved(pendulum)
    x_bar = np.ones_like(result.x)
    full = ilqr.vjp(pendulum, result, x_bar=x_bar, cost_bar=1.0)
    for names in (["dynamics.length"], ["cost.R", "dynamics.friction", "x0"], []):
        some = ilqr.vjp(pendulum, result, x_bar=x_bar, cost_bar=1.0, params=names)
        assert sorted(some) == sorted(names)
        for name in names:
            # the differenced parameters are differenced alike either way
            np.testing.assert_array_equal(some[name], full[name])
    with pytest.raises(ValueError, match='params: "dynamics.lenght" is not a parameter.*"x0"'):
        ilqr.vjp(pendulum, result, cost_bar=1.0, params=["dynamics.lenght"])


def test_a_result_that_has_not_converged_is_an_error() -> None:
    problem = pendulum_problem(pendulum_parts())
    result = ilqr.solve(problem, max_iter=1)
    assert not result.success
    with pytest.raises(ValueError, match="converged solution.*max_iterations"):
        ilqr.vjp(problem, result, cost_bar=1.0)
    with pytest.raises(ValueError, match="converged solution"):
        ilqr.jvp(problem, result, {"x0": [1.0, 0.0]})


def test_bad_arguments_are_named_errors() -> None:
    problem = lq_problem(lq_parts())
    result = solved(problem)
    with pytest.raises(ValueError, match='"cost.W" is not a parameter.*"cost.Qf"'):
        ilqr.jvp(problem, result, {"cost.W": 1.0})
    with pytest.raises(ValueError, match="x_bar"):
        ilqr.vjp(problem, result, x_bar=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="tangents"):
        ilqr.jvp(problem, result, {"x0": [1.0]})


def test_the_muscle_arm_by_its_parameter_tables() -> None:
    # bounded controls (those on a bound held), ~100 model parameters by
    # central differences of the model; one against DDP re-solves (a step of
    # 3e-4 relative: smaller ones meet the re-solves' own precision)
    problem = ilqr.problems.muscle_arm_reach()
    result = solved(problem)
    grads = ilqr.vjp(problem, result, cost_bar=1.0)
    for name in ("x0", "cost.R", "dynamics.mass", "dynamics.moment_arms", "dynamics.t_act"):
        assert name in grads, name
    assert grads["dynamics.moment_arms"].shape == (6, 2, 3)
    params = problem.dynamics.params
    name, h = "specific_tension", 1e-2
    d = ilqr.jvp(problem, result, {"dynamics." + name: 1.0})

    def at(sign: float) -> ilqr.OptimizeResult:
        changed = dict(params)
        changed[name] = params[name] + sign * h
        p = ilqr.problems.muscle_arm_reach()
        p.dynamics = ilqr.models.MuscleArm(**changed)
        return solved(p, result.u)

    plus, minus = at(1.0), at(-1.0)
    fd = (plus.u - minus.u) / (2 * h)
    assert np.max(np.abs(d["u"] - fd)) < 1e-5 * np.max(np.abs(fd))
    fd_cost = (plus.cost - minus.cost) / (2 * h)
    assert abs(d["cost"] - fd_cost) < 1e-5 * abs(fd_cost)
    assert abs(grads["dynamics." + name] - d["cost"]) < 1e-8 * abs(d["cost"])


def muscle_parts() -> dict[str, Any]:
    # the reach of examples/inverse_optimal_control.py: effort 3, to (1.3, 1.0)
    table = ilqr.models.MuscleArm().params
    return {
        "x0": np.array([0.2, 0.5] + [0.0] * 8),
        "cost.R": 3.0 * np.eye(6),
        "cost.Qf": np.diag([1.0, 1.0, 0.03, 0.03] + [0.0] * 6),
        "cost.x_target": np.array([1.3, 1.0] + [0.0] * 8),
        **{f"dynamics.{k}": np.asarray(table[k], dtype=float) for k in MUSCLE_FIELDS},
    }


MUSCLE_FIELDS = ("mass", "inertia", "pcsa", "t_act", "t_deact")


def muscle_problem(p: dict[str, Any]) -> ilqr.Problem:
    table = ilqr.models.MuscleArm().params
    table.update({k: p["dynamics." + k] for k in MUSCLE_FIELDS})
    return ilqr.problems.muscle_arm_reach(
        dynamics=ilqr.models.MuscleArm(**table),
        x0=p["x0"],
        R=p["cost.R"],
        Qf=p["cost.Qf"],
        target=p["cost.x_target"],
    )


# (parameter, index, tolerance): the directions in which the muscle arm's optimum
# is differentiable. Not: x0's velocities (7.6e-3, 2.5e-4: a changed start
# changes which muscles the first steps use) and R's entries on a muscle held
# at 0 (a cross term releases it one way and not the other: no derivative).
MUSCLE_DIRECTIONS = [
    ("x0", (0,), 1e-6),
    ("x0", (1,), 1e-6),
    ("cost.R", (0, 0), 1e-6),
    ("cost.R", (2, 2), 1e-6),
    ("cost.R", (0, 2), 1e-6),
    ("cost.Qf", (1, 1), 1e-6),
    ("cost.Qf", (2, 2), 1e-6),
    ("cost.x_target", (0,), 1e-6),
    ("dynamics.mass", (1,), 1e-6),
    ("dynamics.inertia", (0,), 1e-6),
    ("dynamics.t_act", (), 1e-6),
    ("dynamics.t_deact", (), 1e-5),
    ("dynamics.pcsa", (2,), 1e-5),
]


def test_the_muscle_arm_reach_against_re_solves() -> None:
    parts = muscle_parts()
    problem = muscle_problem(parts)
    result = solved(problem)
    for name, index, tol in MUSCLE_DIRECTIONS:
        d = np.zeros_like(np.asarray(parts[name], dtype=float))
        d[index] = 1.0
        if name in ("cost.R", "cost.Qf") and index[0] != index[1]:
            d[index[::-1]] = 1.0
            d *= 0.5
        dx, du, dcost = resolve_difference(parts, muscle_problem, {name: d}, result.u)
        t = ilqr.jvp(problem, result, {name: d})
        scale = max(np.max(np.abs(dx)), np.max(np.abs(du)))
        err = max(np.max(np.abs(t["x"] - dx)), np.max(np.abs(t["u"] - du))) / scale
        assert err < tol, (name, index, err)
        assert abs(t["cost"] - dcost) <= tol * abs(dcost), (name, index)


def test_the_hand_reach_names_its_cost_and_chain_parameters() -> None:
    problem = chain_problem(chain_parts())
    shapes = {name: np.shape(v) for name, v in chain_parts().items()}
    assert ilqr.parameters(problem) == shapes
    # a muscle-driven chain from a file: its muscles' values as the model holds
    # them (max_force, whether the file gives it or pcsa), arms at every joint
    arm = ilqr.models.from_file(MODELS / "three_segment_arm.json")
    reach = ilqr.problems.chain_reach(arm, [0.3, 1.2, 0.2], hand=[0.2, 0.5])
    names = ilqr.parameters(reach)
    assert names["cost.lengths"] == (3,) and names["cost.target"] == (2,)
    assert names["dynamics.inertia"] == (3,) and names["dynamics.viscosity"] == (3, 3)
    assert names["dynamics.joint_range"] == (3, 2)
    assert names["dynamics.max_force"] == (8,) and names["dynamics.moment_arms"] == (8, 3, 3)
    assert names["dynamics.t_act"] == () and names["dynamics.tension.vmax"] == ()
    assert "dynamics.pcsa" not in names and "dynamics.specific_tension" not in names
    # a selection differences only the blocks named, and equals the full gradient
    result = solved(problem)
    full = ilqr.vjp(problem, result, cost_bar=1.0)
    some = ilqr.vjp(problem, result, cost_bar=1.0, params=["dynamics.inertia", "cost.lengths"])
    assert sorted(some) == ["cost.lengths", "dynamics.inertia"]
    for name in some:
        np.testing.assert_array_equal(some[name], full[name])
    with pytest.raises(ValueError, match='"dynamics.lenght" is not a parameter.*"cost.lengths"'):
        ilqr.vjp(problem, result, cost_bar=1.0, params=["dynamics.lenght"])


def test_a_segments_length_moves_the_dynamics_and_the_hand_cost() -> None:
    # chain_reach's HandCost reads the model's lengths: the derivative of the
    # optimal cost in a segment's physical length is dynamics.length + cost.lengths
    parts = chain_parts()

    def reach(length: float) -> ilqr.Problem:
        p = dict(parts, **{"dynamics.length": np.array([length, 0.33])})
        problem = chain_reach(p)
        assert np.array_equal(problem.objective.lengths, [length, 0.33])
        return problem

    problem = reach(0.3)
    result = solved(problem)
    grads = ilqr.vjp(problem, result, cost_bar=1.0)
    total = grads["dynamics.length"][0] + grads["cost.lengths"][0]
    h = 1e-5
    plus, minus = solved(reach(0.3 + h), result.u), solved(reach(0.3 - h), result.u)
    fd = (plus.cost - minus.cost) / (2 * h)
    assert abs(total - fd) <= 1e-6 * abs(fd), (total, fd)
    # each part alone is not it
    for name in ("dynamics.length", "cost.lengths"):
        assert abs(grads[name][0] - fd) > 1e-2 * abs(fd), name
