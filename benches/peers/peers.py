"""Peer comparison: ilqr against Crocoddyl (FDDP, DDP) and CasADi (IPOPT, fatrop).

Solves the same problems as ``examples/peer_timings.rs`` in the same sitting
(per problem: ours, then each peer, so that the machine's speed drift hits
all of them alike) and prints a table of times, ratios, per-iteration-knot
times, iteration counts and final costs.  Run through ``run.sh``.

Problems (all from zero controls; the peers' state guess is the rollout of
zero controls, i.e. the same feasible start as ours):

* ``lq_n_m_N``: ``ilqr::bench_problems::lq_problem(n, m, N)``, rebuilt here
  from the same SplitMix64 values: x' = A x + B u, running cost
  dt·½[xᵀQx + uᵀRu], terminal ½xᵀQf x (target 0).
* ``torque_arm_sie``: docs/models.md section 2 without friction (B = 0),
  semi-implicit Euler (v' = v + dt a, q' = q + dt v'), N = 50, dt = 0.01.
  Crocoddyl: a Pinocchio 2-link planar model (gravity 0, horizontal plane)
  with DifferentialActionModelFreeFwdDynamics + IntegratedActionModelEuler.
* ``pendulum_euler`` / ``pendulum_sie``: the swing-up (docs/models.md section 1,
  T = 2 s) with explicit / semi-implicit Euler; CasADi only, because
  Crocoddyl has no joint damping (the model has μ = 0.01).

Correctness: ``rollout_check`` is each tool's cost of the open-loop rollout
of the fixed controls u = 0.1·values(7, N m) (checks dynamics and cost
independently of convergence); the optimal costs are compared too.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import casadi as ca
import numpy as np

try:
    import crocoddyl
    import pinocchio as pin
except ImportError as exc:  # still run the CasADi part
    crocoddyl = None
    pin = None
    CROCODDYL_IMPORT_ERROR = str(exc)
else:
    CROCODDYL_IMPORT_ERROR = ""

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
RUST_EXAMPLE = ROOT / "target" / "release" / "examples" / "peer_timings"

LQ_SIZES = [
    (2, 1, 100),
    (4, 2, 100),
    (10, 6, 50),
    (10, 6, 100),
    (10, 6, 500),
    (20, 10, 100),
    (50, 20, 100),
]
MASK = (1 << 64) - 1


def values(seed: int, length: int) -> np.ndarray:
    """``ilqr::bench_problems::values``: SplitMix64, top 53 bits to [-1, 1)."""
    s = seed
    out = np.empty(length)
    for i in range(length):
        s = (s + 0x9E3779B97F4A7C15) & MASK
        z = s
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        z ^= z >> 31
        out[i] = 2.0 * (z >> 11) / float(1 << 53) - 1.0
    return out


# --------------------------------------------------------------------------
# Problem definitions (numbers only; each tool builds its own model)


@dataclass
class Problem:
    """An unconstrained discrete-time OCP with a quadratic cost.

    Running cost ``dt·½[(x−xt)ᵀQ(x−xt) + uᵀRu]``, terminal
    ``½(x−xt)ᵀQf(x−xt)``; dynamics given by ``kind``.
    """

    name: str
    kind: str  # "lq", "arm", "pendulum"
    n: int
    m: int
    horizon: int
    dt: float
    x0: np.ndarray
    q: np.ndarray
    r: np.ndarray
    qf: np.ndarray
    target: np.ndarray
    semi_implicit: bool = True
    a: np.ndarray | None = None
    b: np.ndarray | None = None
    params: dict = field(default_factory=dict)

    def check_controls(self) -> np.ndarray:
        """u = 0.1·values(7, N m), one row per step."""
        return 0.1 * values(7, self.horizon * self.m).reshape(self.horizon, self.m)


def lq_problem(n: int, m: int, horizon: int) -> Problem:
    a = values(1, n * n) * (0.1 / np.sqrt(n))
    a[:: n + 1] += 1.0
    return Problem(
        name=f"lq_{n}_{m}_{horizon}",
        kind="lq",
        n=n,
        m=m,
        horizon=horizon,
        dt=0.01,
        x0=values(3, n),
        q=np.eye(n),
        r=0.1 * np.eye(m),
        qf=10.0 * np.eye(n),
        target=np.zeros(n),
        a=a.reshape(n, n),
        b=(0.1 * values(2, n * m)).reshape(n, m),
    )


ARM = {
    "mass": (1.4, 1.0),
    "length": (0.30, 0.33),
    "com": (0.11, 0.16),
    "inertia": (0.025, 0.045),  # about the joint axes (a1 = I1 + I2 + m2 l1²)
}


def torque_arm_problem() -> Problem:
    r = 1e-4
    return Problem(
        name="torque_arm_sie",
        kind="arm",
        n=4,
        m=2,
        horizon=50,
        dt=0.01,
        x0=np.array([0.2, 0.5, 0.0, 0.0]),
        q=np.zeros((4, 4)),
        r=r * np.eye(2),
        qf=np.diag([1.0, 1.0, 0.0, 0.0]),
        target=np.array([1.0, 1.5, 0.0, 0.0]),
        semi_implicit=True,
        params=dict(ARM),
    )


def pendulum_problem(semi_implicit: bool) -> Problem:
    return Problem(
        name="pendulum_sie" if semi_implicit else "pendulum_euler",
        kind="pendulum",
        n=2,
        m=1,
        horizon=200,
        dt=0.01,
        x0=np.array([np.pi, 0.0]),
        q=np.zeros((2, 2)),
        r=np.array([[1e-5]]),
        qf=np.eye(2),
        target=np.zeros(2),
        semi_implicit=semi_implicit,
        params={"mass": 1.0, "length": 1.0, "gravity": 9.8, "friction": 0.01},
    )


def all_problems() -> list[Problem]:
    return [lq_problem(*s) for s in LQ_SIZES] + [
        torque_arm_problem(),
        pendulum_problem(False),
        pendulum_problem(True),
    ]


# --------------------------------------------------------------------------
# Results


@dataclass
class Result:
    solver: str
    times: list[float]
    iterations: int
    cost: float
    status: str
    rollout_check: float = float("nan")
    note: str = ""

    round_medians: list[float] = field(default_factory=list)

    @property
    def median(self) -> float:
        """The reported time: the smallest over the rounds of the median of
        the round's timed solves (robust to load bursts from other jobs)."""
        if self.round_medians:
            return min(self.round_medians)
        return statistics.median(self.times)

    def merge(self, other: Result) -> None:
        """Adds another round's median."""
        if not self.round_medians:
            self.round_medians.append(statistics.median(self.times))
        self.round_medians.append(statistics.median(other.times))


