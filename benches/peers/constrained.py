"""Constrained muscle-arm reaches against IPOPT (issue 28's benchmark set, its
muscle-arm part). Run through ``run.sh --constrained``; writes
``benches/peers/CONSTRAINED.md``.

Two problems of the paper's muscle arm (``muscle.py``'s CasADi model, checked
against ilqr's cost at the start to 1e-9), from the default start (u = 0.1):

* **hand on the target, at rest**: no terminal cost (effort ``dt ½ r |u|²``
  alone, r = 1e-4), the hand at the hand of θ* = (1, 1.5) rad and the joint
  velocities zero at the end as equalities, the activations in [0, 1] as state
  bounds on the whole path;
* **joints in [0, π]**: the paper's cost, the joint angles inside [0, π] (the
  span the muscle-length map is defined on; the free optimum bends the elbow
  to −0.90 rad) on the whole path and at the end.

The 3-segment arm of ``models/three_segment_arm.json`` (8 muscles, the hand
cost, r = 0.01) reaching its hand to (−0.2, 0.4) m from rest at (0.2, 0.5, 0)
rad with its joints inside the file's ranges on the whole path and at the end
(free, it takes the shoulder to −0.22 rad and the wrist to −1.53); its CasADi
model is ``convergence.py``'s, checked against ilqr's start cost to 1e-9.

And ALTRO's cart-pole swing-up (Howell, Jackson & Manchester 2019): cart mass
1, pole mass 0.2, length 0.5, g = 9.81, N = 101 knots over 5 s (100 RK4
steps), |u| <= 3, from rest at (0, 0, 0, 0) to (0, π, 0, 0) as a terminal
equality, Q = 1e-2 I dt, R = 1e-1 I dt, Qf = 100 I; u = 0 as the start. ALTRO
reports 41 iterations under 10 ms. ilqr's model is the same function compiled
by ``ilqr.numba`` (its Jacobians differenced in Rust), by ILQR and by DDP.

ilqr: ``ilqr.solve`` with ``ilqr.constraints`` (the augmented Lagrangian
around ILQR, ``constraint_tol`` 1e-8), the median of 5 timed solves after one
untimed. IPOPT (CasADi, multiple shooting, exact Hessian, ``tol`` 1e-10,
``constr_viol_tol`` 1e-10, MUMPS, one thread) from the same controls and
their rollout. Both are judged by the largest violation of the constraints
at the rollout of their controls.
"""

from __future__ import annotations

import datetime
import json
import statistics
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
from convergence import chain_step, generic_nlp
from muscle import PROBLEM, STEP
from peers import ROOT, casadi_costs, cpu_model, git_state, rel, versions

import ilqr
from ilqr.constraints import StateBounds, hand, terminal_state

HERE = Path(__file__).resolve().parent
IPOPT = {"print_level": 0, "sb": "yes", "tol": 1e-10, "constr_viol_tol": 1e-10, "max_iter": 3000}
LENGTHS = np.array(ilqr.models.MuscleArm().params["length"])
N, NX, NU = PROBLEM.horizon, PROBLEM.n, PROBLEM.m


def hand_of(theta):
    """The hand (m) of joint angles ``theta``, numpy or CasADi."""
    lib = ca if isinstance(theta, (ca.SX, ca.MX)) else np
    p1, p12 = theta[0], theta[0] + theta[1]
    return [
        LENGTHS[0] * lib.cos(p1) + LENGTHS[1] * lib.cos(p12),
        LENGTHS[0] * lib.sin(p1) + LENGTHS[1] * lib.sin(p12),
    ]


GOAL = np.array(hand_of(np.array([1.0, 1.5])))


