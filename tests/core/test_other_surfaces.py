"""The controller is general in the surface: a tilted plane, a moving plane and a sphere go through the same
controller code (only the constraint and task objects change), in closed loop with the plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexjoint_core.assembly import _tangent_basis
from flexjoint_core.controller import ControllerConfig, ImplicitInverseDynamicsController
from flexjoint_core.gains import Gains
from flexjoint_core.plant import FlexJointPlant, static_equilibrium
from flexjoint_core.robot_model import paper_3r
from flexjoint_core.surfaces import PlaneConstraint, PlaneCoordinatesTask, SphereConstraint
from flexjoint_core.trajectory import HybridTrajectory, Profile, Segment, SegmentKind

H = 1e-3
THETA0 = np.radians([-30.0, 120.0, -150.0])


def _trajectory(y0: np.ndarray, move: tuple[float, float], force_n: float) -> HybridTrajectory:
    """Start at the measured y (no step), a 0.3 s cycloidal move, a 0.05 s force rise to a plateau."""
    motion = [
        Profile(
            [
                Segment(SegmentKind.CONSTANT, 0.0, 0.05, y, y),
                Segment(SegmentKind.CYCLOIDAL, 0.05, 0.3, y, y + d),
                Segment(SegmentKind.CONSTANT, 0.35, math.inf, y + d, y + d),
            ],
            name=f"y{i + 1}",
        )
        for i, (y, d) in enumerate(zip(y0.tolist(), move, strict=True))
    ]
    force = Profile(
        [
            Segment(SegmentKind.CYCLOIDAL, 0.0, 0.05, 0.0, force_n),
            Segment(SegmentKind.CONSTANT, 0.05, math.inf, force_n, force_n),
        ],
        name="lambda",
    )
    return HybridTrajectory(motion, [force])


def _surfaces(kind: str, x0: np.ndarray):
    if kind == "tilted_plane":
        c, s = math.cos(math.radians(15.0)), math.sin(math.radians(15.0))
        normal = np.array([c, s, 0.0])  # rotated 15 deg about z
        return PlaneConstraint(normal, float(normal @ x0)), PlaneCoordinatesTask(_tangent_basis(normal))
    if kind == "moving_plane":
        normal = np.array([1.0, 0.0, 0.0])
        return PlaneConstraint(normal, float(x0[0]), 0.05), PlaneCoordinatesTask(_tangent_basis(normal))
    if kind == "sphere":
        radius = 1.0
        center = x0 - radius * np.array([1.0, 0.0, 0.0])  # the end point on the sphere's +x side
        # y = (x2, x3) are local coordinates on the sphere near x0
        task = PlaneCoordinatesTask(_tangent_basis(np.array([1.0, 0.0, 0.0])))
        return SphereConstraint(center, radius), task
    raise ValueError(kind)


@pytest.mark.parametrize("kind", ["tilted_plane", "moving_plane", "sphere"])
def test_controller_tracks_motion_and_force_on_other_surfaces(kind):
    robot = paper_3r()
    x0 = robot.point_kinematics(THETA0, np.zeros(3)).x.copy()
    constraint, task = _surfaces(kind, x0)
    plant = FlexJointPlant(robot, constraint, h_s=H, substeps=4)
    state = static_equilibrium(robot, THETA0)
    if kind == "moving_plane":
        # a consistent start (eq 3b: E theta' + G = 0): the end point moves with the plane, y' = 0
        terms_g = constraint.evaluate(robot.point_kinematics(THETA0, np.zeros(3)), 0.0)
        terms_y = task.evaluate(robot.point_kinematics(THETA0, np.zeros(3)), 0.0)
        R = np.vstack([terms_g.jac, terms_y.jac])
        state.theta_dot = np.linalg.solve(R, -np.concatenate([terms_g.rate, terms_y.rate]))
        state.psi_dot = state.theta_dot.copy()
    kin = robot.point_kinematics(THETA0, np.zeros(3))
    y0 = task.evaluate(kin, 0.0).value.copy()
    traj = _trajectory(y0, (0.05, -0.05), 20.0)
    gains = Gains.itae(np.full(2, 50.0), np.full(1, 600.0), integral=False)
    config = ControllerConfig(h_s=H, gains=gains)
    ctrl = ImplicitInverseDynamicsController(robot, constraint, task, traj, config)
    ctrl.reset(0.0, state.theta, state.theta_dot, plant.contact_force(state))
    assert plant.constraint_violation(state) < 1e-12
    e_pos, e_force, drift = [], [], []
    for k in range(600):
        lam = plant.contact_force(state)
        res = ctrl.step(k, k * H, state.theta, state.theta_dot, state.psi, state.psi_dot, lam)
        e_pos.append(np.abs(res.y_desired - res.y).max())
        e_force.append(abs(res.lambda_desired[0] - lam[0]))
        drift.append(plant.constraint_violation(state))
        state = plant.step(state, res.torque)
    # a 5 cm move with jerk jumps at 0.05 and 0.35 s: the 50 rad/s ITAE loop keeps within ~0.1 mm
    assert max(e_pos) < 5e-4, (kind, max(e_pos))
    assert max(e_force) < 0.5, (kind, max(e_force))
    assert e_pos[-1] < 1e-5 and e_force[-1] < 1e-2
    assert max(drift) < 1e-9, (kind, max(drift))
