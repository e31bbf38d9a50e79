"""Noise models for :func:`ilqr.simulate` and the stochastic method (iLQG).

A noise model has ``p`` channels, each driven by its own standard normal
``xi_i`` drawn afresh at every step, acting on the control and on the next
state::

    u'     = u + sum_i g_i(x, u, k) xi_i            control (motor) noise
    x_next = f(x, u', k) + sum_i h_i(x, u, k) xi_i  state noise

- :func:`additive` ``(cov, control_dim)``: state noise of per-step covariance
  ``cov`` (n, n), or of per-state variances ``cov`` (n,);
- :func:`signal_dependent` ``(sigma, state_dim)``: control noise
  ``u'_j = u_j (1 + sigma_j xi_j)`` (Harris & Wolpert 1998);
- :class:`Noise` ``(directions, state_dim, control_dim, channels,
  directions_du=None)``: any other model, from a Python callable
  ``directions(x, u, k) -> (state (p, n), control (p, m))`` (either part None
  for zeros) and optionally its control derivatives
  ``directions_du(x, u, k) -> (state_du (p, n, m), control_du (p, m, m))``.

Give one to a problem as ``ilqr.Problem(..., noise=...)``. The classes are
frozen and pickle (a :class:`Noise` if its callables do). Invalid arguments
raise ValueError or TypeError naming the argument.

>>> import ilqr
>>> w = ilqr.noise.additive([1e-4, 1e-2], control_dim=1)
>>> (w.state_dim, w.control_dim, w.channels)
(2, 1, 2)
"""

from __future__ import annotations

from typing import Any

from ._ilqr import AdditiveNoise, Noise, SignalDependentNoise

__all__ = [
    "SAMPLE_SEED",
    "AdditiveNoise",
    "Noise",
    "SignalDependentNoise",
    "additive",
    "signal_dependent",
]

#: The seed of ``method="ilqg"``'s sampled objective (``noise_samples=S``): its
#: trials are those of ``ilqr.simulate(..., trials=S, seed=SAMPLE_SEED)``
#: (the core's ``NOISE_SAMPLE_SEED``); simulate with another seed to check a
#: policy on draws it was not optimised on.
SAMPLE_SEED = 0x1_1C06


def additive(cov: Any, control_dim: int) -> AdditiveNoise:
    """State noise ``w ~ N(0, cov)`` added to the next state at every step.

    ``cov`` is the per-step covariance (n, n), symmetric positive
    semi-definite, or a 1-D array (n,) of per-state variances (>= 0);
    ``control_dim`` is the system's number of controls m.

    >>> import ilqr
    >>> ilqr.noise.additive([[1e-4, 0.0], [0.0, 1e-2]], 1).state_dim
    2
    """
    return AdditiveNoise(cov, control_dim)


def signal_dependent(sigma: Any, state_dim: int) -> SignalDependentNoise:
    """Control noise ``u'_j = u_j (1 + sigma_j xi_j)`` at every step.

    ``sigma`` (m,) holds the relative standard deviations (>= 0), one per
    control; ``state_dim`` is the system's number of states n.

    >>> import ilqr
    >>> ilqr.noise.signal_dependent([0.2, 0.2], state_dim=4).channels
    2
    """
    return SignalDependentNoise(sigma, state_dim)
