"""ilqr.plot: each picture is drawn, written as a PNG and shows what it claims
(the lines, the bounds at their values, sorted costs, a band around the mean);
bad arguments raise naming the argument; matplotlib is needed only at a call."""

from __future__ import annotations

import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

import ilqr  # noqa: E402
import ilqr.plot  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def saved(fig, tmp_path: pathlib.Path, name: str = "fig.png") -> None:
    path = tmp_path / name
    fig.savefig(path)
    data = path.read_bytes()
    assert len(data) > 1000 and data.startswith(PNG_MAGIC)


def lines_with(ax, style: str) -> list:
    return [line for line in ax.get_lines() if line.get_linestyle() == style]


@pytest.fixture(scope="module")
def arm():
    """The muscle arm (6 controls in [0, 1]) and its solution."""
    p = ilqr.problems.muscle_arm_reach()
    return p, ilqr.solve(p)


@pytest.fixture(scope="module")
def pendulum():
    """The pendulum swing-up (unbounded) over 60 steps and its solution."""
    p = ilqr.problems.pendulum_swing_up(horizon=60)
    return p, ilqr.solve(p)


@pytest.fixture(scope="module")
def noisy():
    """The torque arm under state noise and 40 closed-loop trials."""
    p = ilqr.problems.torque_arm_reach()
    r = ilqr.solve(p)
    p.noise = ilqr.noise.additive([1e-6, 1e-6, 1e-2, 1e-2], control_dim=2)
    return p, ilqr.simulate(p, r, trials=40, seed=0)


# trajectory


def test_trajectory_draws_states_and_controls_as_steps_with_the_bounds_dashed(arm, tmp_path):
    p, r = arm
    fig = ilqr.plot.trajectory(r, p)
    saved(fig, tmp_path)
    assert len(fig.axes) == 2
    ax_x, ax_u = fig.axes
    t = np.arange(p.horizon + 1) * p.dt
    assert len(ax_x.get_lines()) == 10
    for j, line in enumerate(ax_x.get_lines()):
        assert np.array_equal(line.get_xdata(), t)
        assert np.array_equal(line.get_ydata(), r.x[:, j])
    steps = lines_with(ax_u, "-")
    assert len(steps) == 6 and all(s.get_drawstyle() == "steps-post" for s in steps)
    assert np.array_equal(steps[2].get_ydata()[:-1], r.u[:, 2])
    # one dashed line at each bound value the six controls share: 0 and 1
    assert sorted(line.get_ydata()[0] for line in lines_with(ax_u, "--")) == [0.0, 1.0]
    assert ax_u.get_xlabel() == "time (s)" and ax_u.get_xlim() == (0.0, 0.5)


def test_trajectory_bounds_given_dt_given_and_a_selection(pendulum, tmp_path):
    p, r = pendulum
    fig = ilqr.plot.trajectory(r, p, bounds=([-2.0], [3.0]), states=[1], dt=0.5)
    saved(fig, tmp_path)
    ax_x, ax_u = fig.axes
    assert len(ax_x.get_lines()) == 1 and np.array_equal(ax_x.get_lines()[0].get_ydata(), r.x[:, 1])
    assert np.array_equal(ax_x.get_lines()[0].get_xdata(), 0.5 * np.arange(61))
    assert sorted(line.get_ydata()[0] for line in lines_with(ax_u, "--")) == [-2.0, 3.0]
    # the problem's bounds in scipy's forms
    for form in ([(-2.0, 3.0)], (-2.0, 3.0)):
        fig = ilqr.plot.trajectory(r, bounds=form)
        dashed = lines_with(fig.axes[1], "--")
        assert sorted(line.get_ydata()[0] for line in dashed) == [-2.0, 3.0]
    # unbounded, without a problem: no bounds, the time axis in knots
    fig = ilqr.plot.trajectory(r, controls=[])
    assert len(fig.axes) == 1 and fig.axes[0].get_xlabel() == "knot"
    assert np.array_equal(fig.axes[0].get_lines()[0].get_xdata(), np.arange(61))
    assert not lines_with(ilqr.plot.trajectory(r, p).axes[1], "--")


