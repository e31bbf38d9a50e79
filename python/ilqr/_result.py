"""The result of a solve, in the spirit of ``scipy.optimize.OptimizeResult``."""

from __future__ import annotations

from typing import Any

import numpy as np


class OptimizeResult(dict[str, Any]):
    """A dict with attribute access.

    Keys: ``x`` (N + 1, n) states, ``u`` (N, m) controls, ``K`` (N, m, n)
    feedback gains and ``k`` (N, m) feedforward terms (the local feedback law is
    ``u[t] + K[t] (x - x[t])``), ``cost``, ``cost_history`` (before the first
    iteration and after each), ``nit``, ``success``, ``status`` (a name of
    ``ilqr._ilqr.STATUSES``, such as ``"converged_cost"``), ``message``,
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