def cases() -> dict:
    """Each case: its ilqr problem, its IPOPT pieces and its violation."""
    inf = np.inf
    at_rest = ilqr.problems.muscle_arm_reach(Qf=np.zeros((NX, NX)))
    at_rest.constraints = [
        hand(at_rest, at=GOAL),
        terminal_state(np.zeros(NX), indices=[2, 3]),
        StateBounds([-inf] * 4 + [0.0] * 6, [inf] * 4 + [1.0] * 6),
    ]
    in_range = ilqr.problems.muscle_arm_reach()
    in_range.constraints = [
        StateBounds([0.0, 0.0] + [-inf] * 8, [np.pi, np.pi] + [inf] * 8),
        StateBounds([0.0, 0.0] + [-inf] * 8, [np.pi, np.pi] + [inf] * 8, knots="terminal"),
    ]

    def rest_violation(xs: np.ndarray) -> float:
        end = np.abs(np.array(hand_of(xs[-1, :2])) - GOAL).max()
        speed = np.abs(xs[-1, 2:4]).max()
        act = max(0.0, -xs[:-1, 4:].min(), xs[:-1, 4:].max() - 1.0)
        return max(end, speed, act)

    def range_violation(xs: np.ndarray) -> float:
        return max(0.0, -xs[:, :2].min(), xs[:, :2].max() - np.pi)

    return {
        "hand on the target, at rest (no terminal cost)": (at_rest, "rest", rest_violation),
        "joints in [0, π] (the paper's cost)": (in_range, "range", range_violation),
    }


def rollout(us: np.ndarray) -> np.ndarray:
    xs = [np.asarray(PROBLEM.x0, dtype=float)]
    for u in us:
        xs.append(np.array(STEP(xs[-1], u)).ravel())
    return np.array(xs)


def solve_ilqr(problem: ilqr.Problem, violation, roll=None) -> dict:
    """ilqr's solve of ``problem``: the median of 5 timed solves; the violation
    at the rollout (``roll``, default the muscle arm's) of its controls."""
    roll = roll or rollout
    ilqr.solve(problem)
    times, res = [], None
    for _ in range(5):
        t0 = time.perf_counter()
        res = ilqr.solve(problem)
        times.append(time.perf_counter() - t0)
    return {
        "status": res.status,
        "outer": res.outer_iterations,
        "iterations": res.nit,
        "cost": res.cost,
        "violation": violation(roll(res.u)),
        "reported": res.constraint_violation,
        "ms": 1e3 * statistics.median(times),
    }


def ipopt(
    nlp: dict, w0: np.ndarray, bounds: tuple[np.ndarray, np.ndarray], shape: tuple[int, int, int]
) -> tuple[dict, np.ndarray]:
    """IPOPT on the multiple-shooting ``nlp`` (``convergence.generic_nlp``'s, its
    constraints all equalities) from ``w0`` within ``bounds`` (lbx, ubx): its
    stats (status, iterations, time) and its controls (steps, m), clipped to
    their bounds (IPOPT's hold to its tolerance)."""
    n, m, steps = shape
    lbx, ubx = bounds
    ng = nlp["g"].shape[0]
    solver = ca.nlpsol("S", "ipopt", nlp, {"expand": True, "print_time": False, "ipopt": IPOPT})
    t0 = time.perf_counter()
    out = solver(x0=w0, lbx=lbx, ubx=ubx, lbg=np.zeros(ng), ubg=np.zeros(ng))
    seconds = time.perf_counter() - t0
    st = solver.stats()
    sol = np.array(out["x"]).ravel()
    controls = np.array([sol[i * (n + m) + n : (i + 1) * (n + m)] for i in range(steps)])
    lo_u, hi_u = lbx[n : n + m], ubx[n : n + m]
    stats = {
        "status": str(st["return_status"]),
        "iterations": st["iter_count"],
        "ms": seconds * 1e3,
    }
    return stats, np.clip(controls, lo_u, hi_u)


def with_terminal(nlp: dict, n: int, g) -> dict:
    """``nlp`` with the equalities ``g(x_N) = 0`` on its final state."""
    return {**nlp, "g": ca.vertcat(nlp["g"], g(nlp["x"][-n:]))}


