"""The pictures drawn first: a solution's trajectory, a solve's convergence, a
batch's final costs and a simulation's spread, with matplotlib.

- :func:`trajectory`: states and controls (as steps) against time, the control
  bounds dashed;
- :func:`convergence`: cost, gradient norm, step and regularisation against
  the iteration, of one result or several overlaid;
- :func:`batch_costs`: the sorted final costs of :func:`ilqr.solve_many`, the
  best and those near it marked;
- :func:`simulation`: the spread of :func:`ilqr.simulate`'s trials over time.

Each returns the matplotlib ``Figure`` (new, or the one of the axes given) and
never calls ``plt.show()``; the backend is matplotlib's choice. matplotlib is
imported at the first call, not with :mod:`ilqr` (``pip install "ilqr[plot]"``).

>>> import ilqr, ilqr.plot
>>> p = ilqr.problems.muscle_arm_reach()
>>> fig = ilqr.plot.trajectory(ilqr.solve(p), p, states=[0, 1])
>>> fig.savefig("reach.png")
"""

from __future__ import annotations

import operator
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Union

import numpy as np

from ._problem import Problem
from ._result import MultiStartResult
from ._simulate import Simulation

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["batch_costs", "convergence", "simulation", "trajectory"]

#: State or control indices: one index or a sequence of them.
Indices = Union[int, Sequence[int], None]


def _require_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError as e:
        raise ImportError('ilqr.plot needs matplotlib (>= 3.7): pip install "ilqr[plot]"') from e


def _axes(
    axes: Any, count: int, figsize: tuple[float, float], name: str = "axes", **grid: Any
) -> list[Axes]:
    """``count`` axes: those given as the argument ``name`` (one Axes or a
    sequence of ``count``), or a new figure's, ``grid`` (``nrows``, ``ncols``,
    ``sharex``) passed to ``plt.subplots``."""
    from matplotlib.axes import Axes

    if axes is None:
        import matplotlib.pyplot as plt

        _, grid_axes = plt.subplots(squeeze=False, figsize=figsize, layout="constrained", **grid)
        return list(grid_axes.flat)
    given = [axes] if isinstance(axes, Axes) else axes
    if not isinstance(given, Sequence) or not all(isinstance(a, Axes) for a in given):
        raise TypeError(
            f"{name}: expected {count} matplotlib Axes (a sequence such as fig.axes), "
            f"got {type(axes).__name__}"
        )
    if len(given) != count:
        raise ValueError(f"{name}: expected {count} matplotlib Axes, got {len(given)}")
    return list(given)


def _figure(ax: Axes) -> Figure:
    return ax.figure.figure  # the root figure, also of an Axes in a SubFigure


def _indices(selection: Indices, size: int, name: str) -> list[int]:
    if selection is None:
        return list(range(size))
    items = [selection] if isinstance(selection, (int, np.integer)) else selection
    if isinstance(items, (str, bytes)) or not isinstance(items, Iterable):
        raise TypeError(f"{name}: expected an index or a sequence of indices, got {selection!r}")
    out = []
    for i in items:
        if isinstance(i, (bool, np.bool_)):
            raise TypeError(f"{name}: expected integer indices, got {i!r}")
        try:
            j = operator.index(i)
        except TypeError:
            raise TypeError(f"{name}: expected integer indices, got {i!r}") from None
        if not 0 <= j < size:
            raise ValueError(f"{name}: index {j} out of range for {size}")
        out.append(j)
    return out


def _labels(labels: Sequence[str] | None, size: int, name: str, symbol: str) -> list[str]:
    if labels is None:
        return [f"{symbol}[{j}]" for j in range(size)]
    if isinstance(labels, str) or len(labels) != size:
        raise ValueError(f"{name}: expected {size} labels (one each), got {labels!r}")
    return [str(s) for s in labels]


def _problem(problem: Any) -> Problem | None:
    if problem is not None and not isinstance(problem, Problem):
        raise TypeError(f"problem: expected ilqr.Problem or None, got {type(problem).__name__}")
    return problem


