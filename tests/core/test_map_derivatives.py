"""Orientation coordinates and the cylinder: value, P (E), P' (E') and H' against finite differences along
random smooth motions of a 7-joint Panda (fingers locked), and the angular Jacobian the orientation task uses.

Along theta(t) with exact theta', theta'': y' = P theta' + H is checked against a 5-point central difference
of y (step 2e-4 s), y'' = P theta'' + P' theta' + H' against a 5-point second difference of y (step 1e-3 s)
and against a 5-point difference of y' (step 2e-4 s); P' against the difference of P along the motion.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexjoint_core.exceptions import ConfigError
from flexjoint_core.orientation import OrientationTask, orientation_error_rad, rotation_from_rpy_deg
from flexjoint_core.robot_files import resolve_robot_file
from flexjoint_core.robot_model import load_robot
from flexjoint_core.surfaces import CylinderConstraint, MapTerms, StackedTask

FINGERS = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
THETA0 = np.radians([0.0, -45.0, 0.0, -135.0, 0.0, 90.0, 45.0])


@pytest.fixture(scope="module")
def panda():
    return load_robot(
        resolve_robot_file("example-robot-data:panda_description/urdf/panda.urdf", "urdf"),
        resolve_robot_file("flexjoint_core:robots/panda_flexibility.yaml", "flexibility"),
        locked_joints=FINGERS,
    )


def random_motion(seed: int, n: int = 7):
    """theta(t) = theta0 + a sin(w t + p), random a, w, p: a function t -> (theta, theta', theta'')."""
    rng = np.random.default_rng(seed)
    a, w, p = rng.uniform(0.1, 0.4, n), rng.uniform(1.0, 6.0, n), rng.uniform(-math.pi, math.pi, n)

    def motion(t: float):
        arg = w * t + p
        return THETA0 + a * np.sin(arg), a * w * np.cos(arg), -a * w**2 * np.sin(arg)

    return motion


def terms_at(robot, surface, motion, t: float) -> MapTerms:
    theta, theta_dot, _ = motion(t)
    out = MapTerms.zeros(surface.dim if hasattr(surface, "dim") else surface.m, robot.n)
    surface.evaluate(robot.point_kinematics(theta, theta_dot), t, out)
    return out


def worst_errors(robot, surface, seeds=(1, 2, 3)) -> dict[str, float]:
    """Largest differences between the exact terms and finite differences over random motions and times."""
    worst = {"rate": 0.0, "accel": 0.0, "accel_of_rate": 0.0, "jac_dot": 0.0, "scale": 0.0}
    e1, e2 = 2e-4, 1e-3
    for seed in seeds:
        motion = random_motion(seed)
        for t in np.linspace(0.0, 0.6, 4):
            theta, theta_dot, theta_dd = motion(t)
            c = terms_at(robot, surface, motion, t)
            y = {k: terms_at(robot, surface, motion, t + k * e1) for k in (-2, -1, 1, 2)}
            rate_fd = (y[-2].value - 8 * y[-1].value + 8 * y[1].value - y[2].value) / (12 * e1)
            # y' at the neighbours, from their own exact terms, differenced once more
            yd = {k: y[k].jac @ motion(t + k * e1)[1] + y[k].rate for k in y}
            accel_of_rate_fd = (yd[-2] - 8 * yd[-1] + 8 * yd[1] - yd[2]) / (12 * e1)
            jac_dot_fd = (y[-2].jac - 8 * y[-1].jac + 8 * y[1].jac - y[2].jac) / (12 * e1)
            y2 = {k: terms_at(robot, surface, motion, t + k * e2).value for k in (-2, -1, 1, 2)}
            accel_fd = (-y2[-2] + 16 * y2[-1] - 30 * c.value + 16 * y2[1] - y2[2]) / (12 * e2**2)
            rate = c.jac @ theta_dot + c.rate
            accel = c.jac @ theta_dd + c.jac_dot @ theta_dot + c.rate_dot  # y'' (eq 18)
            worst["rate"] = max(worst["rate"], np.abs(rate - rate_fd).max())
            worst["accel"] = max(worst["accel"], np.abs(accel - accel_fd).max())
            worst["accel_of_rate"] = max(worst["accel_of_rate"], np.abs(accel - accel_of_rate_fd).max())
            worst["jac_dot"] = max(worst["jac_dot"], np.abs(c.jac_dot - jac_dot_fd).max())
            worst["scale"] = max(worst["scale"], np.abs(c.jac_dot @ theta_dot).max())
    return worst


def test_angular_jacobian_against_finite_differences(panda):
    motion = random_motion(7)
    e = 1e-5
    for t in (0.0, 0.3):
        theta, theta_dot, theta_dd = motion(t)
        kin = panda.point_kinematics(theta, theta_dot)
        R_plus = panda.point_kinematics(*motion(t + e)[:2]).R
        R_minus = panda.point_kinematics(*motion(t - e)[:2]).R
        W = (R_plus - R_minus) / (2 * e) @ kin.R.T  # R' R^T = [w]x
        w_fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
        assert np.abs(kin.J_w @ theta_dot - w_fd).max() < 1e-7  # measured ~1e-10
        Jw_plus = panda.point_kinematics(*motion(t + e)[:2]).J_w
        Jw_minus = panda.point_kinematics(*motion(t - e)[:2]).J_w
        assert np.abs(kin.J_w_dot - (Jw_plus - Jw_minus) / (2 * e)).max() < 1e-6
        assert np.abs(kin.J_w_dot).max() > 0.1  # not trivially zero
        assert np.array_equal(kin.theta, theta)


@pytest.mark.parametrize("components", [("x", "y", "z"), ("z",), ("y", "x")])
def test_orientation_terms_against_finite_differences(panda, components):
    reference = rotation_from_rpy_deg([170.0, 10.0, -20.0])  # away from the start: values not ~0
    w = worst_errors(panda, OrientationTask(reference, components))
    assert w["rate"] < 1e-10, w  # y' = P theta' (H = 0); measured 8.3e-13
    assert w["accel"] < 1e-7, w  # y'' by a second difference of y; measured 7.3e-10
    assert w["accel_of_rate"] < 1e-9, w  # y'' by a difference of y'; measured 4.2e-12
    assert w["jac_dot"] < 1e-9, w  # P' by a difference of P; measured 1.8e-12
    assert w["scale"] > 0.1, w  # P' theta' is not trivially small (measured 2.4)


def test_cylinder_terms_against_finite_differences(panda):
    kin0 = panda.point_kinematics(THETA0, np.zeros(7))
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    center = kin0.x + np.array([0.3, -0.2, 0.1])
    d = kin0.x - center
    radius = float(np.linalg.norm(d - axis * (axis @ d)))
    cylinder = CylinderConstraint(center, axis, radius)
    g0 = cylinder.evaluate(kin0, 0.0).value[0]
    assert abs(g0) < 1e-15  # through the start point by construction
    w = worst_errors(panda, cylinder)
    assert w["rate"] < 1e-10, w  # measured 4.1e-13
    assert w["accel"] < 1e-7, w  # measured 2.2e-10
    assert w["accel_of_rate"] < 1e-9, w  # measured 2.0e-12
    assert w["jac_dot"] < 1e-9, w  # measured 2.2e-12
    assert w["scale"] > 0.1, w  # measured 1.2


def test_cylinder_value_is_distance_from_axis_minus_radius(panda):
    kin = panda.point_kinematics(THETA0, np.zeros(7))
    cylinder = CylinderConstraint(kin.x + np.array([0.0, 0.5, 0.0]), (0.0, 0.0, 1.0), 0.2)
    assert cylinder.evaluate(kin, 0.0).value[0] == pytest.approx(0.3, abs=1e-12)
    for bad in (dict(axis=(0.0, 0.0, 2.0)), dict(radius_m=0.0), dict(center_m=(0.0, math.nan, 0.0))):
        args = dict(center_m=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0), radius_m=0.2) | bad
        with pytest.raises(ConfigError, match=next(iter(bad))):
            CylinderConstraint(**args)


