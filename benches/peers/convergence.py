"""The convergence suite against IPOPT: the reference column of issue 27.

Every case of ``examples/convergence.rs`` (run with ``--json``: one object per
ILQR and DDP solve, with its start) is solved again by IPOPT through CasADi
from the same controls: multiple shooting (states and controls as variables,
the dynamics as equality constraints, the state guess the rollout of the start,
so that the start is feasible), the exact Hessian of the Lagrangian, muscle
controls in [0, 1] by its barrier, ``tol`` 1e-10, at most 3000 iterations, one
thread (MUMPS).  Run through ``run.sh --convergence``; writes
``benches/peers/CONVERGENCE.md``.

Each CasADi model is rebuilt from the numbers ilqr uses and checked twice
against ilqr before it is timed: the cost of the start's rollout and the cost
of ilqr's final controls (both within 1e-9, relative); a case whose check fails
is reported as such and not solved.

* the muscle arm: ``muscle.py``'s model (docs/models.md, section 3);
* the hand reaches (the 3-segment arm, the paper arm): built here from their
  model files (``models/three_segment_arm.json``, ``models/paper_arm.json``) by the
  formulas of docs/models.md, section 7 (mass matrix ``Tᵀ H T``, the paper's
  moment arms, length maps and tension curves, eq. 30's activation, explicit
  Euler), with the hand cost ``dt ½ r |u|²`` and ``½ w_h |p(θ_N) − p*|²``;
* the random smooth systems: ``x' = A x + B tanh(C x + D u)`` from the
  matrices the example prints;
* the pendulum and the torque arm have no IPOPT entry: ``peers.py``'s models of
  them are its benchmark variants, not the paper's.
"""

from __future__ import annotations

import argparse
import datetime
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
from peers import (
    ROOT,
    Problem,
    casadi_nlp,
    cpu_model,
    git_state,
    rel,
    versions,
)

HERE = Path(__file__).resolve().parent
EXAMPLE = ROOT / "target" / "release" / "examples" / "convergence"
CHECK_TOL = 1e-9
IPOPT = {"print_level": 0, "sb": "yes", "tol": 1e-10, "max_iter": 3000}


# --------------------------------------------------------------------------
# The 3-segment arm from its model file (docs/models.md, section 7)


