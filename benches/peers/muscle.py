"""Muscle-arm convergence: ilqr against IPOPT (exact Hessian) and Crocoddyl's box DDP.

How many iterations does each solver need on the paper's muscle arm (section 3
of docs/models.md: 10 states, 6 bounded controls, N = 50, explicit Euler), and
which minimum does it end in?  The reference for issue 11's target of 15
iterations.  Run through ``run.sh --muscle``.

Starts: the default u = 0.1 and the seeded random control sequences of
``table1 --convergence`` (uniform in [0, 1]); ``examples/muscle_convergence.rs``
prints them with ilqr's default ILQR solves, and every peer starts from the
same controls, the state guess being their rollout (a feasible start).

* IPOPT, multiple shooting (states and controls as variables, the dynamics as
  equality constraints, the bounds by its barrier), exact Hessian of the
  Lagrangian from CasADi, ``tol`` 1e-12.  An iterate counts only once its
  constraint violation is at most 1e-8 (before that its objective is not the
  cost of any trajectory).
* The same with ``mu_strategy = "adaptive"``, the fewest iterations among the
  settings tried (default, adaptive, ``mu_init`` 1e-4 … 1e-8, no scaling).
* IPOPT, single shooting (the controls as the only variables): from the
  default start only (about 10 s a solve).
* Crocoddyl ``SolverBoxFDDP`` and ``SolverBoxDDP`` with a Python action model
  whose step and Jacobians come from the CasADi model (Crocoddyl's DDP uses
  no second derivatives of the dynamics: it is Gauss-Newton, like ILQR),
  ``th_stop`` 1e-12.  Their times include the Python model calls, so only
  their iterations are comparable.

"its to 1e-k": iterations until the cost is within 1e-k (relative) of the
run's own final cost.  The model is checked against ilqr's by the cost of the
rollout of u = 0.1 (1.023968282 in the models' table) and by re-evaluating
ilqr's final controls.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np
from peers import (
    ROOT,
    Problem,
    casadi_costs,
    casadi_nlp,
    casadi_rollout,
    cpu_model,
    git_state,
    rel,
    versions,
)

try:
    import crocoddyl
except ImportError:
    crocoddyl = None

HERE = Path(__file__).resolve().parent
EXAMPLE = ROOT / "target" / "release" / "examples" / "muscle_convergence"
TOLERANCES = (1e-2, 1e-4, 1e-6, 1e-9)
BEST_BASIN = 1e-3

# The muscle arm (docs/models.md, section 3), every constant at its default.
DT, N, NX, NU = 0.01, 50, 10, 6
R, TARGET = 1e-4, np.array([1.0, 1.5])
X0 = np.array([0.2, 0.5, 0, 0, 0, 0, 0, 0, 0, 0.0])
PCSA = np.array([18, 14, 22, 12, 5, 10.0])  # cm²; force = 31.8 N/cm² · PCSA · T
# Moment arms [muscle][joint] as (a, b, c): a + b cos(c θ); c = 0: constant a.
ARMS = [
    [(0, 0, 0), (0.030, -0.011, 1.9)],
    [(0, 0, 0), (-0.019, 0, 0)],
    [(0.040, -0.008, 1.9), (0, 0, 0)],
    [(-0.042, 0, 0), (0, 0, 0)],
    [(0.030, -0.011, 1.9), (0.032, -0.010, 1.9)],
    [(-0.039, 0, 0), (-0.022, 0, 0)],
]
L_BASE = np.array([1.1, 0.8, 1.2, 0.7, 1.1, 0.85])
L_END = np.array([0.6, 1.25, 0.7, 1.1, 0.6, 1.2])
T_ACT, T_DEACT = 0.050, 0.066


def moment_arm(p, th, cos=np.cos):
    a, b, c = p
    return a + b * cos(c * th) if c else a


def excursion(p, th, sin=np.sin):
    a, b, c = p
    return a * th + (b / c) * sin(c * th) if c else a * th


# l = l_base + k L(θ), k mapping θ ∈ [0, π]² onto [l_base, l_end].
K = np.array(
    [(L_END[i] - L_BASE[i]) / sum(excursion(ARMS[i][j], np.pi) for j in range(2)) for i in range(6)]
)


def tension(a, l, v):
    """Brown & Loeb's T(a, l, v); A(a, l) at a ≤ 0 is its limit 0."""
    nf = 2.11 + 4.16 * (1 / l - 1)
    act = 1 - ca.exp(-((ca.fmax(a, 1e-300) / (0.56 * nf)) ** nf))
    fl = ca.exp(-((((l**1.93 - 1) / 1.03) ** 2) ** (1.87 / 2)))
    c = 1.38 + 2.09 * l
    d = -3.12 + 4.21 * l - 2.67 * l**2
    fv = ca.if_else(v <= 0, (-5.72 - v) / (-5.72 + c * v), (0.62 - d * v) / (0.62 + v))
    fp = -0.02 * ca.exp(13.8 - 18.7 * l)
    return act * (fl * fv + fp)


