"""examples/inverse_optimal_control.py: L-BFGS-B on ilqr.vjp's gradients
recovers the muscle arm's three cost weights and forearm mass, and the
3-segment arm's hand-cost weights and forearm mass, from 10 noisy recorded
trials of a reach."""

from __future__ import annotations

import importlib.util
import pathlib
import sys
import types

import numpy as np
import pytest

pytest.importorskip("scipy")

EXAMPLE = pathlib.Path(__file__).resolve().parents[2] / "examples" / "inverse_optimal_control.py"


def load_example() -> types.ModuleType:
    spec = importlib.util.spec_from_file_location("inverse_optimal_control", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look themselves up there
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", ["muscle", "chain"])
def test_the_weights_and_mass_are_recovered_within_2_percent(name: str) -> None:
    ioc = load_example()
    case = ioc.CASES[name]
    # the start is 15-50 % off every value
    assert np.all(np.abs(case.start / case.truth - 1) > 0.1)
    fit = ioc.fit(case, seed=0)
    errors = np.abs(fit.found / case.truth - 1)
    assert np.all(errors < 0.02), errors
    # the fitted reach is as far from the trials as the noise puts them
    assert 0.009 < fit.rms < 0.011, fit.rms
    # the Cramer-Rao bound (an unbiased fit's spread) is under 1 % here
    bound = ioc.cramer_rao(case)
    assert np.all((bound > 0.0) & (bound < 0.01)), bound
