"""The names Python lists (methods, statuses, options, integrators, record
fields) are the Rust core's tables, and exactly what the core accepts and
returns."""

from __future__ import annotations

import pathlib
import re

import numpy as np
import pytest
from conftest import A2, B2, double_integrator

import ilqr
from ilqr import _ilqr

CONVERGED = {"converged_cost", "converged_gradient"}


def test_the_tables_are_tuples_of_distinct_names():
    for table in (
        _ilqr.METHODS,
        _ilqr.STATUSES,
        _ilqr.OPTIONS,
        _ilqr.INTEGRATORS,
        _ilqr.RECORD_FIELDS,
    ):
        assert isinstance(table, tuple) and table
        assert all(isinstance(name, str) and name for name in table)
        assert len(set(table)) == len(table)
    assert ilqr.METHODS == _ilqr.METHODS
    assert "METHODS" in ilqr.__all__
    assert CONVERGED <= set(_ilqr.STATUSES)
    assert "other" not in _ilqr.STATUSES


# --- methods -----------------------------------------------------------------


@pytest.mark.parametrize("method", ilqr.METHODS)
def test_every_listed_method_solves_a_small_lq_problem(method):
    ref = ilqr.solve(double_integrator(horizon=10), method="ilqr")
    r = ilqr.solve(double_integrator(horizon=10), method=method, max_iter=2000)
    assert r.method == method
    assert r.success, r.message
    assert r.cost == pytest.approx(ref.cost, rel=1e-9)


@pytest.mark.parametrize("method", ilqr.METHODS)
def test_every_listed_method_solves_a_paper_problem(method):
    ref = ilqr.solve(ilqr.problems.torque_arm_reach(), method="ilqr")
    p = ilqr.problems.torque_arm_reach()
    r = ilqr.solve(p, method=method)
    assert r.method == method and r.status in _ilqr.STATUSES
    assert r.success, r.message
    assert r.cost == pytest.approx(ref.cost, rel=1e-6)
    np.testing.assert_allclose(r.x[-1, :2], p.target[:2], atol=1e-2)


@pytest.mark.parametrize("method", ["newton", "ILQR-X", ""])
def test_an_unlisted_method_is_rejected_naming_it_and_the_listed_ones(method):
    with pytest.raises(ValueError) as info:
        ilqr.solve(double_integrator(horizon=5), method=method)
    msg = str(info.value)
    assert "method" in msg and f'"{method}"' in msg, msg
    for name in ilqr.METHODS:
        assert f'"{name}"' in msg, (name, msg)


ROOT = pathlib.Path(__file__).resolve().parents[2]


def _section(text: str, start: str, end: str) -> str:
    """The text from ``start`` (which must occur once) to the next ``end``."""
    assert text.count(start) == 1, start
    rest = text[text.index(start) + len(start) :]
    assert end in rest, end
    return rest[: rest.index(end)]


def _camel_to_name(variant: str) -> str:
    """``IlqrPaper`` -> ``ilqr-paper``: a ``Method`` variant as its name."""
    return re.sub(r"(?<!^)(?=[A-Z])", "-", variant).lower()


def test_one_list_of_methods():
    """``ilqr.METHODS`` (the core's ``Method::ALL``), the methods
    ``ilqr.solve``'s docstring describes, those README.md lists (Python and
    Rust sections) and docs/architecture.md's method files agree."""
    methods = set(ilqr.METHODS)
    assert ilqr.solve.__doc__ is not None
    doc = _section(ilqr.solve.__doc__, "``method`` is one of :data:`METHODS`:", "Another name")
    assert set(re.findall(r'``"([^"`]+)"``', doc)) == methods, doc

    readme = (ROOT / "README.md").read_text()
    python = _section(readme, "\n## Python\n", "\n## ")
    listed = _section(python, "`method` is one of `ilqr.METHODS`", ";")
    assert set(re.findall(r'`"([^"`]+)"`', listed)) == methods, listed
    rust = _section(readme, "with any of `Method::ALL` (", " — ")
    assert {_camel_to_name(v) for v in re.findall(r"`(\w+)`", rust)} == methods, rust

    architecture = (ROOT / "docs" / "architecture.md").read_text()
    files = _section(architecture, " methods/ ", " stages/ ")
    stems = {f.replace("_", "-") for f in re.findall(r"(\w+)\.rs", files)} - {"mod"}
    assert stems <= methods, files
    words = {w.lower().replace("_", "-") for w in re.findall(r"[\w-]+", files)}
    assert methods <= words, (methods - words, files)


