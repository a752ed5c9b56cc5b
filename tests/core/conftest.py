"""Shared test helpers of the core tests."""

import numpy as np
import pytest

from flexjoint_core.closed_loop import run_closed_loop as core_closed_loop
from flexjoint_core.sampled_plant import SampledPlant


def _run_closed_loop(plant: SampledPlant, controller, steps: int) -> dict[str, np.ndarray]:
    """The core's closed loop (flexjoint_core.closed_loop, simulate()'s order), refused unless it completes.

    Returns per-sample theta, psi, torque, lam (measured), y (as the controller computed it) and gap (|g| of
    the plant).
    """
    run = core_closed_loop(plant, controller, steps)
    assert run.status == "ok", f"{run.status} at step {run.failure_step}: {run.message}"
    assert run.constraint_violation_m is not None
    return {
        "theta": run.theta,
        "psi": run.psi,
        "torque": run.torque,
        "lam": run.contact_force,
        "y": run.y,
        "gap": run.constraint_violation_m,
    }


@pytest.fixture(scope="session")
def run_closed_loop():
    """The closed loop of a controller (reset/step) and a SampledPlant, as a function."""
    return _run_closed_loop
