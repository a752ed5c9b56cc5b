"""scripts/check_contact_independently.py: its URDF kinematics (xml + numpy, no Pinocchio) give the end point
Pinocchio's robot model gives, at random poses of the Panda (fingers locked), the UR5 and the paper's 3R."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from flexjoint_core.robot_files import resolve_robot_file
from flexjoint_core.simulation import build_scenario

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "check_contact_independently.py"


def _script():
    spec = importlib.util.spec_from_file_location("check_contact_independently", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize(
    ("scenario", "urdf", "frame"),
    [
        ("panda_table", "example-robot-data:panda_description/urdf/panda.urdf", "panda_hand_tcp"),
        ("ur5_table", "example-robot-data:ur_description/urdf/ur5_robot.urdf", "tool0"),
        ("ideal", "flexjoint_core:robots/paper_3r.urdf", "end_effector"),
    ],
)
def test_the_independent_end_point_equals_pinocchios(scenario, urdf, frame):
    robot = build_scenario(scenario).setup.robot
    chain = _script().UrdfChain(resolve_robot_file(urdf, "robot.urdf_path"), frame)
    rng = np.random.default_rng(7)
    for _ in range(20):
        theta = rng.uniform(-np.pi, np.pi, robot.n)
        x = chain.end_point(dict(zip(robot.joint_names, theta, strict=True)))
        np.testing.assert_allclose(x, robot.end_point(theta), rtol=0, atol=1e-12)