def _time(steps: int, dt: float | None, problem: Problem | None) -> tuple[np.ndarray, str]:
    """The ``steps + 1`` knot times, in seconds with a time step (``dt``, else
    the problem's), else the knot indices; and the axis label."""
    if dt is None and problem is not None:
        dt = problem.dt
    if dt is None:
        return np.arange(steps + 1, dtype=float), "knot"
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.number)):
        raise TypeError(f"dt: expected a number, got {type(dt).__name__}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt: expected a finite number > 0, got {dt!r}")
    return np.arange(steps + 1) * float(dt), "time (s)"


def _side(value: Any, m: int, fill: float, name: str) -> np.ndarray:
    if value is None:
        return np.full(m, fill)
    side = np.array(
        [fill if v is None else v for v in np.atleast_1d(np.asarray(value, dtype=object))],
        dtype=float,
    )
    if side.size == 1:
        side = np.full(m, side[0])
    if side.shape != (m,):
        raise ValueError(f"{name}: expected a scalar or {m} values, got shape {side.shape}")
    return side


def _bounds(bounds: Any, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper control bounds (m,) (+-inf for an open side) of any form
    ``ilqr.Problem`` takes: ``(lower, upper)``, a ``(min, max)`` pair per
    control (m != 2), or an object with ``lb`` and ``ub``."""
    if bounds is None:
        return np.full(m, -np.inf), np.full(m, np.inf)
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
        lower, upper = bounds.lb, bounds.ub
    else:
        try:
            pairs = list(bounds)
        except TypeError:
            raise TypeError(
                f"bounds: expected (lower, upper), got {type(bounds).__name__}"
            ) from None
        if len(pairs) == 2:
            lower, upper = pairs
        elif len(pairs) == m:
            lower, upper = zip(*pairs)
        else:
            raise ValueError(f"bounds: expected (lower, upper) or {m} pairs, got {len(pairs)}")
    return _side(lower, m, -np.inf, "bounds"), _side(upper, m, np.inf, "bounds")


def _draw_bounds(ax: Axes, bounds: tuple[np.ndarray, np.ndarray], controls: list[int]) -> None:
    """Dashed lines at the finite bounds of ``controls``: one line a value, in
    the control's colour, grey when several controls share it (a value already
    drawn on ``ax`` by an earlier call is not drawn again)."""
    drawn = {
        float(np.asarray(line.get_ydata(), dtype=float)[0])
        for line in ax.get_lines()
        if line.get_gid() == "bounds"
    }
    at: dict[float, list[int]] = {}
    for side in bounds:
        for c, j in enumerate(controls):
            if np.isfinite(side[j]) and float(side[j]) not in drawn:
                at.setdefault(float(side[j]), []).append(c)
    for value, owners in sorted(at.items()):
        color = f"C{owners[0] % 10}" if len(owners) == 1 else "0.4"
        label = None if drawn else "bounds"
        ax.axhline(value, ls="--", lw=1.0, color=color, label=label, gid="bounds")
        drawn.add(value)


def _scale(ax: Axes) -> None:
    """The y axis of the lines on ``ax``: log for positive data; symlog, linear
    near zero, for data with zeros or negatives (from just below 0 if none is
    negative); linear if all are zero (so that nothing warns)."""
    lines = [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
    v = np.concatenate(lines) if lines else np.zeros(0)
    v = v[np.isfinite(v)]
    nonzero = np.abs(v[v != 0])
    if nonzero.size == 0:
        return
    if (v > 0).all():
        ax.set_yscale("log")
        return
    linthresh = max(float(nonzero.min()), 1e-12 * float(nonzero.max()))
    ax.set_yscale("symlog", linthresh=linthresh)
    if (v >= 0).all():
        ax.set_ylim(-0.2 * linthresh, 2.0 * float(v.max()))


def _legend(ax: Axes) -> None:
    """The legend of ``ax`` outside it on the right, 8 entries a column."""
    entries = len(ax.get_legend_handles_labels()[1])
    ax.legend(
        loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="small", ncols=1 + (entries - 1) // 8
    )


def _finite(a: Any) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    return np.where(np.isfinite(a), a, np.nan)


def _held(u: np.ndarray, axis: int = 0) -> np.ndarray:
    """Controls of N steps (along ``axis``) at the N + 1 knot times, the last
    repeated: drawn ``steps-post``, each is held over its step."""
    return np.concatenate([u, np.take(u, [-1], axis=axis)], axis=axis)


def trajectory(
    result: Mapping[str, Any],
    problem: Problem | None = None,
    *,
    dt: float | None = None,
    bounds: Any = None,
    states: Indices = None,
    controls: Indices = None,
    state_labels: Sequence[str] | None = None,
    control_labels: Sequence[str] | None = None,
    label: str | None = None,
    axes: Any = None,
    **line_kw: Any,
) -> Figure:
    """States and controls against time.

    Parameters
    ----------
    result
        An :class:`ilqr.OptimizeResult` (or any mapping with its ``x`` (N + 1, n)
        and ``u`` (N, m)).
    problem
        The :class:`ilqr.Problem` solved, or None: its ``dt`` gives the time
        axis and its control ``bounds`` are drawn.
    dt
        The time step (s), instead of the problem's; with neither, the time axis
        counts knots.
    bounds
        Control bounds to draw instead of the problem's, in any form
        ``ilqr.Problem`` takes (e.g. ``(lower, upper)``).
    states, controls
        Indices of the states and controls drawn (default all); an empty
        sequence leaves out that panel.
    state_labels, control_labels
        Names of all n states / m controls for the legends (default ``x[j]``,
        ``u[j]``).
    label
        A prefix of the legend entries, e.g. the method when several
        trajectories share the axes.
    axes
        The axes to draw into, one per panel (states, then controls), e.g.
        ``fig.axes`` of an earlier call; None: a new figure.
    **line_kw
        Passed to every state and control line (``lw``, ``ls``, ``alpha``;
        ``color`` for all of them).

    Returns
    -------
    matplotlib.figure.Figure
        States above (lines), controls below (held over each step, bounds
        dashed), sharing the time axis.

    Raises
    ------
    TypeError, ValueError
        Naming the argument that is wrong (``result`` without ``x`` and
        ``u``, ``states`` out of range, ``axes`` of the wrong count, ...).

    Examples
    --------
    >>> import ilqr, ilqr.plot
    >>> p = ilqr.problems.muscle_arm_reach()
    >>> fig = ilqr.plot.trajectory(ilqr.solve(p), p, states=[0, 1])
    >>> fig = ilqr.plot.trajectory(ilqr.solve(p, method="ddp"), p, states=[0, 1],
    ...                            label="ddp", ls=":", axes=fig.axes)
    >>> len(fig.axes)
    2
    """
    _require_matplotlib()
    try:
        x = np.asarray(result["x"], dtype=float)
        u = np.asarray(result["u"], dtype=float)
    except (KeyError, TypeError, IndexError) as e:
        raise TypeError(
            "result: expected an OptimizeResult (a mapping with x and u), "
            f"got {type(result).__name__}"
        ) from e
    if x.ndim != 2 or u.ndim != 2 or len(u) < 1 or len(x) != len(u) + 1:
        raise ValueError(
            f"result: expected x (N + 1, n) and u (N, m), got shapes {x.shape} and {u.shape}"
        )
    problem = _problem(problem)
    (steps, m), n = u.shape, x.shape[1]
    if problem is not None and problem.control_dim != m:
        raise ValueError(f"problem: has {problem.control_dim} controls, the result {m}")
    t, xlabel = _time(steps, dt, problem)
    xs = _indices(states, n, "states")
    us = _indices(controls, m, "controls")
    xnames = _labels(state_labels, n, "state_labels", "x")
    unames = _labels(control_labels, m, "control_labels", "u")
    lo_hi = _bounds(problem.bounds if bounds is None and problem is not None else bounds, m)
    panels = [p for p in (("states", xs), ("controls", us)) if p[1]]
    if not panels:
        raise ValueError("states, controls: nothing to draw (both empty)")
    ax_list = _axes(
        axes, len(panels), (7.2, 2.6 * len(panels) + 0.4), nrows=len(panels), sharex=True
    )
    prefix = f"{label}: " if label else ""
    for ax, (kind, chosen) in zip(ax_list, panels):
        for c, j in enumerate(chosen):
            kw = {"color": f"C{c % 10}", **line_kw}
            if kind == "states":
                ax.plot(t, x[:, j], label=prefix + xnames[j], **kw)
            else:
                ax.plot(t, _held(u[:, j]), drawstyle="steps-post", label=prefix + unames[j], **kw)
        if kind == "controls":
            _draw_bounds(ax, lo_hi, chosen)
        ax.set_ylabel(kind)
        _legend(ax)
    ax_list[-1].set_xlabel(xlabel)
    ax_list[-1].set_xlim(t[0], t[-1])
    return _figure(ax_list[0])


def _results(results: Any) -> list[Mapping[str, Any]]:
    if isinstance(results, Mapping):
        results = [results]
    elif isinstance(results, (str, bytes)) or not isinstance(results, Iterable):
        raise TypeError(
            f"results: expected an OptimizeResult or a list of them, got {type(results).__name__}"
        )
    out = list(results)
    if not out:
        raise ValueError("results: empty, nothing to draw")
    for i, r in enumerate(out):
        if not isinstance(r, Mapping) or not isinstance(r.get("trace"), Mapping):
            raise TypeError(
                f"results[{i}]: expected an OptimizeResult (with a trace), got {type(r).__name__}"
            )
        missing = [key for key in _TRACE if key not in r["trace"]]
        if missing:
            raise ValueError(f"results[{i}]: its trace has no {', '.join(missing)}")
    return out


#: What :func:`convergence` reads of a trace.
_TRACE = ("iteration", "cost", "gradient_norm", "step", "regularization", "accepted")


def _cost(result: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Iterations and costs of a result: its ``cost_history`` from iteration 0
    if it has one of the trace's length + 1, else the trace's costs."""
    it = np.asarray(result["trace"]["iteration"], dtype=float)
    history = result.get("cost_history")
    if history is not None and len(history) == len(it) + 1:
        return np.concatenate([[0.0], it]), _finite(history)
    return it, _finite(result["trace"]["cost"])


