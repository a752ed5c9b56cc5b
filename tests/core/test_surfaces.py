"""Constraint and task maps: E, G, E_dot, G_dot (and P, H, ...) against finite differences along a motion."""

import math

import numpy as np
import pytest

from flexjoint_core.exceptions import ConfigError
from flexjoint_core.robot_model import paper_3r
from flexjoint_core.surfaces import (
    MapTerms,
    PlaneConstraint,
    PlaneCoordinatesTask,
    SphereConstraint,
    paper_plane_task,
)

THETA0 = np.deg2rad([-30.0, 120.0, -150.0])
AMPLITUDE = np.array([0.3, -0.4, 0.5])  # rad
OMEGA = np.array([3.0, 5.0, 7.0])  # rad/s
PHASE = np.array([0.1, 0.7, -0.4])


def motion(t):
    """A smooth joint trajectory theta(t) with its exact first and second derivatives."""
    arg = OMEGA * t + PHASE
    theta = THETA0 + AMPLITUDE * np.sin(arg)
    theta_dot = AMPLITUDE * OMEGA * np.cos(arg)
    theta_dd = -AMPLITUDE * OMEGA**2 * np.sin(arg)
    return theta, theta_dot, theta_dd


@pytest.fixture(scope="module")
def robot():
    return paper_3r()


def value_at(robot, surface, t):
    theta, theta_dot, _ = motion(t)
    return surface.evaluate(robot.point_kinematics(theta, theta_dot), t).value.copy()


def check_against_finite_differences(robot, surface):
    """c_dot = A theta_dot + a by a first difference, A_dot theta_dot + a_dot by a second difference.

    Five-point central stencils (truncation error O(eps^4)) along the motion theta(t).
    """
    eps1, eps2 = 2e-4, 1e-3
    worst_rate, worst_accel, scale = 0.0, 0.0, 0.0
    for t in np.linspace(0.0, 1.0, 7):
        theta, theta_dot, theta_dd = motion(t)
        terms = surface.evaluate(robot.point_kinematics(theta, theta_dot), t)
        c = {k: value_at(robot, surface, t + k * eps1) for k in (-2, -1, 1, 2)}
        c_dot_fd = (c[-2] - 8 * c[-1] + 8 * c[1] - c[2]) / (12 * eps1)
        c = {k: value_at(robot, surface, t + k * eps2) for k in (-2, -1, 1, 2)}
        c_ddot_fd = (-c[-2] + 16 * c[-1] - 30 * terms.value + 16 * c[1] - c[2]) / (12 * eps2**2)
        c_dot = terms.jac @ theta_dot + terms.rate
        bias = terms.jac_dot @ theta_dot + terms.rate_dot
        worst_rate = max(worst_rate, np.abs(c_dot - c_dot_fd).max())
        worst_accel = max(worst_accel, np.abs(bias - (c_ddot_fd - terms.jac @ theta_dd)).max())
        scale = max(scale, np.abs(bias).max())
    assert worst_rate < 1e-9  # measured: 1.7e-11 for the sphere, 1.6e-12 for the planes
    assert worst_accel < 1e-6  # measured: 2.4e-7 for the sphere, 3e-9 for the planes
    assert scale > 0.1  # the check is not trivially passed by zeros


def test_plane_terms_against_finite_differences(robot):
    normal = np.array([1.0, 2.0, -2.0]) / 3.0
    check_against_finite_differences(robot, PlaneConstraint(normal, 0.2))


def test_moving_plane_terms_against_finite_differences(robot):
    plane = PlaneConstraint((0.0, 0.6, 0.8), 0.3, offset_rate_m_s=0.25)
    check_against_finite_differences(robot, plane)
    terms = plane.evaluate(robot.point_kinematics(THETA0, np.zeros(3)), 2.0)
    assert terms.rate[0] == -0.25
    x = robot.end_point(THETA0)
    assert abs(terms.value[0] - (0.6 * x[1] + 0.8 * x[2] - (0.3 + 0.25 * 2.0))) < 1e-15