# --- statuses ----------------------------------------------------------------

# a cost concave in u: Q_uu is negative definite
CONCAVE = ilqr.Problem(
    ilqr.LinearDynamics(A2, B2),
    ilqr.Cost(running=lambda x, u: -float(u @ u), terminal=lambda x: float(x @ x)),
    x0=[1.0, 0.0],
    horizon=10,
)


def _non_finite() -> ilqr.OptimizeResult:
    p = double_integrator(horizon=5)
    p.dynamics = ilqr.DiscreteDynamics(lambda x, u: np.full(2, np.inf), 2, 1)
    return ilqr.solve(p)


# ILQR as in the paper on a bounded LQ problem: clipping the unconstrained
# step stalls it away from the bounded optimum
A_STALL = np.zeros((2, 2))
B_STALL = [[-0.8566, 0.0, 2.0], [1.9286, 0.0, 0.0]]
R_STALL = [[1.1248, 0.0794, -0.7513], [0.0794, 0.7705, -0.034], [-0.7513, -0.034, 1.1636]]
Q_STALL = [[3.8182, -3.908], [-3.908, 4.0]]
STALLING = ilqr.Problem(
    ilqr.LinearDynamics(A_STALL, B_STALL),
    ilqr.QuadraticCost(Q=Q_STALL, R=R_STALL, Qf=[0.0, 2.07], x_target=[-2.0222, -4.8726]),
    x0=[-2.6456, -2.6456],
    horizon=2,
    dt=1.0,
    bounds=([0.0, -1.5, -1.5], np.inf),
)


# one case for every status the core can end with
STATUS_CASES = {
    "converged_gradient": lambda: ilqr.solve(ilqr.problems.torque_arm_reach()),
    # Gauss-Newton throughout: the cost stops changing before the gradient is
    # below grad_tol, but it is below sqrt(grad_tol) times its initial value
    "converged_cost": lambda: ilqr.solve(
        ilqr.problems.torque_arm_reach(), grad_tol=1e-12, second_order_below=0.0
    ),
    # the paper's ILQR clips its full step at active bounds and stops moving
    "stalled": lambda: ilqr.solve(STALLING, method="ilqr-paper"),
    "max_iterations": lambda: ilqr.solve(ilqr.problems.torque_arm_reach(), max_iter=1),
    "stopped": lambda: ilqr.solve(ilqr.problems.torque_arm_reach(), callback=lambda r: True),
    "non_finite": _non_finite,
    "diverged": lambda: ilqr.solve(CONCAVE, method="ilqr-paper"),
    "no_descent": lambda: ilqr.solve(CONCAVE, mu_max=1.0),
    "unbounded": lambda: ilqr.solve(CONCAVE, method="ilqr", max_iter=1000),
    "time_limit": lambda: ilqr.solve(ilqr.problems.torque_arm_reach(), max_time=1e-9),
    # upright at the end and the final angle at least 0.5: no feasible point
    "infeasible": lambda: ilqr.solve(
        ilqr.problems.pendulum_swing_up(
            constraints=[
                ilqr.constraints.terminal_state([0.0, 0.0]),
                ilqr.constraints.StateBounds([0.5, -np.inf], [np.inf, np.inf], knots="terminal"),
            ]
        ),
        max_outer=12,
    ),
    # -u^2 + u^4 from u = 0: zero gradient at a maximum
    "stationary_point": lambda: ilqr.solve(
        ilqr.Problem(
            ilqr.LinearDynamics([[1.0]], [[1.0]]),
            ilqr.Cost(lambda x, u: u[0] ** 4 - u[0] ** 2, lambda x: 0.0),
            x0=[0.0],
            horizon=3,
        )
    ),
}


@pytest.mark.parametrize("method", ["ilqr-paper"])
def test_clipping_that_stalls_is_not_reported_as_converged(method):
    r = ilqr.solve(STALLING, method=method)
    assert r.status == "stalled", r.message
    assert not r.success
    ref = ilqr.solve(STALLING, method="ilqr")
    assert ref.success and ref.cost < r.cost