def test_trajectory_overlays_on_the_axes_given_drawing_the_bounds_once(arm, tmp_path):
    p, r = arm
    fig = ilqr.plot.trajectory(r, p, states=[0, 1], controls=[0])
    ddp = ilqr.solve(p, method="ddp")
    same = ilqr.plot.trajectory(ddp, p, states=[0, 1], controls=[0], axes=fig.axes, label="ddp")
    saved(same, tmp_path)
    assert same is fig and len(fig.axes) == 2
    assert len(fig.axes[0].get_lines()) == 4
    assert len(lines_with(fig.axes[1], "--")) == 2  # 0 and 1, not drawn again
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["x[0]", "x[1]", "ddp: x[0]", "ddp: x[1]"]


def test_trajectory_names_the_wrong_argument(arm):
    p, r = arm
    with pytest.raises(TypeError, match="^result:"):
        ilqr.plot.trajectory(42)
    with pytest.raises(ValueError, match="^result:"):
        ilqr.plot.trajectory({"x": r.x, "u": r.u[:-1]})
    with pytest.raises(TypeError, match="^problem:"):
        ilqr.plot.trajectory(r, "arm")
    with pytest.raises(ValueError, match="^problem:"):
        ilqr.plot.trajectory(r, ilqr.problems.torque_arm_reach())
    with pytest.raises(ValueError, match="^states:"):
        ilqr.plot.trajectory(r, states=[10])
    with pytest.raises(TypeError, match="^controls:"):
        ilqr.plot.trajectory(r, controls=[0.5])
    with pytest.raises(ValueError, match="^dt:"):
        ilqr.plot.trajectory(r, dt=-1.0)
    with pytest.raises(ValueError, match="^state_labels:"):
        ilqr.plot.trajectory(r, state_labels=["a", "b"])
    with pytest.raises(ValueError, match="^bounds:"):
        ilqr.plot.trajectory(r, bounds=([0.0] * 5, 1.0))
    with pytest.raises(ValueError, match="^axes:"):
        ilqr.plot.trajectory(r, axes=plt.subplots(1, 3)[1].tolist())
    with pytest.raises(TypeError, match="^axes:"):
        ilqr.plot.trajectory(r, axes="fig")
    with pytest.raises(ValueError, match="^states, controls:"):
        ilqr.plot.trajectory(r, states=[], controls=[])


# convergence


def test_convergence_draws_cost_gradient_step_and_mu_per_iteration(arm, tmp_path):
    p, r = arm
    fig = ilqr.plot.convergence(r)
    saved(fig, tmp_path)
    ax_cost, ax_grad, ax_step, ax_mu = fig.axes
    cost = ax_cost.get_lines()[0]
    assert np.array_equal(cost.get_xdata(), np.arange(r.nit + 1))
    assert np.array_equal(cost.get_ydata(), r.cost_history)
    assert np.array_equal(ax_grad.get_lines()[0].get_ydata(), r.trace["gradient_norm"])
    assert np.array_equal(ax_mu.get_lines()[0].get_ydata(), r.trace["regularization"])
    assert ax_cost.get_yscale() == "log" and ax_grad.get_yscale() == "log"
    # μ and the step include zeros (the first step was rejected): symlog from 0
    assert ax_step.get_yscale() == "symlog" and ax_mu.get_yscale() == "symlog"
    assert ax_mu.get_ylim()[0] < 0 < ax_mu.get_ylim()[1]
    rejected = np.flatnonzero(~r.trace["accepted"])
    crosses = [line for line in ax_step.get_lines() if line.get_marker() == "x"]
    assert len(crosses) == (1 if rejected.size else 0)
    if rejected.size:
        assert np.array_equal(crosses[0].get_xdata(), r.trace["iteration"][rejected])
    assert fig.axes[0].get_legend() is None  # one result: no legend


