"""The convergence suite's Python case (issue 27): the cart-pole swing-up of
``examples/python_callables_speed.py`` (n = 4, m = 1, N = 150, the
non-quadratic cost ``1 + cos(theta) + ...`` with a vectorized gradient and
Hessian, Python dynamics with a vectorized Jacobian), solved by ILQR with
each of its mu decrease rules and by DDP: iterations, status, final cost.

    python examples/convergence_python.py
"""

from __future__ import annotations

import importlib.util
import pathlib

import ilqr

HERE = pathlib.Path(__file__).parent


def main() -> None:
    spec = importlib.util.spec_from_file_location("speed", HERE / "python_callables_speed.py")
    assert spec is not None and spec.loader is not None
    speed = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(speed)
    forms = speed.cartpole_costs(speed.Calls())
    dynamics = ilqr.ContinuousDynamics(
        speed.cartpole_xdot, 4, 1, jacobian=speed.cartpole_jacobian_along, vectorized=True
    )
    problem = ilqr.Problem(
        dynamics,
        ilqr.Cost(**forms["Cost, vectorized grad + hess"]),
        x0=[0.0, 0.3, 0.0, 0.0],
        horizon=speed.CP_N,
        dt=speed.CP_DT,
    )
    print("| case | method | iterations | status | cost |")
    print("|---|---|---|---|---|")
    runs = [
        ("ilqr", {}),
        ("ilqr, mu_ratio_decrease = 0", {"mu_ratio_decrease": 0.0}),
        ("ddp", {"method": "ddp"}),
    ]
    for label, kw in runs:
        r = ilqr.solve(problem, max_iter=2000, **kw)
        print(f"| cart-pole swing-up (Python) | {label} | {r.nit} | {r.status} | {r.cost:.10e} |")


if __name__ == "__main__":
    main()