def chain_step(path: Path, dt: float) -> tuple[ca.Function, list[float], int, int]:
    """Explicit Euler step of a muscle-driven chain with the paper's curves,
    its segment lengths, and n, m."""
    from muscle import T_ACT, T_DEACT, tension

    spec = json.loads(path.read_text())
    seg = spec["segments"]
    k = len(seg)
    mass = [s["mass"] for s in seg]
    length = [s["length"] for s in seg]
    com = [s["com"] for s in seg]
    inertia = [s["inertia"] for s in seg]
    visc = np.array(spec.get("viscosity", np.zeros((k, k))))
    lo = np.array([r[0] for r in spec["joint_range"]])
    hi = np.array([r[1] for r in spec["joint_range"]])
    tension_per_cm2 = spec.get("specific_tension", 31.8)
    muscles = spec["muscles"]
    nm = len(muscles)
    n = 2 * k + nm

    def arm(a, th, cos=np.cos):
        r = a["a"]
        if a.get("c"):
            r = r + a.get("b", 0.0) * cos(a["c"] * th)
        return r

    def excursion(a, th, sin=np.sin):
        e = a["a"] * th
        if a.get("c"):
            e = e + (a.get("b", 0.0) / a["c"]) * sin(a["c"] * th)
        return e

    def lever(i):
        return [(ma["joint"], ma) for ma in muscles[i]["moment_arms"]]

    # l = l_min + s (L(θ) − L(θ_lo)), s = (l_max − l_min) / (L(θ_hi) − L(θ_lo))
    slope, e_lo = [], []
    for i, mu in enumerate(muscles):
        lo_e = sum(excursion(a, lo[j]) for j, a in lever(i))
        hi_e = sum(excursion(a, hi[j]) for j, a in lever(i))
        slope.append((mu["length_at_max"] - mu["length_at_min"]) / (hi_e - lo_e))
        e_lo.append(lo_e)

    def ell(i, p):
        return length[p] if p < i else com[i]

    w_mat = [
        [sum(mass[i] * ell(i, p) * ell(i, q) for i in range(max(p, q), k)) for q in range(k)]
        for p in range(k)
    ]
    x = ca.SX.sym("x", n)
    u = ca.SX.sym("u", nm)
    th, w, act = x[0:k], x[k : 2 * k], x[2 * k :]
    phi = [sum(th[j] for j in range(p + 1)) for p in range(k)]
    phid = [sum(w[j] for j in range(p + 1)) for p in range(k)]
    h = ca.SX(k, k)
    for p in range(k):
        for q in range(k):
            h[p, q] = w_mat[p][q] * ca.cos(phi[p] - phi[q])
        h[p, p] += inertia[p] - mass[p] * com[p] ** 2
    t = ca.DM(np.tril(np.ones((k, k))))
    c = ca.vertcat(
        *[
            sum(w_mat[p][q] * ca.sin(phi[p] - phi[q]) * phid[q] ** 2 for q in range(k))
            for p in range(k)
        ]
    )
    tau = [0] * k
    for i, mu in enumerate(muscles):
        force_max = tension_per_cm2 * mu["pcsa"]
        arms = {j: arm(a, th[j], ca.cos) for j, a in lever(i)}
        lnorm = mu["length_at_min"] + slope[i] * (
            sum(excursion(a, th[j], ca.sin) for j, a in lever(i)) - e_lo[i]
        )
        v = slope[i] * sum(arms[j] * w[j] for j in arms)
        force = force_max * tension(act[i], lnorm, v)
        for j in arms:
            tau[j] = tau[j] + arms[j] * force
    rhs = ca.vertcat(*tau) - ca.DM(visc) @ w - t.T @ c
    acc = ca.solve(t.T @ h @ t, rhs)
    tc = ca.if_else(u > act, T_DEACT + u * (T_ACT - T_DEACT), T_DEACT)
    xdot = ca.vertcat(w, acc, (u - act) / tc)
    return ca.Function("F", [x, u], [x + dt * xdot]), length, n, nm


def hand_problem(
    case: dict,
) -> tuple[dict, ca.Function, ca.Function, ca.Function, np.ndarray, int, int, int]:
    """A hand reach of a model file: NLP, step, running and terminal cost, x0, n, m, N."""
    dt, horizon, r, w_h = 0.01, 50, 1e-4, 100.0
    step, lengths, n, m = chain_step(ROOT / case["model"], dt)
    k = len(lengths)
    x, u = ca.SX.sym("x", n), ca.SX.sym("u", m)
    phi, px, py = 0, 0, 0
    for j in range(k):
        phi = phi + x[j]
        px, py = px + lengths[j] * ca.cos(phi), py + lengths[j] * ca.sin(phi)
    target = case["hand"]
    run = ca.Function("l", [x, u], [dt * 0.5 * r * ca.dot(u, u)])
    term = ca.Function("phi", [x], [0.5 * w_h * ((px - target[0]) ** 2 + (py - target[1]) ** 2)])
    x0 = np.zeros(n)
    x0[:k] = case["theta0"]
    return generic_nlp(step, run, term, x0, n, m, horizon), step, run, term, x0, n, m, horizon


def generic_nlp(step, run, term, x0, n, m, horizon) -> dict:
    xs = [ca.SX.sym(f"x{i}", n) for i in range(horizon + 1)]
    us = [ca.SX.sym(f"u{i}", m) for i in range(horizon)]
    w, g, cost = [], [xs[0] - ca.DM(x0)], 0
    for i in range(horizon):
        w += [xs[i], us[i]]
        cost += run(xs[i], us[i])
        g.append(xs[i + 1] - step(xs[i], us[i]))
    w.append(xs[horizon])
    cost += term(xs[horizon])
    return {"x": ca.vertcat(*w), "f": cost, "g": ca.vertcat(*g)}


