"""ilqr.dask.solve_many on a LocalCluster of 2 worker processes: the batch
gives exactly what ilqr.solve_many gives on the same inputs, in order, for
many starts of one problem and for a sweep of problems; exceptions of the
workers reach the caller as themselves; `import ilqr` does not import Dask,
and ilqr.dask without it names the extra to install."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import ilqr

distributed = pytest.importorskip("distributed")
ilqr_dask = pytest.importorskip("ilqr.dask")


@pytest.fixture(scope="module")
def client():
    # real processes, since pickling is the point; no dashboard (it would
    # need bokeh); closed by the context managers, before the interpreter
    # exits, so that no warning of an unclosed cluster comes at shutdown
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    with cluster, distributed.Client(cluster) as c:
        yield c


def same(a: ilqr.OptimizeResult, b: ilqr.OptimizeResult) -> None:
    for key in ("x", "u", "K", "k", "cost_history"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    for key in ("cost", "nit", "status", "gradient_norm", "nfev", "njev", "nhev"):
        assert a[key] == b[key], key


def same_batch(a: ilqr.MultiStartResult, b: ilqr.MultiStartResult) -> None:
    assert len(a) == len(b)
    for ra, rb in zip(a, b):
        same(ra, rb)
    assert a.best_index == b.best_index
    np.testing.assert_array_equal(a.costs, b.costs)


def test_many_starts_equal_solve_many_in_every_chunking(client):
    p = ilqr.problems.muscle_arm_reach()
    starts = ilqr.random_initial_controls(p, 6, seed=7)
    local = ilqr.solve_many(p, starts, max_iter=60)
    for chunk_size in (None, 1, 4, 6):
        batch = ilqr_dask.solve_many(client, p, starts, chunk_size=chunk_size, max_iter=60)
        same_batch(batch, local)
        assert batch.time > 0
    # a list of arrays, another method and an option, 2 threads per task
    batch = ilqr_dask.solve_many(
        client, p, list(starts[:3]), method="ddp", max_iter=20, threads=2, mu_init=1e-3
    )
    same_batch(batch, ilqr.solve_many(p, starts[:3], method="ddp", max_iter=20, mu_init=1e-3))


def test_a_sweep_of_problems_equals_solve_many(client):
    problems = [ilqr.problems.torque_arm_reach(R=[r, r]) for r in (1e-5, 1e-4, 1e-3, 1e-2)]
    same_batch(ilqr_dask.solve_many(client, problems, chunk_size=3), ilqr.solve_many(problems))
    u = [None, np.full((50, 2), 0.5), None, np.full((50, 2), -0.5)]
    same_batch(
        ilqr_dask.solve_many(client, problems, u, chunk_size=1), ilqr.solve_many(problems, u)
    )
    assert len(ilqr_dask.solve_many(client, problems[:0])) == 0


class Boom(Exception):
    pass


def test_exceptions_reach_the_caller_as_themselves(client):
    p = ilqr.problems.muscle_arm_reach(horizon=10)
    starts = list(ilqr.random_initial_controls(p, 5, seed=0))
    # checked on the client: arguments, options, problems
    with pytest.raises(TypeError, match="u_inits"):
        ilqr_dask.solve_many(client, p)
    with pytest.raises(TypeError, match="mu_nope"):
        ilqr_dask.solve_many(client, p, starts, mu_nope=1.0)
    with pytest.raises(ValueError, match="chunk_size"):
        ilqr_dask.solve_many(client, p, starts, chunk_size=0)
    # raised in a task: a bad start, named within its chunk (jobs 2..3)
    bad = starts[:3] + [starts[3][:-1], starts[4]]
    with pytest.raises(ValueError, match=r"u_inits\[1\].*\(10, 6\)") as info:
        ilqr_dask.solve_many(client, p, bad, chunk_size=2)
    if sys.version_info >= (3, 11):
        assert "jobs 2..3" in info.value.__notes__[0]
    # two failing chunks: the first one's exception, whichever finished first
    bad = [starts[0], starts[1][:-2], starts[2], starts[3], starts[4][:-1]]
    with pytest.raises(ValueError, match=r"u_inits\[1\].*\(8, 6\)"):
        ilqr_dask.solve_many(client, p, bad, chunk_size=2)

    # an exception of a Python callable (a closure: Dask pickles it by value)
    def f(x, u):
        if u[0] > 1e3:
            raise Boom("from the dynamics")
        return np.array([x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]])

    q = ilqr.Problem(
        ilqr.DiscreteDynamics(f, 2, 1),
        ilqr.QuadraticCost(Q=[0.0, 0.0], R=[1e-2], Qf=[1.0, 1.0], x_target=[1.0, 0.0]),
        x0=[0.0, 0.0],
        horizon=10,
    )
    with pytest.raises(Boom, match="from the dynamics"):
        ilqr_dask.solve_many(client, q, np.full((4, 10, 1), 2e3), chunk_size=1)
    # the cluster is still usable, and the closure's problem solves there
    u = np.zeros((2, 10, 1))
    same_batch(ilqr_dask.solve_many(client, q, u, max_iter=3), ilqr.solve_many(q, u, max_iter=3))


def test_import_ilqr_does_not_import_dask():
    code = "import sys, ilqr; print(sorted({'dask', 'distributed'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    # without distributed, ilqr.dask names the extra
    code = "import sys; sys.modules['distributed'] = None; import ilqr.dask"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode != 0 and "ImportError" in out.stderr
    assert "pip install 'ilqr[dask]'" in out.stderr