def convergence(
    results: Mapping[str, Any] | Iterable[Mapping[str, Any]],
    *,
    labels: Sequence[str] | None = None,
    excess: bool = False,
    axes: Any = None,
) -> Figure:
    """The convergence trace: cost, gradient norm, step and regularisation μ
    against the iteration.

    Parameters
    ----------
    results
        An :class:`ilqr.OptimizeResult`, or several to overlay (a list, e.g. of
        several methods, or a :class:`ilqr.MultiStartResult`). Each is read
        from its ``trace`` (the per-iteration records) and ``cost_history``
        (the cost at iteration 0 too).
    labels
        One legend label per result; default the method (numbered when a
        method repeats). The legend shows for more than one result.
    excess
        Draw the cost less the lowest cost of all results (how the gap
        closes) instead of the cost itself.
    axes
        Four axes to draw into (cost, gradient norm, step, μ), e.g. ``fig.axes``
        of an earlier call; None: a new 2 x 2 figure.

    Returns
    -------
    matplotlib.figure.Figure
        Each panel is on a log scale when its data are positive, symlog
        (linear near 0) when they include zeros or negative costs, linear when
        all are zero (μ of a solve never regularised). Rejected iterations are
        crosses on the step panel.

    Raises
    ------
    TypeError, ValueError
        Naming the argument that is wrong (a result without a trace, labels of
        the wrong count, ...).

    Examples
    --------
    >>> import ilqr, ilqr.plot
    >>> p = ilqr.problems.muscle_arm_reach()
    >>> runs = [ilqr.solve(p, method=m, max_iter=100) for m in ("ilqr", "ddp", "cgd")]
    >>> fig = ilqr.plot.convergence(runs)
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['cost', 'gradient norm', 'step α', 'regularisation μ']
    """
    _require_matplotlib()
    rs = _results(results)
    if labels is None:
        methods = [str(r.get("method", "result")) for r in rs]
        names = [f"{mth} #{i}" if methods.count(mth) > 1 else mth for i, mth in enumerate(methods)]
    else:
        if isinstance(labels, str) or len(labels) != len(rs):
            raise ValueError(f"labels: expected {len(rs)} labels (one a result), got {labels!r}")
        names = [str(s) for s in labels]
    lowest = 0.0
    if excess:
        costs = np.concatenate([_cost(r)[1] for r in rs])
        costs = costs[np.isfinite(costs)]
        lowest = float(costs.min()) if costs.size else 0.0
    ax_list = _axes(axes, 4, (8.0, 5.6), nrows=2, ncols=2, sharex=True)
    for i, r in enumerate(rs):
        trace, color = r["trace"], f"C{i % 10}"
        it = np.asarray(trace["iteration"], dtype=float)
        cost_it, cost = _cost(r)
        ys = [_finite(trace[key]) for key in ("gradient_norm", "step", "regularization")]
        ax_list[0].plot(cost_it, cost - lowest, ".-", color=color, ms=3, lw=1.2, label=names[i])
        for ax, y in zip(ax_list[1:], ys):
            ax.plot(it, y, ".-", color=color, ms=3, lw=1.2, label=names[i])
        rejected = ~np.asarray(trace["accepted"], dtype=bool)
        if rejected.any():
            ax_list[2].plot(it[rejected], ys[1][rejected], "x", color=color, ms=5)
    ylabels = ("cost", "gradient norm", "step α", "regularisation μ")
    if excess:
        ylabels = (f"cost − lowest ({lowest:.6g})",) + ylabels[1:]
    for ax, ylabel in zip(ax_list, ylabels):
        _scale(ax)
        ax.set_ylabel(ylabel)
    from matplotlib.ticker import MaxNLocator

    for ax in ax_list:
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    for ax in ax_list[2:]:
        ax.set_xlabel("iteration")
    if len(rs) > 1:
        ax_list[0].legend(fontsize="small", ncols=1 + (len(rs) - 1) // 8)
    return _figure(ax_list[0])


def batch_costs(
    batch: MultiStartResult,
    *,
    rtol: float = 1e-3,
    excess: bool = False,
    ax: Axes | None = None,
) -> Figure:
    """A batch's final costs, sorted: the best and those within ``rtol`` of it
    marked (the steps of the curve are the local minima).

    Parameters
    ----------
    batch
        An :class:`ilqr.MultiStartResult` (of :func:`ilqr.solve_many`).
    rtol
        "Near the best", as :meth:`ilqr.MultiStartResult.within` counts it:
        ``cost - best <= rtol * |best|``; dotted line at that limit.
    excess
        Draw ``cost - best`` on a symlog scale (linear below ``rtol * |best| /
        100``) instead of the costs on a linear one.
    ax
        The axes to draw into; None: a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        The costs against their rank (1 = best): dark within ``rtol``, light
        the rest, the best a star. Non-finite costs (failed solves) are left
        out and counted in the title.

    Raises
    ------
    TypeError, ValueError
        ``batch`` not a MultiStartResult or without a finite cost, ``rtol``
        negative or not finite, ``ax`` not an Axes.

    Examples
    --------
    >>> import ilqr, ilqr.plot
    >>> p = ilqr.problems.muscle_arm_reach()
    >>> batch = ilqr.solve_many(p, ilqr.random_initial_controls(p, 16, seed=0))
    >>> fig = ilqr.plot.batch_costs(batch, rtol=1e-3, excess=True)
    """
    _require_matplotlib()
    if not isinstance(batch, MultiStartResult):
        raise TypeError(
            f"batch: expected an ilqr.MultiStartResult (of solve_many), got {type(batch).__name__}"
        )
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float, np.number)):
        raise TypeError(f"rtol: expected a number, got {type(rtol).__name__}")
    if not (np.isfinite(rtol) and rtol >= 0):
        raise ValueError(f"rtol: expected a finite number >= 0, got {rtol!r}")
    if batch.best_index is None:
        raise ValueError("batch: no finite final cost to draw")
    (axis,) = _axes(ax, 1, (5.6, 3.8), "ax")
    costs = batch.sorted_costs[np.isfinite(batch.sorted_costs)]
    best = batch.best_cost
    limit = float(rtol) * abs(best)
    near = costs - best <= limit
    y = costs - best if excess else costs
    rank = np.arange(1, len(costs) + 1)
    axis.plot(rank[near], y[near], "o", color="k", ms=3.5, label=f"within {rtol:g} ({near.sum()})")
    axis.plot(rank[~near], y[~near], "o", color="0.65", ms=3.5, label=f"the rest ({(~near).sum()})")
    axis.plot(
        rank[:1],
        y[:1],
        "*",
        ms=12,
        color="gold",
        mec="k",
        mew=0.8,
        label=f"best {best:.6g} (#{batch.best_index})",
        zorder=3,
    )
    axis.axhline(
        limit if excess else best + limit,
        color="k",
        ls=":",
        lw=1.0,
        label=f"best + {rtol:g} |best|",
    )
    if excess:
        spread = y[y > 0]
        linthresh = limit / 100 if limit > 0 else (float(spread.min()) if spread.size else 1.0)
        axis.set_yscale("symlog", linthresh=linthresh)
        axis.set_ylim(-0.5 * linthresh, 2.0 * max(float(y.max()), limit, linthresh))
        axis.set_ylabel("final cost − best")
    else:
        axis.set_ylabel("final cost")
    axis.set_xlabel("run, by final cost")
    axis.set_xlim(0, len(costs) + 1)
    failed = len(batch) - len(costs)
    title = f"{near.sum()}/{len(batch)} within {rtol:g} of the best"
    axis.set_title(title + (f"; {failed} failed (not shown)" if failed else ""))
    axis.legend(fontsize="small")
    return _figure(axis)