def smooth_problem(case: dict) -> Problem:
    n, m = case["n"], case["m"]
    return Problem(
        name=case["case"],
        kind="smooth",
        n=n,
        m=m,
        horizon=case["horizon"],
        dt=case["dt"],
        x0=np.array(case["x0"]),
        q=np.array(case["q"]).reshape(n, n),
        r=np.array(case["r"]).reshape(m, m),
        qf=np.array(case["qf"]).reshape(n, n),
        target=np.array(case["target"]),
        params={k: np.array(case[k]) for k in "abcd"},
    )


def smooth_step(p: Problem) -> ca.Function:
    n, m = p.n, p.m
    a, b = p.params["a"].reshape(n, n), p.params["b"].reshape(n, m)
    c, d = p.params["c"].reshape(m, n), p.params["d"].reshape(m, m)
    x, u = ca.SX.sym("x", n), ca.SX.sym("u", m)
    return ca.Function(
        "F", [x, u], [ca.DM(a) @ x + ca.DM(b) @ ca.tanh(ca.DM(c) @ x + ca.DM(d) @ u)]
    )


# --------------------------------------------------------------------------
# One case


def build(case: dict):
    """(nlp, step, run, term, x0, n, m, N, bounded) for a case, or None."""
    name = case["case"]
    if name.startswith("muscle arm"):
        import muscle

        nlp, step, run, term = casadi_nlp(muscle.PROBLEM, muscle.STEP)
        p = muscle.PROBLEM
        return nlp, step, run, term, p.x0, p.n, p.m, p.horizon, True
    if "hand to" in name:
        return (*hand_problem(case), True)
    if name.startswith("random smooth"):
        p = smooth_problem(case)
        step = smooth_step(p)
        nlp, step, run, term = casadi_nlp(p, step)
        return nlp, step, run, term, p.x0, p.n, p.m, p.horizon, False
    return None


def total(step, run, term, x0, us, m) -> float:
    us = np.asarray(us).reshape(-1, m)
    x, cost = np.asarray(x0, dtype=float), 0.0
    for u in us:
        cost += float(run(x, u))
        x = np.array(step(x, u)).ravel()
    return cost + float(term(x))


def solve_ipopt(case: dict, built) -> dict:
    nlp, step, run, term, x0, n, m, horizon, bounded = built
    first = total(step, run, term, x0, case["u0"], m)
    last = total(step, run, term, x0, case["u"], m)
    check = max(rel(first, case["initial_cost"]), rel(last, case["cost"]))
    if check > CHECK_TOL:
        return {"check": check}
    u0 = np.asarray(case["u0"]).reshape(horizon, m)
    xs = [np.asarray(x0, dtype=float)]
    for u in u0:
        xs.append(np.array(step(xs[-1], u)).ravel())
    w0 = np.concatenate([np.concatenate([xs[i], u0[i]]) for i in range(horizon)] + [xs[horizon]])
    free = np.full(n, np.inf)
    ulo, uhi = (np.zeros(m), np.ones(m)) if bounded else (np.full(m, -np.inf), np.full(m, np.inf))
    lbx = np.concatenate([np.concatenate([-free, ulo])] * horizon + [-free])
    ubx = np.concatenate([np.concatenate([free, uhi])] * horizon + [free])
    ng = n * (horizon + 1)
    solver = ca.nlpsol("S", "ipopt", nlp, {"expand": True, "print_time": False, "ipopt": IPOPT})
    t0 = time.perf_counter()
    out = solver(x0=w0, lbx=lbx, ubx=ubx, lbg=np.zeros(ng), ubg=np.zeros(ng))
    seconds = time.perf_counter() - t0
    st = solver.stats()
    w = np.array(out["x"]).ravel()
    us = np.concatenate([w[i * (n + m) + n : (i + 1) * (n + m)] for i in range(horizon)])
    return {
        "check": check,
        "iterations": st["iter_count"],
        "status": str(st["return_status"]),
        # the cost of the rollout of its controls (its objective, once feasible)
        "cost": total(step, run, term, x0, us, m),
        "ms": seconds * 1e3,
    }


# --------------------------------------------------------------------------
# Report