def time_solves(solve: Callable[[], tuple[int, float, str]], repeats: int):
    """One warm-up solve, then ``repeats`` timed ones (at most 3 when the
    warm-up took over a second); returns the times and the last result."""
    t0 = time.perf_counter()
    solve()
    if time.perf_counter() - t0 > 1.0:
        repeats = min(repeats, 3)
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = solve()
        times.append(time.perf_counter() - t0)
    return times, out


# --------------------------------------------------------------------------
# ilqr (the Rust example)


def run_ours(p: Problem, repeats: int) -> Result:
    line = subprocess.run(
        [str(RUST_EXAMPLE), str(repeats), "--only", p.name],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    d = json.loads(line)
    assert (d["n"], d["m"], d["N"]) == (p.n, p.m, p.horizon), d
    return Result(
        solver="ilqr",
        # The example reports median/min/max; keep the median as the time.
        times=[d["median_s"]],
        iterations=d["iterations"],
        cost=d["cost"],
        status=d["status"],
        rollout_check=d["rollout_check"],
        note=f"min {d['min_s']:.3e} max {d['max_s']:.3e}",
    )


# --------------------------------------------------------------------------
# Crocoddyl


def arm_pinocchio_model(params: dict):
    """The 2-link planar arm as a Pinocchio model: revolute-z joints, the
    elbow at (l1, 0, 0) of link 1, COMs at (s_i, 0, 0), no gravity."""
    m1, m2 = params["mass"]
    l1, _ = params["length"]
    s1, s2 = params["com"]
    i1, i2 = params["inertia"]
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "shoulder")
    # Pinocchio takes the rotational inertia about the COM: I_com = I - m s².
    izz1 = i1 - m1 * s1**2
    izz2 = i2 - m2 * s2**2
    model.appendBodyToJoint(
        j1,
        pin.Inertia(m1, np.array([s1, 0.0, 0.0]), np.diag([izz1, izz1, izz1])),
        pin.SE3.Identity(),
    )
    elbow = pin.SE3(np.eye(3), np.array([l1, 0.0, 0.0]))
    j2 = model.addJoint(j1, pin.JointModelRZ(), elbow, "elbow")
    model.appendBodyToJoint(
        j2,
        pin.Inertia(m2, np.array([s2, 0.0, 0.0]), np.diag([izz2, izz2, izz2])),
        pin.SE3.Identity(),
    )
    model.gravity.linear = np.zeros(3)  # horizontal plane
    return model


