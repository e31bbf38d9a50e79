"""The paper's systems (Rust crate ``biomech-models``), with exact Jacobians,
and musculoskeletal models from data files.

Each takes its parameters as keyword arguments; those not given keep the
``docs/models.md`` defaults, listed by ``Model().params``:

- ``Pendulum(mass=1, length=1, gravity=9.8, friction=0.01)``: eq. (33-34),
  state (theta, theta_dot) with theta from upright, control a torque.
- ``TorqueArm(mass=(1.4, 1.0), length=(0.30, 0.33), com=(0.11, 0.16),
  inertia=(0.025, 0.045), friction=[[0.05, 0.025], [0.025, 0.05]])``: eq. (20-27),
  state (th1, th2, th1_dot, th2_dot), control the two joint torques.
- ``MuscleArm(...)``: eq. (30-31), the arm driven by 6 muscle groups (EF, EE,
  SF, SE, BF, BE), state (th, th_dot, a1..a6), control the neural inputs.
  Keywords: the ``TorqueArm`` ones plus ``moment_arms`` (6, 2, 3) of
  ``(a, b, c)`` in ``a + b cos(c th)``, ``pcsa``, ``specific_tension``,
  ``length_at_min``, ``length_at_max``, ``joint_min``, ``joint_max`` (the
  length mapping, an assumption of docs/models.md), ``t_act``, ``t_deact``
  and the tension-curve constants ``af, nf0, nf1, fl_beta, fl_omega, fl_rho,
  vmax, cv0, cv1, bv, av0, av1, av2, fp_scale, fp_offset, fp_slope``.
- :func:`from_file` and :func:`from_dict`: a planar chain of 1-3 segments,
  torque-driven or driven by any set of Hill-type muscles, from a model file
  (JSON; the schema is in the Rust docs of ``biomech_models::model_file``, and
  ``models/`` ships the paper's arm, a 1-joint elbow and a 3-segment arm).
  State (th (k), th_dot (k), a (muscles)), control the joint torques or the
  neural inputs; exact Jacobians, evaluated in Rust as the built-in models.

The keywords, ``params`` and the repr all read one table per parameter struct
of ``biomech-models`` (``PendulumParams::FIELDS``, ``ArmParams::FIELDS``,
``MuscleParams::FIELDS``, ``TensionParams::FIELDS``).

They are continuous-time: a problem's ``dt`` and ``integrator`` discretise
them. Solves with them run entirely in Rust without the GIL.

Each can be evaluated at one point, for a phase portrait or a check:
``model.derivative(x, u)`` is ``x_dot = f(x, u)`` (n,) as the solver
integrates it, ``model.jacobians(x, u)`` its exact Jacobians
``(df/dx (n, n), df/du (n, m))``, and for the arms and the file models
``model.hand_position(q)`` the hand's (x, y) at the joint angles ``q``
(shoulder at the origin)::

    >>> import ilqr
    >>> arm = ilqr.models.TorqueArm()
    >>> arm.hand_position([0.0, 0.0]).tolist()  # the links' lengths, outstretched
    [0.63, 0.0]
    >>> A, B = arm.jacobians([0.5, 1.0, 0.0, 0.0], [0.0, 0.0])
    >>> A.shape, B.shape
    ((4, 4), (4, 2))
"""

from __future__ import annotations

import json
import os
from typing import Any

from ._ilqr import ChainModel, MuscleArm, Pendulum, TorqueArm

__all__ = ["ChainModel", "MuscleArm", "Pendulum", "TorqueArm", "from_dict", "from_file"]


def from_file(path: str | os.PathLike[str]) -> ChainModel:
    """The model of the JSON model file at ``path`` (a ``str`` or
    ``os.PathLike``; anything else, an open file or a file descriptor too, is
    a TypeError). The file is UTF-8 (a byte-order mark is skipped); a malformed
    one raises ValueError naming the file and the field as its path in the
    file (``muscles[1].moment_arms[0].joint``) with the muscle's name, or for
    text that is not JSON or not UTF-8 its line and column.

    >>> import pathlib, ilqr
    >>> root = pathlib.Path(ilqr.__file__).resolve().parents[2]
    >>> arm = ilqr.models.from_file(root / "models" / "paper_arm.json")  # doctest: +SKIP
    """
    # open() also takes a file descriptor (an int or a bool): from_file(1)
    # would read and close stdout
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path: expected a str or os.PathLike, got {type(path).__name__}")
    with open(path, "rb") as f:
        data = f.read()
    try:
        return ChainModel.from_json(data)
    except ValueError as e:
        raise ValueError(f"{os.fsdecode(path)}: {e}") from None


def from_dict(model: dict[str, Any]) -> ChainModel:
    """The model of a model file's contents as a dict (the same schema); errors
    are ValueError naming the field as :func:`from_file`'s do (NaN and
    infinities too).

    >>> import ilqr
    >>> elbow = ilqr.models.from_dict({
    ...     "segments": [{"mass": 1.0, "length": 0.33, "com": 0.16, "inertia": 0.045}],
    ...     "joint_range": [[0.0, 3.0]],
    ...     "muscles": [
    ...         {"name": "flexor", "moment_arms": [{"joint": 0, "a": 0.02}],
    ...          "max_force": 500, "length_at_min": 1.2, "length_at_max": 0.7},
    ...         {"name": "extensor", "moment_arms": [{"joint": 0, "a": -0.02}],
    ...          "max_force": 400, "length_at_min": 0.7, "length_at_max": 1.2}]})
    >>> elbow.state_dim, elbow.control_dim, elbow.muscles
    (4, 2, ['flexor', 'extensor'])
    """
    if not isinstance(model, dict):
        raise TypeError(f"model: expected a dict, got {type(model).__name__}")
    # NaN and infinities are written as NaN, Infinity: errors naming their field
    return ChainModel.from_json(json.dumps(model))