def solve_ipopt(kind: str, violation, u0: np.ndarray) -> dict:
    running, terminal = casadi_costs(PROBLEM)
    if kind == "rest":
        none = ca.Function("phi", [ca.SX.sym("x", NX)], [0])
        nlp = generic_nlp(STEP, running, none, PROBLEM.x0, NX, NU, N)
        nlp = with_terminal(
            nlp, NX, lambda x: ca.vertcat(ca.vertcat(*hand_of(x[:2])) - ca.DM(GOAL), x[2:4])
        )
    else:
        nlp = generic_nlp(STEP, running, terminal, PROBLEM.x0, NX, NU, N)
    start = rollout(u0)
    w0 = np.concatenate([np.concatenate([start[i], u0[i]]) for i in range(N)] + [start[N]])
    lo_x, hi_x = np.full(NX, -np.inf), np.full(NX, np.inf)
    if kind == "rest":
        lo_x[4:], hi_x[4:] = 0.0, 1.0
    else:
        lo_x[:2], hi_x[:2] = 0.0, np.pi
    lbx = np.concatenate([np.concatenate([lo_x, np.zeros(NU)])] * N + [lo_x])
    ubx = np.concatenate([np.concatenate([hi_x, np.ones(NU)])] * N + [hi_x])
    if kind == "rest":
        # the state bounds on the path only, as ilqr's knots="path"
        lbx[-NX:], ubx[-NX:] = -np.inf, np.inf
    stats, controls = ipopt(nlp, w0, (lbx, ubx), (NX, NU, N))
    xs_roll = rollout(controls)
    total = sum(float(running(xs_roll[k], controls[k])) for k in range(N))
    if kind != "rest":
        total += float(terminal(xs_roll[N]))
    return {**stats, "cost": total, "violation": violation(xs_roll)}


# --------------------------------------------------------------------------
# ALTRO's cart-pole

CART, POLE, LENGTH, GRAVITY = 1.0, 0.2, 0.5, 9.81
CP_STEPS, CP_T = 100, 5.0
CP_DT = CP_T / CP_STEPS
UPRIGHT = np.array([0.0, np.pi, 0.0, 0.0])


def cartpole_xdot(x, u):
    """The cart-pole's ẋ in CasADi (``cartpole_xdot_numpy`` for numba)."""
    th, qd, thd = x[1], x[2], x[3]
    s, c = ca.sin(th), ca.cos(th)
    den = CART + POLE * s * s
    qdd = (u[0] + POLE * s * (LENGTH * thd * thd + GRAVITY * c)) / den
    thdd = (-u[0] * c - POLE * LENGTH * thd * thd * c * s - (CART + POLE) * GRAVITY * s) / (
        LENGTH * den
    )
    return ca.vertcat(qd, thd, qdd, thdd)


def cartpole_problem() -> ilqr.Problem:
    import ilqr.numba

    dynamics = ilqr.numba.ContinuousDynamics(cartpole_xdot_numpy, state_dim=4, control_dim=1)
    cost = ilqr.QuadraticCost(
        Q=1e-2 * np.eye(4), R=1e-1 * np.eye(1), Qf=100 * np.eye(4), x_target=UPRIGHT
    )
    p = ilqr.Problem(
        dynamics,
        cost,
        x0=np.zeros(4),
        horizon=CP_STEPS,
        dt=CP_DT,
        integrator="rk4",
        bounds=([-3.0], [3.0]),
        initial_control=0.0,
    )
    p.constraints = [terminal_state(UPRIGHT)]
    return p


def cartpole_xdot_numpy(x, u):
    """``cartpole_xdot`` in the numpy operations numba compiles."""
    th, qd, thd = x[1], x[2], x[3]
    s, c = np.sin(th), np.cos(th)
    den = CART + POLE * s * s
    qdd = (u[0] + POLE * s * (LENGTH * thd * thd + GRAVITY * c)) / den
    thdd = (-u[0] * c - POLE * LENGTH * thd * thd * c * s - (CART + POLE) * GRAVITY * s) / (
        LENGTH * den
    )
    return np.array([qd, thd, qdd, thdd])