def test_convergence_overlays_methods_labelled_by_method(arm, tmp_path):
    p, _ = arm
    runs = [ilqr.solve(p, method=m, max_iter=60) for m in ("ilqr", "ddp", "cgd")]
    fig = ilqr.plot.convergence(runs)
    saved(fig, tmp_path)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["ilqr", "ddp", "cgd"]
    for ax in fig.axes:
        assert len([line for line in ax.get_lines() if line.get_marker() != "x"]) == 3
    batch = ilqr.solve_many(p, ilqr.random_initial_controls(p, 2, seed=0), max_iter=5)
    labels = [t.get_text() for t in ilqr.plot.convergence(batch).axes[0].get_legend().get_texts()]
    assert labels == ["ilqr #0", "ilqr #1"]


def test_convergence_of_negative_or_zero_costs_and_zero_mu_does_not_warn(pendulum, tmp_path):
    # filterwarnings = error: a log axis of non-positive data would fail here
    _, r = pendulum
    shifted = ilqr.OptimizeResult(r)
    shifted.cost_history = r.cost_history - r.cost_history[1]  # negative, zero, positive
    assert not r.trace["regularization"].any()  # μ all zero: a linear axis
    fig = ilqr.plot.convergence([r, shifted], labels=["raw", "shifted"])
    saved(fig, tmp_path)
    assert fig.axes[0].get_yscale() == "symlog" and fig.axes[3].get_yscale() == "linear"
    fig = ilqr.plot.convergence(r, excess=True)
    saved(fig, tmp_path, "excess.png")
    gap = fig.axes[0].get_lines()[0].get_ydata()
    assert gap.min() == 0.0 and np.allclose(gap, r.cost_history - r.cost_history.min())
    assert fig.axes[0].get_yscale() == "symlog"
    empty = ilqr.OptimizeResult(r, trace={k: v[:0] for k, v in r.trace.items()})
    empty.cost_history = r.cost_history[:1]
    saved(ilqr.plot.convergence(empty), tmp_path, "empty.png")


def test_convergence_names_the_wrong_argument(pendulum):
    _, r = pendulum
    with pytest.raises(ValueError, match="^results:"):
        ilqr.plot.convergence([])
    with pytest.raises(TypeError, match="^results:"):
        ilqr.plot.convergence(3.0)
    with pytest.raises(TypeError, match=r"^results\[1\]:"):
        ilqr.plot.convergence([r, {"x": r.x}])
    with pytest.raises(ValueError, match=r"^results\[0\]: its trace has no step"):
        ilqr.plot.convergence(
            ilqr.OptimizeResult(r, trace={k: v for k, v in r.trace.items() if k != "step"})
        )
    with pytest.raises(ValueError, match="^labels:"):
        ilqr.plot.convergence([r, r], labels=["one"])
    with pytest.raises(ValueError, match="^axes:"):
        ilqr.plot.convergence(r, axes=plt.subplots(1, 2)[1].tolist())


# batch_costs


@pytest.fixture(scope="module")
def batch(arm):
    p, _ = arm
    return ilqr.solve_many(p, ilqr.random_initial_controls(p, 12, seed=0))


def test_batch_costs_are_sorted_with_the_best_and_those_within_rtol_marked(batch, tmp_path):
    fig = ilqr.plot.batch_costs(batch, rtol=1e-3)
    saved(fig, tmp_path)
    (ax,) = fig.axes
    near, rest, best = ax.get_lines()[:3]
    ranks = np.concatenate([near.get_xdata(), rest.get_xdata()])
    costs = np.concatenate([near.get_ydata(), rest.get_ydata()])[np.argsort(ranks)]
    assert np.array_equal(np.sort(ranks), np.arange(1, 13))
    assert np.all(np.diff(costs) >= 0) and np.array_equal(costs, batch.sorted_costs)
    assert len(near.get_xdata()) == batch.within(1e-3).sum()
    assert 0 < len(near.get_xdata()) < 12  # this batch has more than one minimum
    assert best.get_marker() == "*" and best.get_ydata()[0] == batch.best_cost
    limit = lines_with(ax, ":")[0].get_ydata()[0]
    assert np.isclose(limit, batch.best_cost * (1 + 1e-3))
    assert near.get_ydata().max() <= limit < rest.get_ydata().min()
    assert ax.get_title().startswith(f"{batch.within(1e-3).sum()}/12 within 0.001")