def crocoddyl_problem(p: Problem):
    if p.kind == "lq":
        # (A, B, Q, R, N, f, q, r): cost ½xᵀQx + ½uᵀRu + xᵀNu + qᵀx + rᵀu,
        # x' = A x + B u + f; a terminal node uses ½xᵀQx + qᵀx only.
        # (The five-matrix overload is bound with vector types in 3.2.1.)
        zn, zm, znm = np.zeros(p.n), np.zeros(p.m), np.zeros((p.n, p.m))
        running = crocoddyl.ActionModelLQR(p.a, p.b, p.dt * p.q, p.dt * p.r, znm, zn, zn, zm)
        terminal = crocoddyl.ActionModelLQR(p.a, p.b, p.qf, p.dt * p.r, znm, zn, zn, zm)
        return crocoddyl.ShootingProblem(p.x0, [running] * p.horizon, terminal)
    if p.kind == "arm":
        model = arm_pinocchio_model(p.params)
        state = crocoddyl.StateMultibody(model)
        actuation = crocoddyl.ActuationModelFull(state)
        nu = actuation.nu
        running_costs = crocoddyl.CostModelSum(state, nu)
        # weight · ½|u|², times dt by the integrator.
        running_costs.addCost(
            "u",
            crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu)),
            p.r[0, 0],
        )
        terminal_costs = crocoddyl.CostModelSum(state, nu)
        terminal_costs.addCost(
            "x",
            crocoddyl.CostModelResidual(
                state,
                crocoddyl.ActivationModelWeightedQuad(np.diag(p.qf).copy()),
                crocoddyl.ResidualModelState(state, p.target, nu),
            ),
            1.0,
        )
        dam_run = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, running_costs)
        dam_term = crocoddyl.DifferentialActionModelFreeFwdDynamics(
            state, actuation, terminal_costs
        )
        running = crocoddyl.IntegratedActionModelEuler(dam_run, p.dt)
        terminal = crocoddyl.IntegratedActionModelEuler(dam_term, 0.0)
        return crocoddyl.ShootingProblem(p.x0, [running] * p.horizon, terminal)
    return None


def crocoddyl_rollout_cost(problem, us: np.ndarray) -> float:
    us_list = [u.copy() for u in us]
    xs = problem.rollout(us_list)
    return float(problem.calc(xs, us_list))


def run_crocoddyl(p: Problem, repeats: int, kind: str) -> Result | None:
    if crocoddyl is None:
        return None
    problem = crocoddyl_problem(p)
    if problem is None:
        return None
    if hasattr(problem, "nthreads"):
        problem.nthreads = 1
    check = crocoddyl_rollout_cost(problem, p.check_controls())
    us0 = [np.zeros(p.m) for _ in range(p.horizon)]
    xs0 = problem.rollout(us0)
    solver = crocoddyl.SolverFDDP(problem) if kind == "fddp" else crocoddyl.SolverDDP(problem)

    def solve():
        converged = solver.solve(list(xs0), list(us0), 200, False)
        return solver.iter, solver.cost, "converged" if converged else "not converged"

    times, (iters, cost, status) = time_solves(solve, repeats)
    return Result(
        solver=f"croc-{kind}",
        times=times,
        iterations=iters,
        cost=float(cost),
        status=status,
        rollout_check=check,
    )


