"""The paper's systems (Rust crate ``biomech-models``), with exact Jacobians.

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

The keywords, ``params`` and the repr all read one table per parameter struct
of ``biomech-models`` (``PendulumParams::FIELDS``, ``ArmParams::FIELDS``,
``MuscleParams::FIELDS``, ``TensionParams::FIELDS``).

They are continuous-time: a problem's ``dt`` and ``integrator`` discretise
them. Solves with them run entirely in Rust without the GIL.
"""

from ._ilqr import MuscleArm, Pendulum, TorqueArm

__all__ = ["MuscleArm", "Pendulum", "TorqueArm"]