def test_batch_costs_excess_and_failed_runs(batch, tmp_path):
    fig = ilqr.plot.batch_costs(batch, excess=True)
    saved(fig, tmp_path)
    (ax,) = fig.axes
    assert ax.get_yscale() == "symlog" and ax.get_lines()[2].get_ydata()[0] == 0.0
    assert ax.get_ylim()[0] < 0
    failed = ilqr.OptimizeResult(batch.results[0], cost=float("inf"), success=False)
    mixed = ilqr.MultiStartResult([failed, *batch.results[1:4]])
    fig = ilqr.plot.batch_costs(mixed, ax=plt.subplots()[1])
    saved(fig, tmp_path, "failed.png")
    assert "1 failed (not shown)" in fig.axes[0].get_title()
    shown = sum(len(line.get_xdata()) for line in fig.axes[0].get_lines()[:2])
    assert shown == 3


def test_batch_costs_names_the_wrong_argument(batch):
    with pytest.raises(TypeError, match="^batch:"):
        ilqr.plot.batch_costs(batch.costs)
    with pytest.raises(ValueError, match="^batch:"):
        ilqr.plot.batch_costs(ilqr.MultiStartResult([]))
    with pytest.raises(ValueError, match="^rtol:"):
        ilqr.plot.batch_costs(batch, rtol=-1e-3)
    with pytest.raises(TypeError, match="^rtol:"):
        ilqr.plot.batch_costs(batch, rtol="1e-3")
    with pytest.raises(TypeError, match="^ax:"):
        ilqr.plot.batch_costs(batch, ax=plt.figure())


# simulation