# --------------------------------------------------------------------------
# CasADi


def casadi_step(p: Problem) -> ca.Function:
    x = ca.SX.sym("x", p.n)
    u = ca.SX.sym("u", p.m)
    if p.kind == "lq":
        xn = ca.DM(p.a) @ x + ca.DM(p.b) @ u
        return ca.Function("F", [x, u], [xn])
    if p.kind == "arm":
        m1, m2 = p.params["mass"]
        l1, _ = p.params["length"]
        _, s2 = p.params["com"]
        i1, i2 = p.params["inertia"]
        a1 = i1 + i2 + m2 * l1**2
        a2 = m2 * l1 * s2
        a3 = i2
        th2, w1, w2 = x[1], x[2], x[3]
        c2, sn2 = ca.cos(th2), ca.sin(th2)
        m11, m12, m22 = a1 + 2 * a2 * c2, a3 + a2 * c2, a3
        cor1 = -w2 * (2 * w1 + w2) * a2 * sn2
        cor2 = w1**2 * a2 * sn2
        # frictionless: B = 0
        r1, r2 = u[0] - cor1, u[1] - cor2
        det = m11 * m22 - m12 * m12
        acc = ca.vertcat((m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det)
        v_next = x[2:4] + p.dt * acc
        q_next = x[0:2] + p.dt * v_next
        return ca.Function("F", [x, u], [ca.vertcat(q_next, v_next)])
    if p.kind == "pendulum":
        pr = p.params
        ml2 = pr["mass"] * pr["length"] ** 2
        acc = pr["gravity"] / pr["length"] * ca.sin(x[0]) - pr["friction"] / ml2 * x[1] + u[0] / ml2
        if p.semi_implicit:
            v_next = x[1] + p.dt * acc
            xn = ca.vertcat(x[0] + p.dt * v_next, v_next)
        else:
            xn = ca.vertcat(x[0] + p.dt * x[1], x[1] + p.dt * acc)
        return ca.Function("F", [x, u], [xn])
    raise ValueError(p.kind)


def casadi_costs(p: Problem):
    x = ca.SX.sym("x", p.n)
    u = ca.SX.sym("u", p.m)
    e = x - ca.DM(p.target)
    run = p.dt * 0.5 * (e.T @ ca.DM(p.q) @ e + u.T @ ca.DM(p.r) @ u)
    term = 0.5 * e.T @ ca.DM(p.qf) @ e
    return ca.Function("l", [x, u], [run]), ca.Function("phi", [x], [term])


def casadi_rollout(p: Problem, step: ca.Function, us: np.ndarray):
    xs = [p.x0.copy()]
    for u in us:
        xs.append(np.array(step(xs[-1], u)).ravel())
    return np.array(xs)


def casadi_nlp(p: Problem, step: ca.Function | None = None):
    """Multiple shooting, variables ordered x0, u0, x1, u1, …, xN and
    constraints stage by stage (x0 − x̂0, then x_{k+1} − F(x_k, u_k)), the
    layout fatrop's structure detection expects. ``step`` defaults to
    ``casadi_step(p)``."""
    step = step if step is not None else casadi_step(p)
    run, term = casadi_costs(p)
    xs = [ca.SX.sym(f"x{k}", p.n) for k in range(p.horizon + 1)]
    us = [ca.SX.sym(f"u{k}", p.m) for k in range(p.horizon)]
    w, g, cost = [], [], 0
    g.append(xs[0] - ca.DM(p.x0))
    for k in range(p.horizon):
        w += [xs[k], us[k]]
        cost += run(xs[k], us[k])
        g.append(xs[k + 1] - step(xs[k], us[k]))
    w.append(xs[p.horizon])
    cost += term(xs[p.horizon])
    nlp = {"x": ca.vertcat(*w), "f": cost, "g": ca.vertcat(*g)}
    return nlp, step, run, term


def casadi_guess(p: Problem, step: ca.Function) -> np.ndarray:
    xs = casadi_rollout(p, step, np.zeros((p.horizon, p.m)))
    parts = []
    for k in range(p.horizon):
        parts += [xs[k], np.zeros(p.m)]
    parts.append(xs[p.horizon])
    return np.concatenate(parts)


def casadi_check(p: Problem, step, run, term) -> float:
    us = p.check_controls()
    xs = casadi_rollout(p, step, us)
    total = sum(float(run(xs[k], us[k])) for k in range(p.horizon))
    return total + float(term(xs[p.horizon]))


def run_casadi(
    p: Problem, repeats: int, plugin: str, ipopt_options: dict | None = None
) -> Result | None:
    nlp, step, run, term = casadi_nlp(p)
    ng = nlp["g"].shape[0]
    if plugin == "ipopt":
        opts = {
            "expand": True,
            "print_time": False,
            "ipopt": {"print_level": 0, "sb": "yes", **(ipopt_options or {})},
        }
    else:
        if not ca.has_nlpsol("fatrop"):
            return None
        opts = {
            "expand": True,
            "print_time": False,
            "structure_detection": "auto",
            "equality": [True] * ng,
            "fatrop": {"print_level": 0},
        }
    try:
        solver = ca.nlpsol(f"S_{plugin}", plugin, nlp, opts)
    except RuntimeError as exc:
        return Result(plugin, [float("nan")], 0, float("nan"), f"failed: {exc}")
    w0 = casadi_guess(p, step)
    zeros = np.zeros(ng)

    def solve():
        sol = solver(x0=w0, lbg=zeros, ubg=zeros)
        st = solver.stats()
        status = "converged" if st.get("success") else str(st.get("return_status"))
        return int(st.get("iter_count", -1)), float(sol["f"]), status

    times, (iters, cost, status) = time_solves(solve, repeats)
    return Result(
        solver=plugin,
        times=times,
        iterations=iters,
        cost=cost,
        status=status,
        rollout_check=casadi_check(p, step, run, term),
    )


# --------------------------------------------------------------------------
# Checks and report


def arm_dynamics_check(p: Problem) -> float:
    """Largest state difference between the Pinocchio/Crocoddyl rollout and
    the CasADi (docs/models.md formulas) rollout of the check controls."""
    if crocoddyl is None:
        return float("nan")
    us = p.check_controls()
    xs_c = np.array(crocoddyl_problem(p).rollout([u.copy() for u in us]))
    xs_s = casadi_rollout(p, casadi_step(p), us)
    return float(np.max(np.abs(xs_c - xs_s)))


def rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(b), 1e-300)


