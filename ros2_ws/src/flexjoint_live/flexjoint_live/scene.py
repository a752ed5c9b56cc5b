"""The 3D scene of one sample: the robot's links, the constraint surface, the contact force, the desired path.

ROS-free: built from the core's robot model (Pinocchio forward kinematics of theta), its plane constraint and
plane-coordinates task, and the desired trajectory; returns a ``foxglove.SceneUpdate`` (the SDK's built-in
protobuf schema, which the Foxglove 3D panel draws). Everything is in the world frame of the URDF
(``WORLD_FRAME``), positions in m.

Entities (ids), each replaced by the next update (lifetime 0):
- ``robot``: a line through the joint origins and the end point x = phi(theta), a sphere at each of them;
  metadata ``step`` and ``t_s`` (the sample shown; the state's header stamp).
- ``surface``: the plane n . x = d + d' t (eq 3) as a thin plate around the desired path.
- ``contact_force``: an arrow at the end point along lambda n, the force the end effector applies to the
  surface, ``force_arrow_m_per_n`` m long per N.
- ``desired_path``: the end point's desired path x^d = B y^d(t) + n (d + d' t) over the trajectory (B the
  plane's tangent basis, y = B^T x the task coordinates, eq 5), and a sphere at x^d of the sample's time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from foxglove import messages as fm

from flexjoint_core.robot_model import RobotModel
from flexjoint_core.surfaces import PlaneConstraint, PlaneCoordinatesTask
from flexjoint_core.trajectory import HybridTrajectory

__all__ = ["WORLD_FRAME", "SceneStyle", "SceneBuilder", "link_points_m", "quaternion_from_matrix"]

WORLD_FRAME = "world"
PATH_SAMPLES = 200  # points of the desired path line
PLATE_MARGIN_M = 0.15  # the plate extends this far beyond the desired path
PLATE_THICKNESS_M = 0.004


@dataclass(frozen=True)
class SceneStyle:
    force_arrow_m_per_n: float = 0.004  # 50 N -> 0.2 m
    link_thickness_m: float = 0.03
    joint_diameter_m: float = 0.06


def _color(r: float, g: float, b: float, a: float = 1.0) -> fm.Color:
    return fm.Color(r=r, g=g, b=b, a=a)


def _point(x: np.ndarray) -> fm.Point3:
    return fm.Point3(x=float(x[0]), y=float(x[1]), z=float(x[2]))


def _vector(x: np.ndarray) -> fm.Vector3:
    return fm.Vector3(x=float(x[0]), y=float(x[1]), z=float(x[2]))


def quaternion_from_matrix(rotation: np.ndarray) -> fm.Quaternion:
    """A proper rotation matrix (3, 3) as a unit quaternion (Pinocchio's conversion)."""
    q = pin.Quaternion(np.asarray(rotation, dtype=float))
    q.normalize()
    return fm.Quaternion(x=float(q.x), y=float(q.y), z=float(q.z), w=float(q.w))


def _rotation_x_to(direction: np.ndarray) -> np.ndarray:
    """A rotation taking the x axis to the unit vector `direction` (an arrow points along its pose's x)."""
    u = direction / np.linalg.norm(direction)
    helper = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    v = np.cross(helper, u)
    v /= np.linalg.norm(v)
    w = np.cross(u, v)
    return np.column_stack([u, v, w])


def link_points_m(robot: RobotModel, theta: np.ndarray) -> np.ndarray:
    """(n + 2, 3): the world origin, each joint's origin and the end point (Pinocchio forward kinematics)."""
    model, data = robot.pin_model, robot.pin_data
    pin.forwardKinematics(model, data, theta)
    frame = model.getFrameId(robot.end_effector_frame)
    end = pin.updateFramePlacement(model, data, frame).translation
    joints = [data.oMi[j].translation for j in range(1, model.njoints)]
    return np.vstack([np.zeros(3), *joints, end])


class SceneBuilder:
    """Builds the SceneUpdate of a sample; the plane and task are fixed at construction, the trajectory may
    arrive later (`set_trajectory`)."""

    def __init__(
        self,
        robot: RobotModel,
        constraint: PlaneConstraint,
        task: PlaneCoordinatesTask,
        style: SceneStyle | None = None,
    ) -> None:
        self._robot = robot
        self._normal = np.asarray(constraint.normal, dtype=float)
        self._offset_m = float(constraint.offset_m)
        self._offset_rate_m_s = float(constraint.offset_rate_m_s)
        self._basis = np.asarray(task.basis, dtype=float)  # (3, 2) tangent directions B
        self._style = style or SceneStyle()
        self._plate_rotation = quaternion_from_matrix(np.column_stack([self._basis, self._normal]))
        self._trajectory: HybridTrajectory | None = None
        self._path_y = np.zeros((0, self._basis.shape[1]))
        self._y_buffer = np.empty((5, self._basis.shape[1]))

    # -- the desired path -----------------------------------------------------------------------------
    def set_trajectory(self, trajectory: HybridTrajectory) -> None:
        """Sample y^d over [start, end] of the trajectory (PATH_SAMPLES points) for the path line."""
        if trajectory.motion_dim != self._basis.shape[1]:
            raise ValueError(
                f"trajectory: {trajectory.motion_dim} motion coordinates, the plane task has "
                f"{self._basis.shape[1]}"
            )
        start, end = trajectory.start_time_s, trajectory.end_time_s
        if not np.isfinite(end) or end <= start:
            end = start + 1.0
        times = np.linspace(start, end, PATH_SAMPLES)
        self._path_y = np.array([trajectory.motion_derivatives(t)[0] for t in times])
        self._trajectory = trajectory

    def plane_point_m(self, y: np.ndarray, t_s: float) -> np.ndarray:
        """x = B y + n (d + d' t): the point of the plane at time t with task coordinates y."""
        return self._basis @ y + self._normal * (self._offset_m + self._offset_rate_m_s * t_s)

    def desired_point_m(self, t_s: float) -> np.ndarray | None:
        if self._trajectory is None:
            return None
        y = self._trajectory.motion_derivatives(t_s, self._y_buffer)[0]
        return self.plane_point_m(y, t_s)

    # -- the scene ------------------------------------------------------------------------------------
    def update(self, step: int, t_ns: int, theta: np.ndarray, contact_force_n: np.ndarray) -> fm.SceneUpdate:
        """The scene of sample `step` at simulation time t_ns (the state's header stamp)."""
        t_s = t_ns * 1e-9
        stamp = fm.Timestamp(sec=int(t_ns // 1_000_000_000), nsec=int(t_ns % 1_000_000_000))
        points = link_points_m(self._robot, np.asarray(theta, dtype=float))
        meta = [fm.KeyValuePair(key="step", value=str(step)), fm.KeyValuePair(key="t_s", value=repr(t_s))]
        entities = [
            self._robot_entity(stamp, points, meta),
            self._surface_entity(stamp, points[-1], t_s),
            self._force_entity(stamp, points[-1], float(np.sum(contact_force_n)), meta),
        ]
        if self._trajectory is not None:
            entities.append(self._path_entity(stamp, t_s))
        return fm.SceneUpdate(entities=entities)

    def _robot_entity(self, stamp: fm.Timestamp, points: np.ndarray, meta: list) -> fm.SceneEntity:
        s = self._style
        line = fm.LinePrimitive(
            type=fm.LinePrimitiveLineType.LineStrip,
            thickness=s.link_thickness_m,
            points=[_point(p) for p in points],
            color=_color(0.25, 0.45, 0.85),
        )
        size = fm.Vector3(x=s.joint_diameter_m, y=s.joint_diameter_m, z=s.joint_diameter_m)
        spheres = [
            fm.SpherePrimitive(pose=fm.Pose(position=_vector(p), orientation=fm.Quaternion(w=1.0)), size=size,
                               color=_color(0.9, 0.9, 0.9) if i < len(points) - 1 else _color(0.95, 0.6, 0.1))
            for i, p in enumerate(points)
        ]
        return fm.SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id="robot", metadata=meta, lines=[line],
                              spheres=spheres)

    def _surface_entity(self, stamp: fm.Timestamp, end_point: np.ndarray, t_s: float) -> fm.SceneEntity:
        if len(self._path_y):
            lo, hi = self._path_y.min(axis=0), self._path_y.max(axis=0)
        else:  # no trajectory yet: a plate around the end point
            y = self._basis.T @ end_point
            lo, hi = y - 0.35, y + 0.35
        centre = self.plane_point_m(0.5 * (lo + hi), t_s)
        extent = (hi - lo) + 2 * PLATE_MARGIN_M
        cube = fm.CubePrimitive(
            pose=fm.Pose(position=_vector(centre), orientation=self._plate_rotation),
            size=fm.Vector3(x=float(extent[0]), y=float(extent[1]), z=PLATE_THICKNESS_M),
            color=_color(0.6, 0.6, 0.6, 0.45),
        )
        return fm.SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id="surface", cubes=[cube])

    def _force_entity(self, stamp: fm.Timestamp, end_point: np.ndarray, force_n: float,
                      meta: list) -> fm.SceneEntity:
        direction = self._normal if force_n >= 0.0 else -self._normal
        length_m = abs(force_n) * self._style.force_arrow_m_per_n
        arrow = fm.ArrowPrimitive(
            pose=fm.Pose(position=_vector(end_point),
                         orientation=quaternion_from_matrix(_rotation_x_to(direction))),
            shaft_length=length_m,
            shaft_diameter=0.012,
            head_length=0.04,
            head_diameter=0.03,
            color=_color(0.85, 0.15, 0.15),
        )
        force_meta = [*meta, fm.KeyValuePair(key="contact_force_n", value=repr(force_n))]
        return fm.SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id="contact_force", metadata=force_meta,
                              arrows=[arrow])

    def _path_entity(self, stamp: fm.Timestamp, t_s: float) -> fm.SceneEntity:
        path = [_point(self.plane_point_m(y, t_s)) for y in self._path_y]
        line = fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, thickness=0.008, points=path,
                                color=_color(0.1, 0.7, 0.3))
        desired = self.desired_point_m(t_s)
        size = fm.Vector3(x=0.035, y=0.035, z=0.035)
        marker = fm.SpherePrimitive(pose=fm.Pose(position=_vector(desired), orientation=fm.Quaternion(w=1.0)),
                                    size=size, color=_color(0.1, 0.8, 0.3))
        return fm.SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id="desired_path", lines=[line],
                              spheres=[marker])