def band_limits(band, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and highest y of a fill_between polygon at each time."""
    v = np.concatenate([path.vertices for path in band.get_paths()])
    lower = np.array([v[np.isclose(v[:, 0], ti), 1].min() for ti in t])
    upper = np.array([v[np.isclose(v[:, 0], ti), 1].max() for ti in t])
    return lower, upper


def test_simulation_draws_the_mean_in_a_band_of_one_std(noisy, tmp_path):
    p, sim = noisy
    fig = ilqr.plot.simulation(sim, p, trials=3)
    saved(fig, tmp_path)
    ax_x, ax_u = fig.axes
    t = np.arange(p.horizon + 1) * p.dt
    assert len(ax_x.collections) == 4 and len(ax_u.collections) == 2
    centres = [line for line in ax_x.get_lines() if line.get_linewidth() > 1]
    thin = [line for line in ax_x.get_lines() if line.get_linewidth() < 1]
    assert len(centres) == 4 and len(thin) == 4 * 3
    for j, (centre, band) in enumerate(zip(centres, ax_x.collections)):
        mean = sim.x[:, :, j].mean(axis=0)
        std = sim.x[:, :, j].std(axis=0, ddof=1)
        assert np.allclose(centre.get_ydata(), mean)
        lower, upper = band_limits(band, t)
        assert np.all(lower <= mean + 1e-12) and np.all(mean <= upper + 1e-12)
        assert np.allclose(lower, mean - std) and np.allclose(upper, mean + std)
    assert ax_x.get_title() == "mean ± std of 40 trials"


def test_simulation_percentile_band_around_the_median_and_bounds(noisy, tmp_path):
    p, sim = noisy
    fig = ilqr.plot.simulation(
        sim, p, states=[0], controls=[1], band=(10, 90), trials=0, bounds=(-1.0, 2.0)
    )
    saved(fig, tmp_path)
    ax_x, ax_u = fig.axes
    median = np.median(sim.x[:, :, 0], axis=0)
    assert np.allclose(ax_x.get_lines()[0].get_ydata(), median)
    lower, upper = band_limits(ax_x.collections[0], np.arange(p.horizon + 1) * p.dt)
    assert np.all(lower <= median) and np.all(median <= upper)
    assert np.allclose(upper, np.percentile(sim.x[:, :, 0], 90, axis=0))
    assert ax_u.get_lines()[0].get_drawstyle() == "steps-post"
    assert sorted(line.get_ydata()[0] for line in lines_with(ax_u, "--")) == [-1.0, 2.0]


def test_simulation_leaves_out_failed_trials_without_warning(noisy, tmp_path):
    p, sim = noisy
    x, u = sim.x[:3].copy(), sim.u[:3].copy()
    x[1, 20:], u[1, 20:] = np.nan, np.nan
    cost = np.array([sim.cost[0], np.inf, sim.cost[2]])
    broken = ilqr.Simulation(x, u, cost, np.inf, np.nan, *(sim.nominal_x, sim.nominal_u, 1.0))
    fig = ilqr.plot.simulation(broken, p)
    saved(fig, tmp_path)
    assert fig.axes[0].get_title() == "mean ± std of 2 trials (1 failed, not shown)"
    centre = [line for line in fig.axes[0].get_lines() if line.get_linewidth() > 1][0]
    assert np.allclose(centre.get_ydata(), x[[0, 2], :, 0].mean(axis=0))
    everything = ilqr.Simulation(x, u, np.full(3, np.inf), np.inf, np.nan, x[0], u[0], 1.0)
    with pytest.raises(ValueError, match="^sim: every trial failed"):
        ilqr.plot.simulation(everything)


def test_simulation_names_the_wrong_argument(noisy, arm):
    p, sim = noisy
    with pytest.raises(TypeError, match="^sim:"):
        ilqr.plot.simulation(arm[1])
    with pytest.raises(ValueError, match="^band:"):
        ilqr.plot.simulation(sim, band="iqr")
    with pytest.raises(ValueError, match="^band:"):
        ilqr.plot.simulation(sim, band=(90, 10))
    with pytest.raises(ValueError, match="^trials:"):
        ilqr.plot.simulation(sim, trials=-1)
    with pytest.raises(TypeError, match="^trials:"):
        ilqr.plot.simulation(sim, trials=2.5)
    with pytest.raises(ValueError, match="^problem:"):
        ilqr.plot.simulation(sim, arm[0])
    with pytest.raises(ValueError, match="^controls:"):
        ilqr.plot.simulation(sim, controls=[2])


# matplotlib: loaded at a call, never shown


def test_importing_ilqr_plot_does_not_import_matplotlib():
    code = "import sys, ilqr, ilqr.plot; assert 'matplotlib' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_without_matplotlib_a_call_says_how_to_install_it(monkeypatch, pendulum):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    for draw in (ilqr.plot.trajectory, ilqr.plot.convergence):
        with pytest.raises(ImportError, match=re.escape('pip install "ilqr[plot]"')):
            draw(pendulum[1])


def test_no_function_calls_show(monkeypatch, pendulum, batch, noisy):
    def show(*args, **kwargs):
        raise AssertionError("plt.show() called")

    monkeypatch.setattr(plt, "show", show)
    ilqr.plot.trajectory(pendulum[1], pendulum[0])
    ilqr.plot.convergence(pendulum[1])
    ilqr.plot.batch_costs(batch)
    ilqr.plot.simulation(noisy[1], noisy[0])


def test_readme_plots_example_runs(tmp_path, monkeypatch):
    readme = pathlib.Path(__file__).resolve().parents[2] / "README.md"
    blocks = re.findall(r"```python\n(.*?)```", readme.read_text(), flags=re.S)
    example = [b for b in blocks if "ilqr.plot." in b]
    assert len(example) == 1, "README has no ilqr.plot example"
    monkeypatch.chdir(tmp_path)
    exec(compile(example[0], "README.md", "exec"), {})  # noqa: S102
    for name in ("reach.png", "convergence.png", "minima.png", "spread.png"):
        assert (tmp_path / name).read_bytes().startswith(PNG_MAGIC), name
