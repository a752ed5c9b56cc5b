"""Locked joints (pinocchio.buildReducedModel): the reduced Panda equals the full model with its fingers held
at the locked positions, in kinematics, mass matrix and gravity of the arm joints."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from flexjoint_core.exceptions import ConfigError
from flexjoint_core.robot_files import lock_joints, resolve_robot_file

PANDA = "example-robot-data:panda_description/urdf/panda.urdf"


@pytest.fixture(scope="module")
def full():
    return pin.buildModelFromUrdf(str(resolve_robot_file(PANDA, "urdf")))


def test_locked_fingers_leave_the_arm_dynamics_of_the_full_model(full):
    fingers = {"panda_finger_joint1": 0.03, "panda_finger_joint2": 0.01}
    reduced = lock_joints(full, fingers)
    assert reduced.nv == 7 and list(reduced.names[1:]) == [f"panda_joint{i}" for i in range(1, 8)]
    df, dr = full.createData(), reduced.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q_arm = rng.uniform(-1.5, 1.5, 7)
        q_full = np.concatenate([q_arm, [0.03, 0.01]])
        pin.framesForwardKinematics(full, df, q_full)
        pin.framesForwardKinematics(reduced, dr, q_arm)
        tcp_f = df.oMf[full.getFrameId("panda_hand_tcp")]
        tcp_r = dr.oMf[reduced.getFrameId("panda_hand_tcp")]
        assert np.allclose(tcp_f.homogeneous, tcp_r.homogeneous, atol=1e-12)
        g_full = pin.computeGeneralizedGravity(full, df, q_full)[:7]
        g_red = pin.computeGeneralizedGravity(reduced, dr, q_arm)
        assert np.allclose(g_full, g_red, atol=1e-10)  # the fingers' masses are carried by the hand
        M_full = pin.crba(full, df, q_full)[:7, :7]
        M_red = pin.crba(reduced, dr, q_arm)
        assert np.allclose(np.triu(M_full), np.triu(M_red), atol=1e-12)
    assert abs(sum(i.mass for i in reduced.inertias) - sum(i.mass for i in full.inertias)) < 1e-12


def test_locking_refuses_an_unknown_joint_naming_it(full):
    with pytest.raises(ConfigError) as info:
        lock_joints(full, {"panda_finger_joint3": 0.0}, "robot.locked_joints")
    assert info.value.field == "robot.locked_joints.panda_finger_joint3"
    assert "panda_finger_joint1" in info.value.accepted  # the joints are listed
    with pytest.raises(ConfigError, match="finite"):
        lock_joints(full, {"panda_finger_joint1": float("nan")})
    assert lock_joints(full, {}) is full