def test_orientation_coordinates_are_sine_times_axis_and_zero_at_the_reference(panda):
    kin = panda.point_kinematics(THETA0, np.zeros(7))
    task = OrientationTask(kin.R)
    terms = task.evaluate(kin, 0.0)
    assert np.abs(terms.value).max() < 1e-15
    phi, u = 0.3, np.array([2.0, -1.0, 2.0]) / 3.0  # a rotation of 0.3 rad about u (reference axes)
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    E = np.eye(3) + math.sin(phi) * K + (1 - math.cos(phi)) * K @ K
    assert np.allclose(task.coordinates(kin.R @ E), math.sin(phi) * u, atol=1e-15)
    assert orientation_error_rad(kin.R @ E, kin.R) == pytest.approx(phi, abs=1e-14)


def test_orientation_subset_rows_equal_the_full_task_rows(panda):
    motion = random_motion(11)
    theta, theta_dot, _ = motion(0.2)
    kin = panda.point_kinematics(theta, theta_dot)
    R = rotation_from_rpy_deg([180.0, 0.0, 30.0])
    full = OrientationTask(R).evaluate(kin, 0.0)
    part = OrientationTask(R, ("z", "x")).evaluate(kin, 0.0)
    for field in ("value", "jac", "jac_dot"):
        assert np.array_equal(getattr(part, field), getattr(full, field)[[2, 0]])
    stacked = StackedTask([OrientationTask(R, ("x",)), OrientationTask(R, ("y", "z"))]).evaluate(kin, 0.0)
    assert np.allclose(stacked.jac, full.jac, rtol=0, atol=1e-15)


def test_orientation_task_refuses_bad_input():
    with pytest.raises(ConfigError, match="reference_rotation"):
        OrientationTask(np.diag([1.0, 1.0, -1.0]))  # a reflection
    with pytest.raises(ConfigError, match="reference_rotation"):
        OrientationTask(2 * np.eye(3))
    for bad in (("w",), ("x", "x"), ()):
        with pytest.raises(ConfigError, match="components"):
            OrientationTask(np.eye(3), bad)
