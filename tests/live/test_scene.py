"""flexjoint_live.scene: the 3D scene against the paper's 3R geometry, the plane and the trajectory."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexjoint_core.robot_model import paper_3r
from flexjoint_core.surfaces import PlaneConstraint, PlaneCoordinatesTask, paper_plane_task
from flexjoint_core.trajectory import paper_trajectory
from flexjoint_live.scene import SceneBuilder, SceneStyle, link_points_m

THETA0 = np.radians([-30.0, 120.0, -150.0])


def _rotate(q, v) -> np.ndarray:
    u = np.array([q.x, q.y, q.z])
    v = np.asarray(v, dtype=float)
    return v + 2.0 * np.cross(u, np.cross(u, v) + q.w * v)


def _geometry_points(theta) -> np.ndarray:
    """The 3R of paper_3r.urdf by hand: joint 2 at (0, 0.25, 0), links of 1 m, joint 1 about y."""
    t1, t2, t3 = theta
    b = np.array([0.0, 0.25, 0.0])
    rc, ra = math.cos(t2), math.cos(t2) + math.cos(t2 + t3)
    c = b + [rc * math.cos(t1), math.sin(t2), -rc * math.sin(t1)]
    a = b + [ra * math.cos(t1), math.sin(t2) + math.sin(t2 + t3), -ra * math.sin(t1)]
    return np.array([np.zeros(3), np.zeros(3), b, c, a])


def _entities(update) -> dict:
    return {e.id: e for e in _decoded(update).entities}


def _decoded(update):
    """The SceneUpdate as a client decodes it (protobuf from the SDK's own schema)."""
    from foxglove import messages as fm
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    schema = fm.SceneUpdate.get_schema()
    pool = descriptor_pool.DescriptorPool()
    for proto in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(proto)
    scene_class = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    return scene_class.FromString(update.encode())


@pytest.fixture(scope="module")
def robot():
    return paper_3r()


def test_link_points_are_the_forward_kinematics_of_the_arm(robot):
    rng = np.random.default_rng(3)
    for theta in [THETA0, *rng.uniform(-math.pi, math.pi, size=(20, 3))]:
        points = link_points_m(robot, theta)
        np.testing.assert_allclose(points, _geometry_points(theta), atol=1e-12)
        np.testing.assert_allclose(points[-1], robot.end_point(theta), atol=1e-15)


def test_scene_of_the_paper_example(robot):
    constraint, task = paper_plane_task(robot, THETA0)
    builder = SceneBuilder(robot, constraint, task, SceneStyle(force_arrow_m_per_n=0.01))
    trajectory = paper_trajectory()
    builder.set_trajectory(trajectory)
    entities = _entities(builder.update(7, 7_000_000, THETA0, np.array([-20.0])))
    meta = {kv.key: kv.value for kv in entities["robot"].metadata}
    assert meta == {"step": "7", "t_s": repr(0.007)}
    end = robot.end_point(THETA0)
    arrow = entities["contact_force"].arrows[0]
    assert arrow.shaft_length == pytest.approx(0.2, rel=1e-12)  # |lambda| 20 N at 0.01 m/N
    np.testing.assert_allclose(_rotate(arrow.pose.orientation, [1, 0, 0]), [-1, 0, 0], atol=1e-12)  # -n
    np.testing.assert_allclose([arrow.pose.position.x, arrow.pose.position.y, arrow.pose.position.z], end)
    path = np.array([[p.x, p.y, p.z] for p in entities["desired_path"].lines[0].points])
    np.testing.assert_allclose(path[:, 0], end[0], atol=1e-12)  # on the plane x1 = x1_0
    for t_s, point in zip(np.linspace(trajectory.start_time_s, trajectory.end_time_s, len(path)), path,
                          strict=True):
        np.testing.assert_allclose(point[1:], trajectory.motion_derivatives(t_s)[0], atol=1e-12)
    marker = entities["desired_path"].spheres[0].pose.position
    np.testing.assert_allclose([marker.y, marker.z], trajectory.motion_derivatives(0.007)[0], atol=1e-12)


def test_tilted_moving_plane_is_drawn_where_it_is(robot):
    normal = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    basis = np.column_stack([[-1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    basis[:, 0] /= math.sqrt(2.0)
    constraint = PlaneConstraint(normal, 0.4, offset_rate_m_s=0.5)
    builder = SceneBuilder(robot, constraint, PlaneCoordinatesTask(basis))
    builder.set_trajectory(paper_trajectory(y_start=(0.1, 0.2), travel=(0.3, -0.3)))
    entities = _entities(builder.update(0, 200_000_000, THETA0, np.array([5.0])))  # t = 0.2 s
    plate = entities["surface"].cubes[0].pose
    np.testing.assert_allclose(_rotate(plate.orientation, [0, 0, 1]), normal, atol=1e-12)
    centre = np.array([plate.position.x, plate.position.y, plate.position.z])
    assert normal @ centre == pytest.approx(0.4 + 0.5 * 0.2, abs=1e-12)
    path = np.array([[p.x, p.y, p.z] for p in entities["desired_path"].lines[0].points])
    np.testing.assert_allclose(path @ normal, 0.5, atol=1e-12)
    np.testing.assert_allclose(path[0] @ basis, [0.1, 0.2], atol=1e-12)


def test_no_path_before_the_trajectory_and_a_wrong_one_refused(robot):
    constraint, task = paper_plane_task(robot, THETA0)
    builder = SceneBuilder(robot, constraint, task)
    assert set(_entities(builder.update(0, 0, THETA0, np.zeros(1)))) == {"robot", "surface", "contact_force"}
    from flexjoint_core.trajectory import HybridTrajectory

    one_coordinate = paper_trajectory()
    with pytest.raises(ValueError, match="motion coordinates"):
        builder.set_trajectory(HybridTrajectory(one_coordinate.motion[:1], one_coordinate.force))