def fmt_ms(t: float) -> str:
    return "—" if t != t else f"{t * 1e3:.3g}"


def cpu_model() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return platform.processor() or "unknown"


def git_state() -> str:
    """Commit of the measured tree, and any uncommitted changes to the Rust sources."""
    try:
        head = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            [
                "git",
                "-C",
                str(ROOT),
                "status",
                "--porcelain",
                "--",
                "crates",
                "src",
                "Cargo.toml",
                "Cargo.lock",
                "examples/peer_timings.rs",
                "examples/muscle_convergence.rs",
            ],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split("\n")
    except (OSError, subprocess.CalledProcessError):
        return "git state unknown"
    changed = [line[3:] for line in dirty if line.strip()]
    if changed:
        return f"ilqr at {head} plus uncommitted changes to {', '.join(changed)}"
    return f"ilqr at {head}"


def versions() -> str:
    parts = [
        f"Python {platform.python_version()}",
        f"CasADi {ca.__version__}",
        f"numpy {np.__version__}",
    ]
    if crocoddyl is not None:
        parts.insert(1, f"Crocoddyl {crocoddyl.__version__}")
        parts.insert(2, f"Pinocchio {pin.__version__}")
    return ", ".join(parts)


def per_knot(r: Result | None, horizon: int) -> str:
    """Median µs per iteration and knot."""
    if r is None or r.iterations <= 0 or r.median != r.median:
        return "—"
    return f"{r.median / (r.iterations * horizon) * 1e6:.2f}"