def test_sphere_terms_against_finite_differences(robot):
    sphere = SphereConstraint((0.1, 0.3, -0.2), 0.5)
    check_against_finite_differences(robot, sphere)
    x = robot.end_point(THETA0)
    terms = sphere.evaluate(robot.point_kinematics(THETA0, np.zeros(3)), 0.0)
    assert abs(terms.value[0] - (np.linalg.norm(x - np.array([0.1, 0.3, -0.2])) - 0.5)) < 1e-15


def test_task_terms_against_finite_differences(robot):
    basis = np.array([[1.0, 0.0], [0.0, 0.6], [0.0, 0.8]])
    check_against_finite_differences(robot, PlaneCoordinatesTask(basis))


def test_paper_plane_and_task(robot):
    plane, task = paper_plane_task(robot, THETA0)
    assert plane.m == 1 and task.dim == 2
    assert abs(plane.offset_m - 0.3170) < 1e-4
    theta_dot = np.array([0.2, -0.1, 0.3])
    kin = robot.point_kinematics(THETA0, theta_dot)
    g = plane.evaluate(kin, 0.0)
    y = task.evaluate(kin, 0.0)
    assert abs(g.value[0]) < 1e-15
    # section 4: E is the first row of J, G = 0; P is rows 2 and 3 of J, H = 0
    assert np.array_equal(g.jac[0], kin.J[0]) and g.rate[0] == 0.0
    assert np.array_equal(y.jac, kin.J[1:3]) and np.array_equal(y.rate, np.zeros(2))
    assert np.array_equal(y.value, kin.x[1:3])
    assert np.array_equal(g.jac_dot[0], kin.J_dot[0]) and np.array_equal(y.jac_dot, kin.J_dot[1:3])
    # default pose: the robot's initial pose
    assert paper_plane_task(robot)[0].offset_m == plane.offset_m


def test_evaluate_fills_the_given_buffer(robot):
    plane = PlaneConstraint((1.0, 0.0, 0.0), 0.3)
    out = MapTerms.zeros(1, 3)
    kin = robot.point_kinematics(THETA0, np.ones(3))
    assert plane.evaluate(kin, 0.0, out) is out
    assert out.jac.shape == (1, 3) and out.value.shape == (1,)
    assert abs(out.value[0] - (kin.x[0] - 0.3)) < 1e-15


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: PlaneConstraint((1.0, 1.0, 0.0), 0.0), "normal"),
        (lambda: PlaneConstraint((0.0, 0.0, 0.0), 0.0), "normal"),
        (lambda: PlaneConstraint((1.0, 0.0), 0.0), "normal"),
        (lambda: PlaneConstraint((math.nan, 0.0, 1.0), 0.0), "normal"),
        (lambda: PlaneConstraint((1.0, 0.0, 0.0), math.nan), "offset_m"),
        (lambda: PlaneConstraint((1.0, 0.0, 0.0), 0.0, offset_rate_m_s=math.inf), "offset_rate_m_s"),
        (lambda: SphereConstraint((0.0, 0.0, 0.0), 0.0), "radius_m"),
        (lambda: SphereConstraint((0.0, 0.0, 0.0), -1.0), "radius_m"),
        (lambda: SphereConstraint((0.0, math.inf, 0.0), 1.0), "center_m"),
        (lambda: PlaneCoordinatesTask([[1.0, 1.0], [0.0, 1.0], [0.0, 0.0]]), "basis"),
        (lambda: PlaneCoordinatesTask([[2.0], [0.0], [0.0]]), "basis"),
        (lambda: PlaneCoordinatesTask([1.0, 0.0, 0.0]), "basis"),
    ],
)
def test_bad_surface_parameters_refused(make, field):
    with pytest.raises(ConfigError) as info:
        make()
    assert info.value.field == field


def test_sphere_centre_is_refused_at_evaluation(robot):
    x = robot.end_point(THETA0)
    with pytest.raises(ValueError):
        SphereConstraint(x, 0.5).evaluate(robot.point_kinematics(THETA0, np.zeros(3)), 0.0)
