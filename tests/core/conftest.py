"""Shared test helpers of the core tests."""

import numpy as np
import pytest

from flexjoint_core.sampled_plant import SampledPlant


def _run_closed_loop(plant: SampledPlant, controller, steps: int) -> dict[str, np.ndarray]:
    """Sample k: state and lambda_k to the controller, T_{k+1} held over [t_k, t_k+1] (simulate()'s order).

    A test stand-in until the core has its own loop over a SampledPlant. Returns per-sample theta, psi,
    torque, lam (measured), y (as the controller computed it) and gap (|g| of the plant).
    """
    out = {
        k: np.zeros((steps, plant.n if k in ("theta", "psi", "torque") else plant.m))
        for k in ("theta", "psi", "torque", "lam")
    }
    out["y"] = np.zeros((steps, plant.n - plant.m))
    out["gap"] = np.zeros(steps)
    s = plant.state
    controller.reset(s.t_s, s.theta, s.theta_dot, plant.contact_force())
    for k in range(steps):
        s = plant.state
        lam = plant.contact_force()
        res = controller.step(k, s.t_s, s.theta, s.theta_dot, s.psi, s.psi_dot, lam)
        out["theta"][k], out["psi"][k], out["torque"][k], out["lam"][k] = s.theta, s.psi, res.torque, lam
        out["y"][k] = res.y
        out["gap"][k] = plant.constraint_violation()
        if k + 1 < steps:
            plant.hold(res.torque)
    return out


@pytest.fixture(scope="session")
def run_closed_loop():
    """The closed loop of a controller (reset/step) and a SampledPlant, as a function."""
    return _run_closed_loop