def tables(rows: list[tuple[Problem, Result, list[Result]]], peers: list[str]) -> tuple[str, str]:
    head = ["problem", "n", "m", "N", "ilqr ms (it)"]
    for s in peers:
        head += [f"{s} ms (it)", f"{s}/ilqr"]
    head += ["µs/(it·knot) ilqr", "croc-fddp", "croc-ddp"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    chk_head = ["problem", "ilqr cost", "ilqr status"] + [f"{s} Δcost/cost" for s in peers]
    chk_head += ["rollout check: max rel. diff. to ilqr", "peer statuses"]
    chk = ["| " + " | ".join(chk_head) + " |", "|" + "---|" * len(chk_head)]
    for p, ours, res in rows:
        by = {r.solver: r for r in [ours, *res]}
        cells = [
            p.name,
            str(p.n),
            str(p.m),
            str(p.horizon),
            f"{fmt_ms(ours.median)} ({ours.iterations})",
        ]
        for s in peers:
            r = by.get(s)
            if r is None or r.median != r.median:
                cells += ["—", "—"]
            else:
                cells += [f"{fmt_ms(r.median)} ({r.iterations})", f"{r.median / ours.median:.2f}"]

        cells += [per_knot(by.get(s), p.horizon) for s in ("ilqr", "croc-fddp", "croc-ddp")]
        lines.append("| " + " | ".join(cells) + " |")
        c = [p.name, f"{ours.cost:.12g}", ours.status]
        checks, statuses = [], []
        for s in peers:
            r = by.get(s)
            if r is None or r.cost != r.cost:
                c.append("—")
                continue
            c.append(f"{rel(r.cost, ours.cost):.1e}")
            if r.rollout_check == r.rollout_check:
                checks.append(rel(r.rollout_check, ours.rollout_check))
            statuses.append(f"{s}: {r.status}")
        c.append(f"{max(checks):.1e}" if checks else "—")
        c.append("; ".join(statuses))
        chk.append("| " + " | ".join(c) + " |")
    return "\n".join(lines), "\n".join(chk)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=20, help="timed solves per problem and solver")
    ap.add_argument(
        "--rounds", type=int, default=3, help="sweeps over all problems and solvers (default 3)"
    )
    ap.add_argument("--only", action="append", help="problem name (repeatable)")
    ap.add_argument("--no-write", action="store_true", help="do not write RESULTS.md")
    args = ap.parse_args()
    if args.repeats < 1 or args.rounds < 1:
        ap.error("--repeats and --rounds must be at least 1")
    if not RUST_EXAMPLE.exists():
        hint = "cargo build --release --example peer_timings"
        print(f"{RUST_EXAMPLE} missing: {hint}", file=sys.stderr)
        return 2

    peers = ["croc-fddp", "croc-ddp", "ipopt"] + (["fatrop"] if ca.has_nlpsol("fatrop") else [])
    problems = [p for p in all_problems() if not args.only or p.name in args.only]
    load_start = os.getloadavg()[0]
    # best[problem][solver]: per problem, ours then each peer, round after round,
    # so that the machine's drift hits every solver alike.
    best: dict[str, dict[str, Result]] = {p.name: {} for p in problems}
    for rnd in range(args.rounds):
        for p in problems:
            print(f"== round {rnd + 1}/{args.rounds}: {p.name}", file=sys.stderr, flush=True)
            for s in ["ilqr", *peers]:
                prev = best[p.name].get(s)
                if prev is not None and prev.median > 1.0:
                    continue  # a second per solve: one round is enough
                if s == "ilqr":
                    r = run_ours(p, args.repeats)
                elif s.startswith("croc-"):
                    r = run_crocoddyl(p, args.repeats, s.removeprefix("croc-"))
                else:
                    r = run_casadi(p, args.repeats, s)
                if r is None:
                    continue
                if prev is None:
                    best[p.name][s] = r
                else:
                    prev.merge(r)
                print(
                    f"   {s:10s} {fmt_ms(statistics.median(r.times)):>8s} ms"
                    f"  it {r.iterations:3d}  cost {r.cost:.12g}",
                    file=sys.stderr,
                    flush=True,
                )
    rows = []
    for p in problems:
        res = best[p.name]
        rows.append((p, res["ilqr"], [res[s] for s in peers if s in res]))

    timing, checks = tables(rows, peers)
    # IPOPT's default gradient-based NLP scaling meets the huge gradient of an
    # unstable open-loop start (lq_10_6_500: states ~1e8, cost ~2e17), scales the
    # objective by ~1e-7 and MUMPS then spends seconds on fill-in; re-time such
    # cases without scaling, as a note (the table keeps the defaults).
    slow = []
    for p, _, res in rows:
        r = next((r for r in res if r.solver == "ipopt"), None)
        if r is not None and r.median > 1.0:
            r2 = run_casadi(p, args.repeats, "ipopt", {"nlp_scaling_method": "none"})
            if r2 is not None:
                slow.append(
                    f"{p.name}: IPOPT {fmt_ms(r.median)} ms (median of {len(r.times)}) "
                    "with default options, "
                    f"{fmt_ms(r2.median)} ms ({r2.iterations} it, cost {r2.cost:.12g}) "
                    "with nlp_scaling_method=none"
                )
    if slow:
        checks += "\n\n" + "\n".join(
            ["IPOPT's default NLP scaling and an unstable open-loop start:", ""]
            + [f"- {line}" for line in slow]
        )
    arm = [p for p in problems if p.kind == "arm"]
    arm_note = ""
    if arm:
        arm_note = (
            "Torque arm: largest state difference between the Pinocchio (Crocoddyl) and the "
            "docs/models.md-formula (CasADi) rollouts of the check controls: "
            f"{arm_dynamics_check(arm[0]):.1e}."
        )
    stamp = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    load_end = os.getloadavg()[0]
    header = (
        f"Measured {stamp} on {cpu_model()} ({os.cpu_count()} logical CPUs, shared), "
        f"time = best of {args.rounds} rounds of the median of {args.repeats} timed solves "
        f"(after one warm-up solve), {git_state()}, "
        f"{versions()}. "
        f"1-min load average {load_start:.2f} at the start, {load_end:.2f} at the end "
        "(other jobs share the machine: expect run-to-run noise of tens of percent)."
    )
    print(header)
    print()
    print(timing)
    print()
    print(checks)
    if arm_note:
        print()
        print(arm_note)
    if CROCODDYL_IMPORT_ERROR:
        print(f"\nCrocoddyl not available: {CROCODDYL_IMPORT_ERROR}")
    if not args.no_write and not args.only:
        (HERE / "RESULTS.md").write_text(results_md(header, timing, checks, arm_note))
        print(f"\nwrote {HERE / 'RESULTS.md'}", file=sys.stderr)
    return 0


def results_md(header: str, timing: str, checks: str, arm_note: str) -> str:
    return f"""# Peer comparison: ilqr vs Crocoddyl and CasADi

Generated by `benches/peers/run.sh` (`benches/peers/peers.py`); do not edit by hand.

{header}

All solvers start from zero controls (peers: the state guess is the rollout of zero
controls, the same feasible start). ilqr: default `Options` (ILQR). Crocoddyl:
`solve(xs0, us0, maxiter=200, is_feasible=False)`, default stopping (`th_stop` 1e-9),
one thread. CasADi: SX NLP (multiple shooting, `expand`), IPOPT with default options
(MUMPS); fatrop with `structure_detection="auto"`. Times are wall-clock per solve call
(Python-side for the peers, one call into C++ each); ratio = peer time / ilqr time
(above 1: ilqr is faster). µs/(it·knot) = time / (iterations · N).

## Times

{timing}

## Correctness

Δcost/cost: relative difference of the peer's optimal cost to ilqr's. Rollout check:
relative difference of the cost of the open-loop rollout of the fixed controls
u = 0.1·values(7, N·m) between each peer's model and ilqr's (dynamics and cost
matched independently of convergence).

{checks}

{arm_note}
"""


if __name__ == "__main__":
    sys.exit(main())
