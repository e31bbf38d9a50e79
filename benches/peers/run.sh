#!/usr/bin/env bash
# Peer comparison: ilqr vs Crocoddyl 3.2.1 (FDDP/DDP) and CasADi (IPOPT, fatrop),
# all in one sitting. Writes benches/peers/RESULTS.md.
#
#   benches/peers/run.sh [--repeats R] [--rounds K] [--only PROBLEM ...] [--no-write]
#   benches/peers/run.sh --muscle [--starts R] [--no-single-shooting] [--no-write]
#
#   benches/peers/run.sh --trajax [--repeat R] [--no-numba] [--no-write]
#   benches/peers/run.sh --convergence [--only CASE] [--no-write]
#
# The second form runs muscle.py instead: the muscle arm's iterations and minima
# against IPOPT and Crocoddyl's box DDP (writes benches/peers/MUSCLE.md). The third
# runs python_models.py: ilqr's Python models (callables, ilqr.numba, ilqr.jax) against
# trajax's jit-compiled iLQR (writes benches/peers/TRAJAX.md), in an environment of
# its own (TRAJAX_VENV, default benches/peers/.venv-trajax) with JAX, numba, trajax
# (TRAJAX_SRC: a pip requirement or a path, default the GitHub repository) and this
# ilqr, built in release. The fourth runs convergence.py: the convergence suite
# (examples/convergence.rs) against IPOPT from the same starts (writes
# benches/peers/CONVERGENCE.md).
#
# Environment: PYTHON (default python3.11, else python3), JOBS (cargo -j, default 2).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="$here/.venv"
python="${PYTHON:-$(command -v python3.11 || command -v python3)}"

# pip's default pairing crocoddyl 3.2.1 + pin/libpinocchio 4.1.0 silently returns wrong
# forward dynamics for models with gravity: pin 4.0.0 explicitly.
packages=(crocoddyl==3.2.1 pin==4.0.0 libpinocchio==4.0.0 casadi numpy ruff "maturin>=1.9.4,<2" "numba>=0.60")

if [[ "${1:-}" == "--trajax" ]]; then
    shift
    tvenv="${TRAJAX_VENV:-$here/.venv-trajax}"
    if [[ ! -x "$tvenv/bin/python" ]]; then
        "$python" -m venv "$tvenv"
    fi
    "$tvenv/bin/python" -m pip install --quiet --disable-pip-version-check \
        jax numba numpy ruff "maturin>=1.9.4,<2" "${TRAJAX_SRC:-git+https://github.com/google/trajax}"
    "$tvenv/bin/ruff" check "$here"
    # this ilqr, built in release (cargo's own target directory for the wheel)
    CARGO_BUILD_JOBS="${JOBS:-2}" CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target-py}" \
        "$tvenv/bin/python" -m pip install --quiet --disable-pip-version-check \
        --no-build-isolation "$root"
    export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
    exec "$tvenv/bin/python" "$here/python_models.py" "$@"
fi

if [[ ! -x "$venv/bin/python" ]]; then
    "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "${packages[@]}"
"$venv/bin/python" -c 'import crocoddyl, pinocchio, casadi
print("crocoddyl", crocoddyl.__version__, "pinocchio", pinocchio.__version__,
      "casadi", casadi.__version__, "fatrop:", casadi.has_nlpsol("fatrop"))'
"$venv/bin/ruff" check "$here"

(cd "$root" && cargo build --release -j"${JOBS:-2}" --example peer_timings --example muscle_convergence \
    --example convergence)

# Single-threaded peers, as ilqr is (MUMPS/BLAS/OpenMP).
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
if [[ "${1:-}" == "--muscle" ]]; then
    shift
    exec "$venv/bin/python" "$here/muscle.py" "$@"
fi
if [[ "${1:-}" == "--constrained" ]]; then
    shift
    # this ilqr in the peers' environment, built in release (its own target directory)
    CARGO_BUILD_JOBS="${JOBS:-2}" CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target-py}" \
        "$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
        --no-build-isolation "$root"
    exec "$venv/bin/python" "$here/constrained.py" "$@"
fi
if [[ "${1:-}" == "--convergence" ]]; then
    shift
    exec "$venv/bin/python" "$here/convergence.py" "$@"
fi
exec "$venv/bin/python" "$here/peers.py" "$@"