def test_a_cost_unbounded_below_is_reported_unbounded_not_converged():
    r = ilqr.solve(CONCAVE, method="ilqr", max_iter=1000)
    assert r.status == "unbounded" and not r.success
    assert r.cost <= -1e150


def test_success_is_true_exactly_for_the_converged_statuses():
    seen = set()
    for case in STATUS_CASES.values():
        r = case()
        seen.add(r.status)
        assert r.success is (r.status in CONVERGED), r.status
    assert seen == set(_ilqr.STATUSES)


@pytest.mark.parametrize("expected", STATUS_CASES)
def test_each_status_is_reported_by_its_name(expected):
    r = STATUS_CASES[expected]()
    assert r.status in _ilqr.STATUSES
    assert r.status == expected, r.message
    assert r.success is (expected in CONVERGED)
    assert isinstance(r.message, str) and r.message


def test_the_status_cases_cover_every_status_of_the_core():
    assert set(STATUS_CASES) == set(_ilqr.STATUSES)


def test_a_lq_solve_converges():
    r = ilqr.solve(double_integrator())
    assert r.status in CONVERGED and r.success


# --- iteration records -------------------------------------------------------


def test_callback_records_and_trace_have_the_cores_record_fields():
    seen = []
    r = ilqr.solve(ilqr.problems.torque_arm_reach(), callback=seen.append)
    assert seen and len(seen) == r.nit
    for record in seen:
        assert tuple(record) == _ilqr.RECORD_FIELDS
    assert tuple(r.trace) == _ilqr.RECORD_FIELDS
    assert tuple(_non_finite().trace) == _ilqr.RECORD_FIELDS  # empty trace


# --- options -----------------------------------------------------------------


def test_every_listed_option_is_accepted_and_has_a_default():
    assert set(_ilqr.OPTION_DEFAULTS) == set(_ilqr.OPTIONS)
    assert _ilqr.OPTION_DEFAULTS["max_iter"] == 200
    p = ilqr.problems.torque_arm_reach()
    ref = ilqr.solve(p)
    for name, default in _ilqr.OPTION_DEFAULTS.items():
        value = int(default) if name == "max_iter" else default
        r = ilqr.solve(p, **{name: value})
        assert (r.nit, r.cost) == (ref.nit, ref.cost), name


@pytest.mark.parametrize("name", ["foo", "maxiter", "tol_cost"])
def test_an_unknown_option_is_rejected_naming_it_and_listing_the_options(name):
    with pytest.raises(TypeError) as info:
        ilqr.solve(double_integrator(horizon=5), **{name: 1.0})
    msg = str(info.value)
    assert f'"{name}"' in msg, msg
    for option in _ilqr.OPTIONS:
        assert option in msg, (option, msg)


def test_an_option_that_is_not_a_number_is_rejected_naming_it():
    with pytest.raises(TypeError, match="mu_init: expected a number, got str"):
        ilqr.solve(double_integrator(horizon=5), mu_init="small")


# --- integrators -------------------------------------------------------------


@pytest.mark.parametrize("integrator", _ilqr.INTEGRATORS)
def test_every_listed_integrator_solves_a_paper_problem(integrator):
    r = ilqr.solve(ilqr.problems.torque_arm_reach(integrator=integrator))
    assert r.success, r.message
    np.testing.assert_allclose(r.x[-1, :2], [1.0, 1.5], atol=1e-2)


def test_integrator_names_accept_underscores_and_capitals():
    ref = ilqr.solve(ilqr.problems.torque_arm_reach(integrator="semi-implicit-euler"))
    for name in ("semi_implicit_euler", "Semi-Implicit-Euler"):
        r = ilqr.solve(ilqr.problems.torque_arm_reach(integrator=name))
        assert r.cost == ref.cost


@pytest.mark.parametrize("name", ["heun", "rk45"])
def test_an_unknown_integrator_is_rejected_naming_it_and_listing_the_integrators(name):
    with pytest.raises(ValueError) as info:
        ilqr.solve(ilqr.problems.torque_arm_reach(integrator=name))
    msg = str(info.value)
    assert "integrator" in msg and f'"{name}"' in msg, msg
    for integrator in _ilqr.INTEGRATORS:
        assert f'"{integrator}"' in msg, (integrator, msg)