def cell(r: dict | None) -> str:
    if r is None:
        return "—"
    return f"{r['iterations']}, {r['status']}, {r['cost']:.10e}, {r['ms']:.1f} ms"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--no-write", action="store_true", help="print only")
    ap.add_argument("--only", default="", help="the cases whose name contains this")
    args = ap.parse_args()
    if not EXAMPLE.exists():
        sys.exit(f"{EXAMPLE} is missing: cargo build --release --example convergence")
    started = datetime.datetime.now(datetime.timezone.utc)
    out = subprocess.run([str(EXAMPLE), "--json"], check=True, capture_output=True, text=True)
    rows: dict[str, dict] = {}
    for line in out.stdout.splitlines():
        d = json.loads(line)
        if args.only in d["case"]:
            rows.setdefault(d["case"], {"case": d})[d["method"]] = d
    table = [
        "| case | ILQR: iterations, status, cost, time | DDP "
        "| IPOPT (exact Hessian, multiple shooting) | IPOPT / ILQR time |",
        "|---|---|---|---|---|",
    ]
    smooth: dict[str, list] = {"ilqr": [], "ddp": [], "ipopt": []}
    for name, r in rows.items():
        built = build(r["ilqr"])
        ipopt = None if built is None else solve_ipopt(r["ilqr"], built)
        if ipopt is not None and "iterations" not in ipopt:
            print(
                f"{name}: the CasADi model differs from ilqr's ({ipopt['check']:.1e})",
                file=sys.stderr,
            )
            ipopt = None
        ours = {
            k: {
                "iterations": r[k]["iterations"],
                "status": r[k]["status"],
                "cost": r[k]["cost"],
                "ms": r[k]["ms"],
            }
            for k in ("ilqr", "ddp")
        }
        print(
            f"{name}: ilqr {cell(ours['ilqr'])}; ddp {cell(ours['ddp'])}; ipopt {cell(ipopt)}",
            file=sys.stderr,
        )
        if name.startswith("random smooth"):
            smooth["ilqr"].append(ours["ilqr"])
            smooth["ddp"].append(ours["ddp"])
            smooth["ipopt"].append(ipopt)
            continue
        ratio = "—" if ipopt is None else f"{ipopt['ms'] / ours['ilqr']['ms']:.1f}×"
        table.append(
            f"| {name} | {cell(ours['ilqr'])} | {cell(ours['ddp'])} | {cell(ipopt)} | {ratio} |"
        )

    def summary(runs: list) -> str:
        ok = [
            x
            for x in runs
            if x is not None
            and (x["status"].startswith("converged") or x["status"] == "Solve_Succeeded")
        ]
        bad = len(runs) - len(ok)
        its = [x["iterations"] for x in ok]
        ms = sum(x["ms"] for x in runs if x is not None)
        med = statistics.median(its) if its else float("nan")
        worst = max(its, default=0)
        return (
            f"{len(ok)} of {len(runs)} converged (iterations median {med:g}, max {worst}); "
            f"{bad} not; {ms:.0f} ms in all"
        )

    if smooth["ilqr"]:
        table.append(
            f"| {len(smooth['ilqr'])} random smooth systems | {summary(smooth['ilqr'])} "
            f"| {summary(smooth['ddp'])} | {summary(smooth['ipopt'])} | — |"
        )
    header = (
        f"# The convergence suite against IPOPT (issue 27)\n\n"
        f"`benches/peers/run.sh --convergence`, {started:%Y-%m-%d %H:%M} UTC, {cpu_model()}; "
        f"{git_state()}; {versions()}. ILQR and DDP: `examples/convergence.rs` (default options "
        f"but `max_iter` 3000); IPOPT: `benches/peers/convergence.py` (multiple shooting, exact "
        f"Hessian, `tol` 1e-10, from the same controls, the states their rollout). Every IPOPT "
        f"model was checked against ilqr's cost of the start and of ilqr's result (within "
        f"{CHECK_TOL:g}). Times: one solve each, ILQR's and DDP's in Rust, IPOPT's its solver "
        f"call (the CasADi graph built and expanded before).\n"
    )
    text = header + "\n" + "\n".join(table) + "\n"
    print(text)
    if not args.no_write:
        (HERE / "CONVERGENCE.md").write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