def muscle_step() -> ca.Function:
    """Explicit Euler step x' = x + dt F(x, u) of the muscle arm."""
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    th, w, act = x[0:2], x[2:4], x[4:10]
    a1 = 0.025 + 0.045 + 1.0 * 0.30**2  # I1 + I2 + m2 l1²
    a2 = 1.0 * 0.30 * 0.16  # m2 l1 s2
    a3 = 0.045  # I2
    c2, s2 = ca.cos(th[1]), ca.sin(th[1])
    m11, m12, m22 = a1 + 2 * a2 * c2, a3 + a2 * c2, a3
    cor = [-w[1] * (2 * w[0] + w[1]) * a2 * s2, w[0] ** 2 * a2 * s2]
    fric = [0.05 * w[0] + 0.025 * w[1], 0.025 * w[0] + 0.05 * w[1]]
    tau = [0, 0]
    for i in range(6):
        arms = [moment_arm(ARMS[i][j], th[j], ca.cos) for j in range(2)]
        length = L_BASE[i] + K[i] * sum(excursion(ARMS[i][j], th[j], ca.sin) for j in range(2))
        velocity = K[i] * (arms[0] * w[0] + arms[1] * w[1])
        force = 31.8 * PCSA[i] * tension(act[i], length, velocity)
        tau = [tau[j] + arms[j] * force for j in range(2)]
    r1, r2 = tau[0] - cor[0] - fric[0], tau[1] - cor[1] - fric[1]
    det = m11 * m22 - m12 * m12
    acc = ca.vertcat((m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det)
    # eq. (30): the activation time constant switches at u = a
    t = ca.if_else(u > act, T_DEACT + u * (T_ACT - T_DEACT), T_DEACT)
    xdot = ca.vertcat(w, acc, (u - act) / t)
    return ca.Function("F", [x, u], [x + DT * xdot])


STEP = muscle_step()
# The cost in the peers' form: dt·½ uᵀ(R I)u per step, ½|θ(T) − θ*|² at the end.
PROBLEM = Problem(
    name="muscle_arm",
    kind="muscle",
    n=NX,
    m=NU,
    horizon=N,
    dt=DT,
    x0=X0,
    q=np.zeros((NX, NX)),
    r=R * np.eye(NU),
    qf=np.diag([1.0, 1.0] + [0.0] * (NX - 2)),
    target=np.concatenate([TARGET, np.zeros(NX - 2)]),
)
RUNNING, TERMINAL = casadi_costs(PROBLEM)


def rollout_cost(us: np.ndarray) -> float:
    xs = casadi_rollout(PROBLEM, STEP, us)
    return sum(float(RUNNING(xs[k], us[k])) for k in range(N)) + float(TERMINAL(xs[N]))


@dataclass
class Run:
    solver: str
    start: str
    costs: list[float]  # after each iteration, [0] the start's
    status: str
    seconds: float

    @property
    def final(self) -> float:
        return self.costs[-1]

    def reaches(self, tol: float) -> int | None:
        f = self.final
        return next((i for i, c in enumerate(self.costs) if abs(c - f) <= tol * abs(f)), None)


def run_ilqr(starts: int) -> tuple[list[Run], list[np.ndarray], float, list[np.ndarray]]:
    out = subprocess.run([str(EXAMPLE), str(starts)], check=True, capture_output=True, text=True)
    runs, u0s, finals, check = [], [], [], float("nan")
    for line in out.stdout.splitlines():
        d = json.loads(line)
        check = d.get("rollout_check", check)
        runs.append(Run("ilqr", d["start"], d["cost_history"], d["status"], d["time_s"]))
        u0s.append(np.array(d["u0"]).reshape(N, NU))
        finals.append(np.array(d["u"]).reshape(N, NU))
    return runs, u0s, check, finals


@cache
def ipopt_solver(single_shooting: bool, adaptive: bool) -> ca.Function:
    """IPOPT on the muscle arm: the controls only, or multiple shooting."""
    ipopt = {"print_level": 0, "sb": "yes", "tol": 1e-12, "max_iter": 3000}
    if adaptive:
        ipopt["mu_strategy"] = "adaptive"
    if single_shooting:
        U = ca.SX.sym("U", NU, N)
        x, cost = ca.SX(ca.DM(X0)), 0
        for k in range(N):
            cost += RUNNING(x, U[:, k])
            x = STEP(x, U[:, k])
        nlp = {"x": ca.vec(U), "f": cost + TERMINAL(x)}
    else:
        nlp = casadi_nlp(PROBLEM, STEP)[0]
    return ca.nlpsol("S", "ipopt", nlp, {"expand": True, "print_time": False, "ipopt": ipopt})


def run_ipopt(start: str, u0: np.ndarray, single_shooting: bool, adaptive: bool = False) -> Run:
    solver = ipopt_solver(single_shooting, adaptive)
    if single_shooting:
        w0, lbx, ubx = u0.ravel(), np.zeros(NU * N), np.ones(NU * N)
        bounds = {}
    else:
        # x0, u0, x1, u1, …, xN, the states from the rollout of u0
        xs = casadi_rollout(PROBLEM, STEP, u0)
        w0 = np.concatenate([np.concatenate([xs[k], u0[k]]) for k in range(N)] + [xs[N]])
        free, box = np.full(NX, np.inf), np.ones(NU)
        lbx = np.concatenate([np.concatenate([-free, 0 * box])] * N + [-free])
        ubx = np.concatenate([np.concatenate([free, box])] * N + [free])
        ng = NX * (N + 1)
        bounds = {"lbg": np.zeros(ng), "ubg": np.zeros(ng)}
    t0 = time.perf_counter()
    solver(x0=w0, lbx=lbx, ubx=ubx, **bounds)
    seconds = time.perf_counter() - t0
    st = solver.stats()
    it = st["iterations"]
    # Before its constraints hold, an iterate's objective is no trajectory's cost.
    costs = [o if p <= 1e-8 else float("inf") for o, p in zip(it["obj"], it["inf_pr"])]
    name = ("ipopt-ss" if single_shooting else "ipopt-ms") + ("-adaptive" if adaptive else "")
    return Run(name, start, costs, str(st["return_status"]), seconds)


def crocoddyl_problem():
    step = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
    nxt = STEP(*step)
    derivs = ca.Function(
        "D", list(step), [nxt, ca.jacobian(nxt, step[0]), ca.jacobian(nxt, step[1])]
    )

    class Running(crocoddyl.ActionModelAbstract):
        def __init__(self):
            crocoddyl.ActionModelAbstract.__init__(self, crocoddyl.StateVector(NX), NU, 0)
            self.u_lb, self.u_ub = np.zeros(NU), np.ones(NU)

        def calc(self, data, x, u=None):
            if u is None:
                data.xnext[:], data.cost = x, 0.0
                return
            data.xnext[:] = np.array(STEP(x, u)).ravel()
            data.cost = DT * 0.5 * R * float(u @ u)

        def calcDiff(self, data, x, u=None):  # noqa: N802 (Crocoddyl's name)
            if u is None:
                return
            _, fx, fu = derivs(x, u)
            data.Fx[:, :], data.Fu[:, :] = np.array(fx), np.array(fu)
            data.Lu[:] = DT * R * u
            data.Luu[:, :] = DT * R * np.eye(NU)

    class Terminal(crocoddyl.ActionModelAbstract):
        def __init__(self):
            crocoddyl.ActionModelAbstract.__init__(self, crocoddyl.StateVector(NX), NU, 0)

        def calc(self, data, x, u=None):
            e = x[0:2] - TARGET
            data.xnext[:], data.cost = x, 0.5 * float(e @ e)

        def calcDiff(self, data, x, u=None):  # noqa: N802
            lx, lxx = np.zeros(NX), np.zeros((NX, NX))
            lx[0:2] = x[0:2] - TARGET
            lxx[0, 0] = lxx[1, 1] = 1.0
            data.Lx[:], data.Lxx[:, :] = lx, lxx

    return crocoddyl.ShootingProblem(X0, [Running()] * N, Terminal())


def run_crocoddyl(problem, kind: str, start: str, u0: np.ndarray) -> Run:
    cls = crocoddyl.SolverBoxFDDP if kind == "boxfddp" else crocoddyl.SolverBoxDDP
    solver = cls(problem)
    solver.th_stop = 1e-12
    log = crocoddyl.CallbackLogger()
    solver.setCallbacks([log])
    us0 = [u.copy() for u in u0]
    xs0 = problem.rollout(us0)
    t0 = time.perf_counter()
    ok = solver.solve(xs0, us0, 3000, True)
    seconds = time.perf_counter() - t0
    costs = [problem.calc(xs0, us0), *log.costs]
    return Run(f"croc-{kind}", start, costs, "converged" if ok else "not converged", seconds)


def fmt_its(v: int | None) -> str:
    return "–" if v is None else str(v)


def median_worst(values: list[int | None]) -> str:
    big = 10**9
    xs = sorted(big if v is None else v for v in values)
    med, worst = statistics.median(xs), xs[-1]

    def f(x: float) -> str:
        return "–" if x >= big else f"{x:g}"

    return f"{f(med)} / {f(worst)}"


def report(runs: list[Run], solvers: list[str]) -> str:
    best = min(r.final for r in runs if np.isfinite(r.final))
    lines = [
        "| solver | default start: its to 1e-2 / 1e-4 / 1e-6 / 1e-9, total | final cost "
        "| random starts: its to 1e-6, median / worst | total, median / worst "
        f"| starts within {BEST_BASIN:g} of the best cost | time, default start |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in solvers:
        mine = [r for r in runs if r.solver == s]
        if not mine:
            continue
        d = next((r for r in mine if r.start == "default"), None)
        rnd = [r for r in mine if r.start != "default"]
        cell = final = secs = "—"
        if d is not None:
            cell = " / ".join(fmt_its(d.reaches(t)) for t in TOLERANCES) + f", {len(d.costs) - 1}"
            final, secs = f"{d.final:.8e}", f"{d.seconds * 1e3:.1f} ms"
        med = tot = "—"
        if rnd:
            med = median_worst([r.reaches(1e-6) for r in rnd])
            tot = median_worst([len(r.costs) - 1 for r in rnd])
        basin = sum(rel(r.final, best) <= BEST_BASIN for r in mine)
        lines.append(f"| {s} | {cell} | {final} | {med} | {tot} | {basin}/{len(mine)} | {secs} |")
    return "\n".join(lines) + f"\n\nBest cost found by any solver from any start: {best:.10e}."


def minima(runs: list[Run], solvers: list[str]) -> str:
    lines = ["| solver | final costs (distinct to 4 digits: count) |", "|---|---|"]
    for s in solvers:
        finals = [f"{r.final:.4e}" for r in runs if r.solver == s]
        if finals:
            counts = {c: finals.count(c) for c in sorted(set(finals))}
            lines.append(f"| {s} | " + ", ".join(f"{c}: {n}" for c, n in counts.items()) + " |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=20, help="random starts (default 20)")
    ap.add_argument("--no-single-shooting", action="store_true", help="skip IPOPT single shooting")
    ap.add_argument("--no-write", action="store_true", help="do not write MUSCLE.md")
    args = ap.parse_args()
    if not EXAMPLE.exists():
        print(
            f"{EXAMPLE} missing: cargo build --release --example muscle_convergence",
            file=sys.stderr,
        )
        return 2
    load_start = os.getloadavg()[0]
    runs, u0s, check, finals = run_ilqr(args.starts)
    ours = [r.final for r in runs]
    model_check = rel(rollout_cost(np.full((N, NU), 0.1)), check)
    final_check = max(rel(rollout_cost(u), c) for u, c in zip(finals, ours))
    print(f"rollout of u = 0.1: Δ {model_check:.1e}", file=sys.stderr)
    print(f"ilqr's final costs re-evaluated: Δ {final_check:.1e}", file=sys.stderr)
    solvers = ["ilqr", "ipopt-ms", "ipopt-ms-adaptive", "ipopt-ss"]
    problem = None
    if crocoddyl is not None:
        problem = crocoddyl_problem()
        solvers += ["croc-boxfddp", "croc-boxddp"]
    for r, u0 in zip(list(runs), u0s):
        start = r.start
        todo = [run_ipopt(start, u0, False), run_ipopt(start, u0, False, adaptive=True)]
        if start == "default" and not args.no_single_shooting:
            todo.append(run_ipopt(start, u0, True))
        if problem is not None:
            todo += [run_crocoddyl(problem, k, start, u0) for k in ("boxfddp", "boxddp")]
        for t in todo:
            print(
                f"  start {start:>7s} {t.solver:13s} its {len(t.costs) - 1:4d} "
                f"its to 1e-6 {fmt_its(t.reaches(1e-6)):>4s} cost {t.final:.10e} {t.status}",
                file=sys.stderr,
                flush=True,
            )
        runs += todo
    table = report(runs, solvers)
    print(table)
    print(minima(runs, solvers))
    if args.no_write:
        return 0
    header = (
        f"{datetime.date.today().isoformat()}, {git_state()}, {cpu_model()}, "
        f"load average {load_start:.2f} at the start; {versions()}."
    )
    (HERE / "MUSCLE.md").write_text(
        f"""# Muscle arm: ilqr vs IPOPT and Crocoddyl's box DDP, iterations and minima

Generated by `benches/peers/run.sh --muscle` (`benches/peers/muscle.py`); do not edit by hand.

{header}

The model, checked against ilqr's: the cost of the rollout of u = 0.1 differs by
{model_check:.1e} (relative), ilqr's final costs re-evaluated here by at most {final_check:.1e}.
Starts: u = 0.1 and {args.starts} seeded random control sequences, uniform in [0, 1] (those of
`table1 --convergence`), the same for every solver. ilqr: default `Options`. IPOPT: exact
Hessian, `tol` 1e-12, multiple shooting (`ipopt-ms`; an iterate counts once its constraint
violation is at most 1e-8), the same with `mu_strategy = "adaptive"` (`ipopt-ms-adaptive`, the
fewest iterations of the IPOPT settings tried; it stops with the controls on bounds 1e-12
inside them, about 1e-5 above the minimum's cost) and single shooting (`ipopt-ss`, default
start only). Crocoddyl:
`SolverBoxFDDP`, `SolverBoxDDP`, `th_stop` 1e-12, a Python action model (its times are not
comparable). "its to 1e-k": iterations until within 1e-k of the run's own final cost.

{table}

Minima reached:

{minima(runs, solvers)}
"""
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