def simulation(
    sim: Simulation,
    problem: Problem | None = None,
    *,
    dt: float | None = None,
    bounds: Any = None,
    states: Indices = None,
    controls: Indices = None,
    band: str | tuple[float, float] = "std",
    trials: int = 5,
    state_labels: Sequence[str] | None = None,
    control_labels: Sequence[str] | None = None,
    axes: Any = None,
) -> Figure:
    """A simulation's spread: the states and controls of its trials over time,
    as a centre line and a band.

    Parameters
    ----------
    sim
        An :class:`ilqr.Simulation` (of :func:`ilqr.simulate`). Failed trials
        (infinite cost, NaN states) are left out and counted in the title.
    problem
        The simulated :class:`ilqr.Problem`, or None: its ``dt`` gives the
        time axis and its control bounds are drawn.
    dt, bounds
        The time step and the control bounds, instead of the problem's (as in
        :func:`trajectory`).
    states, controls
        Indices of the states and controls drawn (default all); an empty
        sequence leaves out that panel.
    band
        ``"std"``: the mean ± one standard deviation across trials; a pair of
        percentiles ``(lo, hi)``, e.g. ``(5, 95)``: the median and that band.
    trials
        How many individual trials (the first ones) to draw thin; 0 for none.
    state_labels, control_labels
        Names of all n states / m controls (default ``x[j]``, ``u[j]``).
    axes
        The axes to draw into, one per panel (states, then controls); None: a
        new figure.

    Returns
    -------
    matplotlib.figure.Figure
        States above, controls below (held over each step, bounds dashed).

    Raises
    ------
    TypeError, ValueError
        Naming the argument that is wrong (``sim`` not a Simulation or with
        every trial failed, ``band`` not ``"std"`` or percentiles, ...).

    Examples
    --------
    >>> import ilqr, ilqr.plot
    >>> p = ilqr.problems.torque_arm_reach()
    >>> r = ilqr.solve(p)
    >>> p.noise = ilqr.noise.additive([1e-6, 1e-6, 1e-2, 1e-2], control_dim=2)
    >>> sim = ilqr.simulate(p, r, trials=100, seed=0)
    >>> fig = ilqr.plot.simulation(sim, p, states=[0, 1], band=(5, 95))
    """
    _require_matplotlib()
    if not isinstance(sim, Simulation):
        raise TypeError(
            f"sim: expected an ilqr.Simulation (of ilqr.simulate), got {type(sim).__name__}"
        )
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)):
        raise TypeError(f"trials: expected an integer, got {type(trials).__name__}")
    if trials < 0:
        raise ValueError(f"trials: expected an integer >= 0, got {trials!r}")
    percentiles: tuple[float, float] | None = None
    if isinstance(band, str):
        if band != "std":
            raise ValueError(f'band: expected "std" or a pair of percentiles, got {band!r}')
    else:
        try:
            lo, hi = (float(b) for b in band)
        except (TypeError, ValueError):
            raise ValueError(
                f'band: expected "std" or a pair of percentiles, got {band!r}'
            ) from None
        if not 0 <= lo < hi <= 100:
            raise ValueError(f"band: expected percentiles 0 <= lo < hi <= 100, got {band!r}")
        percentiles = (lo, hi)
    problem = _problem(problem)
    ok = np.isfinite(sim.cost)
    if not ok.any():
        raise ValueError("sim: every trial failed, nothing to draw")
    x, u = np.asarray(sim.x, dtype=float)[ok], np.asarray(sim.u, dtype=float)[ok]
    steps, n, m = u.shape[1], x.shape[2], u.shape[2]
    if problem is not None and problem.control_dim != m:
        raise ValueError(f"problem: has {problem.control_dim} controls, the simulation {m}")
    t, xlabel = _time(steps, dt, problem)
    xs = _indices(states, n, "states")
    us = _indices(controls, m, "controls")
    xnames = _labels(state_labels, n, "state_labels", "x")
    unames = _labels(control_labels, m, "control_labels", "u")
    lo_hi = _bounds(problem.bounds if bounds is None and problem is not None else bounds, m)
    panels = [p for p in (("states", xs, x), ("controls", us, _held(u, axis=1))) if p[1]]
    if not panels:
        raise ValueError("states, controls: nothing to draw (both empty)")
    ax_list = _axes(
        axes, len(panels), (7.2, 2.6 * len(panels) + 0.4), nrows=len(panels), sharex=True
    )
    count = len(x)
    if percentiles is None:
        what = "mean ± std"
    else:
        what = f"median, {percentiles[0]:g}–{percentiles[1]:g} percentiles"
    for ax, (kind, chosen, data) in zip(ax_list, panels):
        names = xnames if kind == "states" else unames
        style = "default" if kind == "states" else "steps-post"
        for c, j in enumerate(chosen):
            color = f"C{c % 10}"
            d = data[:, :, j]
            if percentiles is None:
                centre = d.mean(axis=0)
                spread = d.std(axis=0, ddof=1 if count > 1 else 0)
                lower, upper = centre - spread, centre + spread
            else:
                centre = np.median(d, axis=0)
                lower, upper = np.percentile(d, percentiles, axis=0)
            for trial in d[: min(trials, count)]:
                ax.plot(t, trial, drawstyle=style, color=color, lw=0.5, alpha=0.5)
            ax.fill_between(
                t,
                lower,
                upper,
                step=None if kind == "states" else "post",
                color=color,
                alpha=0.25,
                lw=0,
            )
            ax.plot(t, centre, drawstyle=style, color=color, lw=1.6, label=names[j])
        if kind == "controls":
            _draw_bounds(ax, lo_hi, chosen)
        ax.set_ylabel(kind)
        _legend(ax)
    failed = len(sim.cost) - count
    title = f"{what} of {count} trials" + (f" ({failed} failed, not shown)" if failed else "")
    ax_list[0].set_title(title)
    ax_list[-1].set_xlabel(xlabel)
    ax_list[-1].set_xlim(t[0], t[-1])
    return _figure(ax_list[0])