def cartpole_rk4() -> ca.Function:
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 1)
    k1 = cartpole_xdot(x, u)
    k2 = cartpole_xdot(x + 0.5 * CP_DT * k1, u)
    k3 = cartpole_xdot(x + 0.5 * CP_DT * k2, u)
    k4 = cartpole_xdot(x + CP_DT * k3, u)
    return ca.Function("F", [x, u], [x + CP_DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


def cartpole_ipopt() -> dict:
    step = cartpole_rk4()
    n, m, steps = 4, 1, CP_STEPS
    x, u = ca.SX.sym("x", n), ca.SX.sym("u", m)
    d = x - ca.DM(UPRIGHT)
    run = ca.Function("l", [x, u], [CP_DT * 0.5 * (1e-2 * ca.dot(d, d) + 1e-1 * ca.dot(u, u))])
    term = ca.Function("phi", [x], [0.5 * 100 * ca.dot(d, d)])
    nlp = generic_nlp(step, run, term, np.zeros(n), n, m, steps)
    nlp = with_terminal(nlp, n, lambda xn: xn - ca.DM(UPRIGHT))
    w0 = np.zeros((n + m) * steps + n)  # u = 0: its rollout stays at rest
    free = np.full(n, np.inf)
    lbx = np.concatenate([np.concatenate([-free, [-3.0]])] * steps + [-free])
    stats, controls = ipopt(nlp, w0, (lbx, -lbx), (n, m, steps))
    xk, total = np.zeros(n), 0.0
    for uk in controls:
        total += float(run(xk, uk))
        xk = np.array(step(xk, uk)).ravel()
    total += float(term(xk))
    return {**stats, "cost": total, "violation": np.abs(xk - UPRIGHT).max()}


def cartpole_rows() -> list[str]:
    rows = []
    for method in ("ilqr", "ddp"):
        p = cartpole_problem()
        ilqr.solve(p, method=method)
        times, res = [], None
        for _ in range(5):
            t0 = time.perf_counter()
            res = ilqr.solve(p, method=method)
            times.append(time.perf_counter() - t0)
        rows.append(
            f"| cart-pole swing-up (ALTRO's) | ilqr ({method.upper()} inside) | {res.status} "
            f"| {res.outer_iterations} | {res.nit} | {res.cost:.8e} "
            f"| {np.abs(res.x[-1] - UPRIGHT).max():.1e} | {1e3 * statistics.median(times):.1f} ms |"
        )
    b = cartpole_ipopt()
    rows.append(
        f"| | IPOPT | {b['status']} | – | {b['iterations']} | {b['cost']:.8e} "
        f"| {b['violation']:.1e} | {b['ms']:.1f} ms |"
    )
    rows.append("| | ALTRO (published) | | | 41 | | | < 10 ms |")
    return rows


# --------------------------------------------------------------------------
# The 3-segment arm with its joint ranges

THREE = ROOT / "models" / "three_segment_arm.json"
THREE_HAND, THREE_R, THREE_THETA0 = (-0.2, 0.4), 0.01, [0.2, 0.5, 0.0]


def three_problem() -> tuple[ilqr.Problem, np.ndarray, np.ndarray]:
    model = ilqr.models.from_file(THREE)
    p = ilqr.problems.chain_reach(model, THREE_THETA0, hand=THREE_HAND, r=THREE_R)
    spec = json.loads(THREE.read_text())
    lo = np.array([r[0] for r in spec["joint_range"]])
    hi = np.array([r[1] for r in spec["joint_range"]])
    n = p.state_dim
    lower = np.concatenate([lo, np.full(n - 3, -np.inf)])
    upper = np.concatenate([hi, np.full(n - 3, np.inf)])
    p.constraints = [StateBounds(lower, upper), StateBounds(lower, upper, knots="terminal")]
    return p, lo, hi


def three_rows() -> list[str]:

    p, lo, hi = three_problem()
    dt, steps = p.dt, p.horizon
    step, lengths, n, m = chain_step(THREE, dt)
    x, u = ca.SX.sym("x", n), ca.SX.sym("u", m)
    phi, px, py = 0, 0, 0
    for j in range(3):
        phi = phi + x[j]
        px, py = px + lengths[j] * ca.cos(phi), py + lengths[j] * ca.sin(phi)
    run = ca.Function("l", [x, u], [dt * 0.5 * THREE_R * ca.dot(u, u)])
    term = ca.Function(
        "phi", [x], [0.5 * 100.0 * ((px - THREE_HAND[0]) ** 2 + (py - THREE_HAND[1]) ** 2)]
    )
    x0 = np.zeros(n)
    x0[:3] = THREE_THETA0
    u0 = np.full((steps, m), 0.1)

    def roll(us):
        xs = [x0]
        for uk in us:
            xs.append(np.array(step(xs[-1], uk)).ravel())
        return np.array(xs)

    def total(us):
        xs = roll(us)
        return sum(float(run(xs[k], us[k])) for k in range(steps)) + float(term(xs[-1]))

    def violation(xs):
        return max(0.0, (lo - xs[:, :3]).max(), (xs[:, :3] - hi).max())

    check = rel(p.rollout(u0).cost, total(u0))
    if check > 1e-9:
        return [f"| 3-segment arm | the models differ: {check:.1e} | | | | | | |"]
    a = solve_ilqr(p, violation, roll)
    nlp = generic_nlp(step, run, term, x0, n, m, steps)
    start = roll(u0)
    w0 = np.concatenate([np.concatenate([start[i], u0[i]]) for i in range(steps)] + [start[steps]])
    lo_x = np.concatenate([lo, np.full(n - 3, -np.inf)])
    hi_x = np.concatenate([hi, np.full(n - 3, np.inf)])
    lbx = np.concatenate([np.concatenate([lo_x, np.zeros(m)])] * steps + [lo_x])
    ubx = np.concatenate([np.concatenate([hi_x, np.ones(m)])] * steps + [hi_x])
    b, controls = ipopt(nlp, w0, (lbx, ubx), (n, m, steps))
    name = "3-segment arm (8 muscles): hand to (−0.2, 0.4) m, r = 0.01, joints in their ranges"
    return [
        f"| {name} | ilqr (ILQR inside) | {a['status']} | {a['outer']} | {a['iterations']} "
        f"| {a['cost']:.8e} | {a['violation']:.1e} | {a['ms']:.1f} ms |",
        f"| | IPOPT | {b['status']} | – | {b['iterations']} | {total(controls):.8e} "
        f"| {violation(roll(controls)):.1e} | {b['ms']:.1f} ms |",
    ]


def main() -> int:
    u0 = np.full((N, NU), 0.1)
    lines = [
        "# Constrained muscle-arm reaches against IPOPT",
        "",
        f"{datetime.date.today()} · {git_state()} · {cpu_model()} · {versions()}",
        "",
        "Written by `benches/peers/constrained.py` (`run.sh --constrained`); see its docstring.",
        "",
        "| problem | solver | status | outer | iterations | cost | violation | time |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, (problem, kind, violation) in cases().items():
        # the CasADi model against ilqr's: the cost of the start's rollout
        running, terminal = casadi_costs(PROBLEM)
        start = rollout(u0)
        theirs = sum(float(running(start[k], u0[k])) for k in range(N))
        if kind != "rest":
            theirs += float(terminal(start[N]))
        check = rel(problem.rollout(u0).cost, theirs)
        if check > 1e-9:
            lines.append(f"| {name} | the models differ: {check:.1e} | | | | | | |")
            continue
        a = solve_ilqr(problem, violation)
        b = solve_ipopt(kind, violation, u0)
        lines.append(
            f"| {name} | ilqr (ILQR inside) | {a['status']} | {a['outer']} | {a['iterations']} "
            f"| {a['cost']:.8e} | {a['violation']:.1e} | {a['ms']:.1f} ms |"
        )
        lines.append(
            f"| | IPOPT | {b['status']} | – | {b['iterations']} | {b['cost']:.8e} "
            f"| {b['violation']:.1e} | {b['ms']:.1f} ms |"
        )
        print(lines[-2], lines[-1], sep="\n", flush=True)
    for row in three_rows() + cartpole_rows():
        lines.append(row)
        print(row, flush=True)
    (HERE / "CONSTRAINED.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
