"""The result of a solve, in the spirit of ``scipy.optimize.OptimizeResult``."""

from __future__ import annotations

from typing import Any

import numpy as np


class OptimizeResult(dict[str, Any]):
    """A dict with attribute access.

    Keys: ``x`` (N + 1, n) states, ``u`` (N, m) controls, ``K`` (N, m, n)
    feedback gains and ``k`` (N, m) feedforward terms (the local feedback law is
    ``u[t] + K[t] (x - x[t])``), ``cost``, ``expected_cost`` (``method="ilqg"``: the
    expected cost of the linearised noisy closed loop under ``K``, the unregularised
    gains, or with ``noise_samples`` the mean cost of that many fresh simulated
    trials; None for the deterministic methods), ``expected_cost_estimate`` (how it
    was computed: ``"linearized"``, ``"sampled"`` or None) and
    ``expected_cost_std_error`` (the sampled estimate's standard error, else
    None), ``cost_history`` (the method's
    objective — the cost, or iLQG's expected cost — before the first iteration and
    after each), ``deterministic_cost_history`` (the cost of the same iterates
    without the noise's share; equal to ``cost_history`` for the deterministic
    methods),
    ``nit``, ``success``, ``status`` (a name of ``ilqr._ilqr.STATUSES``, such as
    ``"converged_cost"``), ``message``,
    ``method``, ``gradient_norm``, ``time`` (seconds), ``nfev``/``njev``/``nhev``
    (dynamics, Jacobian and second-derivative evaluations), ``evaluations`` (all
    counts) and ``trace``
    (a dict of per-iteration arrays with the keys of the ``callback`` records:
    ``iteration`` (int64), ``cost``, ``expected_reduction``,
    ``actual_reduction``, ``regularization``, ``step``, ``accepted`` (bool),
    ``gradient_norm``, ``time_derivatives``, ``time_backward``,
    ``time_forward``).
    """

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError as e:
            raise AttributeError(name) from e

    __setattr__ = dict.__setitem__
    __delattr__ = dict.__delitem__

    def __dir__(self) -> list[str]:
        return list(self.keys())

    def __repr__(self) -> str:
        if not self:
            return "OptimizeResult()"
        width = max(map(len, self.keys())) + 1
        lines = []
        for key, value in self.items():
            if isinstance(value, np.ndarray):
                text = f"array(shape={value.shape}, dtype={value.dtype})"
            elif isinstance(value, dict):
                text = "{" + ", ".join(value.keys()) + "}" if key == "trace" else repr(value)
            else:
                text = repr(value)
            lines.append(f"{key.rjust(width)}: {text}")
        return "\n".join(lines)


class MultiStartResult:
    """The results of :func:`ilqr.solve_many`, and what a multi-start study reads
    off them.

    Attributes: ``results`` (list of :class:`OptimizeResult`, in the order of
    the jobs), ``costs`` (their final costs, same order), ``sorted_costs``
    (increasing, non-finite last), ``best_index`` (lowest finite cost, the
    first of equal ones; None if there is none), ``best`` (that result),
    ``nit``, ``status``, ``success`` (arrays / list per result) and ``time``
    (wall-clock seconds of the batch). :meth:`within` and
    :meth:`fraction_within` compare with the best cost, relative.

    It is a plain container: it pickles, and results of several batches can
    be joined by ``MultiStartResult(a.results + b.results)``.
    """

    def __init__(self, results: list[OptimizeResult], time: float = 0.0) -> None:
        self.results = list(results)
        self.time = float(time)
        self.costs = np.array([r.cost for r in self.results], dtype=float)
        self.nit = np.array([r.nit for r in self.results], dtype=np.int64)
        self.status = [str(r.status) for r in self.results]
        self.success = np.array([bool(r.success) for r in self.results], dtype=bool)
        order = np.argsort(np.where(np.isfinite(self.costs), self.costs, np.inf), kind="stable")
        self.sorted_costs = self.costs[order]
        finite = np.isfinite(self.costs)
        self.best_index: int | None = int(order[0]) if finite.any() else None

    @property
    def best(self) -> OptimizeResult | None:
        """The result of lowest final cost (None for an empty batch)."""
        return None if self.best_index is None else self.results[self.best_index]

    @property
    def best_cost(self) -> float:
        """The lowest final cost (NaN for an empty batch)."""
        return float("nan") if self.best_index is None else float(self.costs[self.best_index])

    def within(self, rtol: float = 1e-3) -> np.ndarray:
        """Whether each result's cost is within ``rtol`` of the best, relative:
        ``cost - best <= rtol * |best|``."""
        if self.best_index is None:
            return np.zeros(len(self.results), dtype=bool)
        best = self.best_cost
        with np.errstate(invalid="ignore"):
            return np.asarray(self.costs - best <= rtol * abs(best), dtype=bool)

    def fraction_within(self, rtol: float = 1e-3) -> float:
        """The fraction of results within ``rtol`` of the best (0 if empty)."""
        return float(self.within(rtol).mean()) if self.results else 0.0

    def __len__(self) -> int:
        return len(self.results)

    def __getitem__(self, i: int) -> OptimizeResult:
        return self.results[i]

    def __iter__(self) -> Any:
        return iter(self.results)

    def __repr__(self) -> str:
        if not self.results:
            return "MultiStartResult(0 results)"
        ok = int(self.success.sum())
        return (
            f"MultiStartResult({len(self.results)} results, {ok} converged, "
            f"best cost {self.best_cost:.9g} (#{self.best_index}), "
            f"{self.fraction_within():.0%} within 1e-3 of it, "
            f"median nit {int(np.median(self.nit))}, {self.time:.3g} s)"
        )
