"""LinearDynamics + QuadraticCost: exact in one iteration, any array layout."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import A2, B2, double_integrator, lq_optimum
from hypothesis import given, settings
from hypothesis import strategies as st

import ilqr


def test_double_integrator_matches_closed_form():
    p = double_integrator(horizon=30)
    r = ilqr.solve(p)
    u, J = lq_optimum(
        [A2] * 30,
        [B2] * 30,
        [np.zeros(2)] * 30,
        np.zeros((2, 2)),
        np.array([[1e-2]]),
        np.eye(2),
        np.array([1.0, 0.0]),
        np.zeros(2),
        30,
        1.0,
    )
    assert r.success and r.nit == 1
    assert r.cost == pytest.approx(J, rel=1e-10)
    np.testing.assert_allclose(r.u, u, atol=1e-9)


def test_result_shapes_and_fields():
    p = double_integrator(horizon=20)
    r = ilqr.solve(p)
    assert r.x.shape == (21, 2) and r.u.shape == (20, 1)
    assert r.K.shape == (20, 1, 2) and r.k.shape == (20, 1)
    assert r.x.dtype == np.float64
    assert r.cost_history.shape == (r.nit + 1,)
    assert r.cost_history[-1] == r.cost
    for key in (
        "cost",
        "expected_reduction",
        "regularization",
        "step",
        "gradient_norm",
        "accepted",
        "time_backward",
    ):
        assert r.trace[key].shape == (r.nit,), key
    assert r.status == "converged_gradient" or r.status == "converged_cost"
    assert isinstance(r.message, str) and r.message
    assert r.method == "ilqr" and r.time >= 0
    assert r.nfev > 0 and r.njev > 0 and r.evaluations["cost"] > 0
    np.testing.assert_array_equal(r.x[0], [0.0, 0.0])
    text = repr(r)
    assert "cost" in text and "nit" in text and "array(shape=(21, 2)" in text


def test_rollout_and_cost_agree_with_solution():
    p = double_integrator()
    r = ilqr.solve(p)
    ro = p.rollout(r.u)
    np.testing.assert_allclose(ro.x, r.x, atol=1e-12)
    assert ro.cost == pytest.approx(r.cost, rel=1e-12)
    assert p.cost(r.x, r.u) == pytest.approx(r.cost, rel=1e-12)
    zero = p.rollout(np.zeros((30, 1)))
    assert zero.cost == pytest.approx(0.5)  # 0.5 |x_N - x*|^2 with x_N = 0


def test_any_dtype_and_layout_gives_the_same_answer():
    base = ilqr.solve(double_integrator())
    Af = np.asfortranarray(A2)
    At = np.ascontiguousarray(A2.T).T  # a transposed (column-major) view
    assert not At.flags.c_contiguous
    B_strided = np.zeros((2, 3))[:, ::3]
    B_strided[:] = B2
    assert not B_strided.flags.c_contiguous
    variants = [
        (A2.tolist(), B2.tolist()),
        (A2.astype(np.float32), B2.astype(np.float32)),
        (Af, B_strided),
        (At, np.asfortranarray(B2)),
    ]
    for A, B in variants:
        cost = ilqr.QuadraticCost(
            Q=np.zeros(2, dtype=np.int64),
            R=[1e-2],
            Qf=[1, 1],
            x_target=np.array([1, 0], dtype=np.int32),
        )
        p = ilqr.Problem(ilqr.LinearDynamics(A, B), cost, x0=(0, 0), horizon=np.int64(30))
        r = ilqr.solve(p)
        np.testing.assert_allclose(r.u, base.u, rtol=1e-6, atol=1e-9)
        assert r.cost == pytest.approx(base.cost, rel=1e-6)


def test_column_major_matrix_is_read_as_its_values():
    # a non-symmetric A: if a transposed view were read in memory order the
    # rollout would differ
    A = np.array([[1.0, 0.3], [-0.2, 0.9]])
    At = np.asfortranarray(A)
    u = np.ones((5, 1))
    cost = ilqr.QuadraticCost(Q=[1, 1], R=[1], Qf=[1, 1])
    x_c = ilqr.Problem(ilqr.LinearDynamics(A, B2), cost, [1, 2], 5).rollout(u).x
    x_f = ilqr.Problem(ilqr.LinearDynamics(At, B2), cost, [1, 2], 5).rollout(u).x
    x_t = ilqr.Problem(ilqr.LinearDynamics(A.T.copy().T, B2), cost, [1, 2], 5).rollout(u).x
    np.testing.assert_array_equal(x_c, x_f)
    np.testing.assert_array_equal(x_c, x_t)
    np.testing.assert_allclose(x_c[1], A @ [1, 2] + B2 @ [1.0])


def test_u_init_shapes():
    p = double_integrator(horizon=10)
    r1 = ilqr.solve(p, u_init=np.zeros((10, 1)))
    r2 = ilqr.solve(p, u_init=np.zeros(10))  # (N,) accepted when m == 1
    r3 = ilqr.solve(p, u_init=np.zeros((1, 10)).T)
    np.testing.assert_allclose(r1.u, r2.u)
    np.testing.assert_allclose(r1.u, r3.u)


def test_time_varying_with_offset_matches_closed_form():
    rng = np.random.default_rng(3)
    N, n, m = 12, 3, 2
    A = np.eye(n) + 0.1 * rng.standard_normal((N, n, n))
    B = 0.5 * rng.standard_normal((N, n, m))
    c = 0.1 * rng.standard_normal((N, n))
    Q, R, Qf = np.diag([1.0, 0.5, 0.1]), np.array([[0.3, 0.1], [0.1, 0.2]]), 5 * np.eye(n)
    target, x0, dt = np.array([1.0, -1.0, 0.5]), np.array([0.2, 0.0, -0.3]), 0.1
    sys = ilqr.LinearDynamics(A, B, c)
    assert sys.steps == N
    p = ilqr.Problem(sys, ilqr.QuadraticCost(Q, R, Qf, target), x0, N, dt=dt)
    r = ilqr.solve(p)
    u, J = lq_optimum(list(A), list(B), list(c), Q, R, Qf, target, x0, N, dt)
    assert r.nit == 1 and r.success
    assert r.cost == pytest.approx(J, rel=1e-10)
    np.testing.assert_allclose(r.u, u, atol=1e-8)


def test_bounds_are_respected():
    p = double_integrator(horizon=30, bounds=(-0.5, 0.5))
    r = ilqr.solve(p)
    assert r.u.min() >= -0.5 - 1e-12 and r.u.max() <= 0.5 + 1e-12
    assert np.isclose(np.abs(r.u).max(), 0.5)
    r2 = ilqr.solve(double_integrator(horizon=30, bounds=([-0.5], None)))
    assert r2.u.min() >= -0.5 - 1e-12


def test_verbose_prints_a_header_every_early_iteration_and_a_summary(capsys):
    r = ilqr.solve(double_integrator(horizon=10, bounds=(-0.1, 0.1)), verbose=True)
    out = capsys.readouterr().out.strip().splitlines()
    assert out[0].split()[:2] == ["iter", "cost"] and "mu" in out[0] and "|grad|" in out[0]
    assert r.nit <= 10 and len(out) == r.nit + 2
    assert out[-1].startswith(f"ilqr: {r.status} after {r.nit} iterations")
    assert "evaluations: dynamics" in out[-1]
    assert float(out[-1].split(", cost ")[1].split(",")[0]) == pytest.approx(r.cost, rel=1e-10)


def test_a_long_solves_log_thins_out_and_verbose_k_prints_every_kth(capsys):
    p = ilqr.problems.pendulum_swing_up()
    r = ilqr.solve(p, method="cgd", verbose=True)
    assert r.nit > 100
    lines = capsys.readouterr().out.strip().splitlines()
    shown = [int(line.split()[0]) for line in lines[1:-1]]
    decades = [
        i for i in range(1, r.nit + 1) if i <= 10 or (i <= 100 and i % 10 == 0) or i % 100 == 0
    ]
    assert shown == decades
    ilqr.solve(p, method="cgd", verbose=50)
    lines = capsys.readouterr().out.strip().splitlines()
    assert [int(line.split()[0]) for line in lines[1:-1]] == [1] + list(range(50, r.nit + 1, 50))
    ilqr.solve(p, method="cgd", verbose=0)
    assert capsys.readouterr().out == ""
    with pytest.raises(TypeError, match="verbose"):
        ilqr.solve(p, verbose=-2)


def test_callback_sees_every_iteration_and_can_stop():
    seen = []
    p = double_integrator(horizon=10, bounds=(-0.1, 0.1))
    r = ilqr.solve(p, callback=lambda rec: seen.append(rec))
    assert [s["iteration"] for s in seen] == list(range(1, r.nit + 1))
    assert seen[-1]["cost"] == r.cost
    stopped = ilqr.solve(p, callback=lambda rec: True)
    assert stopped.status == "stopped" and stopped.nit == 1 and not stopped.success


def test_callback_records_and_trace_have_the_same_fields():
    seen = []
    r = ilqr.solve(ilqr.problems.torque_arm_reach(), callback=seen.append)
    assert r.nit == len(seen) > 1
    assert [list(s) for s in seen] == [list(r.trace)] * r.nit
    for key, column in r.trace.items():
        assert column.shape == (r.nit,), key
        kind = type(seen[0][key])
        assert column.dtype == {int: np.int64, float: np.float64, bool: np.bool_}[kind], key
        assert column.tolist() == [s[key] for s in seen], key
    assert r.trace["iteration"].tolist() == list(range(1, r.nit + 1))


def test_an_empty_trace_keeps_its_columns_and_dtypes():
    full = ilqr.solve(double_integrator(horizon=10)).trace
    empty = ilqr.solve(double_integrator(horizon=10), max_iter=0).trace
    assert list(empty) == list(full)
    for key, column in empty.items():
        assert column.shape == (0,) and column.dtype == full[key].dtype, key


def test_max_iter_and_options():
    p = double_integrator(horizon=10, bounds=(-0.1, 0.1))
    # a heavily regularised first step cannot be the exact one
    r = ilqr.solve(p, max_iter=1, tol=1e-9, mu_init=1e6, grad_tol=1e-12)
    assert r.nit == 1 and r.status == "max_iterations"


def test_problem_settings_can_be_changed():
    p = double_integrator(horizon=10)
    before = ilqr.solve(p)
    p.target = [2.0, 0.0]
    r = ilqr.solve(p)
    np.testing.assert_allclose(r.x, 2 * before.x, atol=1e-9)  # linear in the target
    p.R = [[1.0]]
    assert ilqr.solve(p).cost > r.cost
    p.horizon = 15
    assert ilqr.solve(p).x.shape == (16, 2)
    np.testing.assert_array_equal(p.Qf, np.eye(2))


@st.composite
def lq_problems(draw):
    n = draw(st.integers(1, 3))
    m = draw(st.integers(1, 2))
    N = draw(st.integers(1, 8))
    seed = draw(st.integers(0, 2**32 - 1))
    dt = draw(st.sampled_from([0.1, 1.0]))
    rng = np.random.default_rng(seed)
    A = rng.uniform(-1, 1, (n, n)) + np.eye(n)
    B = rng.uniform(-1, 1, (n, m))
    L = rng.uniform(-1, 1, (n, n))
    Lf = rng.uniform(-1, 1, (n, n))
    Lr = rng.uniform(-1, 1, (m, m))
    Q, Qf, R = L @ L.T, Lf @ Lf.T + 0.1 * np.eye(n), Lr @ Lr.T + 0.1 * np.eye(m)
    target = rng.uniform(-2, 2, n)
    x0 = rng.uniform(-2, 2, n)
    return A, B, Q, R, Qf, target, x0, N, dt


@settings(max_examples=60, deadline=None)
@given(lq_problems())
def test_random_lq_one_iteration_reaches_closed_form(prob):
    A, B, Q, R, Qf, target, x0, N, dt = prob
    p = ilqr.Problem(ilqr.LinearDynamics(A, B), ilqr.QuadraticCost(Q, R, Qf, target), x0, N, dt=dt)
    r = ilqr.solve(p)
    u, J = lq_optimum([A] * N, [B] * N, [np.zeros(len(x0))] * N, Q, R, Qf, target, x0, N, dt)
    assert r.nit == 1
    assert r.success
    # the step removes the initial cost J0: rounding leaves an error of order
    # eps * J0 (found: J0 = 3.65e6 from an unstable A, J = 0.79, error 4.3e-10)
    j0 = r.cost_history[0]
    assert r.cost == pytest.approx(J, rel=1e-9, abs=1e-12 + 1e-14 * j0)
    np.testing.assert_allclose(r.u, u, rtol=1e-6, atol=1e-8 * max(1.0, np.abs(u).max()))
