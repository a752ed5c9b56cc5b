"""Shortened in-process runs of the robot scenarios (panda_table, ur5_table) against the issue's targets.

Each run: the force rises on a cycloid to 20 N over 0.1 s, the tool tip holds for 0.1 s and then traces
0.2 m on the table in 0.5 s (the packaged scenarios: 0.2 s and 1.0 s), at a fixed tool orientation.
Window: t >= 0.1 s (after the force rise; there is no initial step, the desired motion starts at the
measured pose). Targets: position error <= 1 mm, orientation error <= 0.1 deg, force error <= 0.5 N,
|g| <= 1e-6 m, no torque spike at segment boundaries (the largest per-sample torque change next to a
boundary no larger than twice the largest elsewhere).
"""

from __future__ import annotations

import numpy as np
import pytest

from flexjoint_core.simulation import simulate
from flexjoint_core.tracking_metrics import tracking_summary

SHORT = {
    "flexjoint_plant": {"duration_s": 0.8},
    "flexjoint_trajectory": {"trajectory.motion.segment_durations_s": [0.1, 0.5]},
}
WINDOW_S = 0.1


@pytest.fixture(scope="module", params=["panda_table", "ur5_table"])
def run(request):
    return simulate(request.param, SHORT)


def test_targets_after_the_force_rise(run):
    s = tracking_summary(run, WINDOW_S)
    print(run.meta["scenario"], *s.lines(), sep="\n")
    assert s.position_error_m <= 1e-3
    assert s.orientation_error_deg <= 0.1
    assert s.force_error_n <= 0.5
    assert s.constraint_violation_m <= 1e-6
    assert s.torque_step_at_boundaries_nm <= 2.0 * s.torque_step_elsewhere_nm
    assert max(s.iteration_histogram) <= 6  # eq (29); the paper reports at most 3 at h = 1 ms for its 3R


def test_the_task_was_carried_out(run):
    """Not a trivial pass: the tool tip moved 0.2 m, the force reached 20 N, the orientation and the
    redundant joint (Panda) were held."""
    kinds = np.array(run.meta["task_rows"])
    plane = run.y[:, kinds == "plane"]
    assert np.linalg.norm(plane[-1] - plane[0]) == pytest.approx(0.2, abs=1e-3)
    assert run.contact_force[-1, 0] == pytest.approx(20.0, abs=0.5)
    assert np.abs(run.y[:, kinds == "orientation"]).max() < np.radians(0.1)
    if "joints" in kinds:
        joint = run.y[:, kinds == "joints"]
        assert np.abs(joint - joint[0]).max() < 1e-3
    assert np.all(np.isfinite(run.torque)) and np.abs(run.torque).max() > 1.0


SURFACES = {
    # the table rising at 2 cm/s: the robot starts riding it (assembly.initial_state)
    "moving_plane": {"constraint.type": "moving_plane", "constraint.offset_rate_m_s": -0.02},
    # a horizontal cylinder along x under the tool (radius: through the initial tool tip, 0.42 m)
    "cylinder": {
        "constraint.type": "cylinder",
        "constraint.center_m": [0.6, 0.1, -0.3],
        "constraint.axis": [1.0, 0.0, 0.0],
    },
    # a sphere under the tool; the plane coordinates stay (x, y) of the tool tip
    "sphere": {"constraint.type": "sphere", "constraint.center_m": [0.6, 0.1, -0.3]},
}


@pytest.mark.parametrize("surface", sorted(SURFACES))
def test_ur5_on_other_surfaces_from_the_params_file(surface):
    common = SURFACES[surface]
    run = simulate(
        "ur5_table",
        {
            "flexjoint_plant": common | {"duration_s": 0.5},
            "flexjoint_controller": common,
            "flexjoint_trajectory": {"trajectory.motion.segment_durations_s": [0.1, 0.3]},
        },
    )
    s = tracking_summary(run, WINDOW_S)
    assert s.constraint_violation_m <= 1e-6, s
    assert s.position_error_m <= 1e-3 and s.orientation_error_deg <= 0.1 and s.force_error_n <= 0.5, s
    kinds = np.array(run.meta["task_rows"])
    plane = run.y[:, kinds == "plane"]
    assert np.linalg.norm(plane[-1] - plane[0]) == pytest.approx(0.2, abs=1e-3)  # it did move along
