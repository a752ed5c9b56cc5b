"""Rigid link dynamics and end-point kinematics of a flexible-joint robot, built with Pinocchio.

A robot is described by a URDF (links, joints, inertias: the link side) and a flexibility YAML (per-joint
transmission stiffness and damping, rotor inertia and damping, gear ratio, plus gravity, the end-effector
frame and an initial pose). The model provides the terms of eqs (1)-(2) of the paper:

    M(theta) theta_dd + Q(theta, theta_dot) + D (theta_dot - psi_dot) + K (theta - psi) + E^T lambda = 0   (1)
    I psi_dd + D^r psi_dot - D (theta_dot - psi_dot) - K (theta - psi) = T                              (2)

with Q = C(theta, theta_dot) theta_dot + G(theta) (Coriolis, centrifugal and gravity), I = diag(r_i^2 I_i^r)
and D^r = diag(r_i^2 D_i^r) (rotor quantities reflected to the joint side, psi = rotor angle / r), and the
end point x = phi(theta) with x_dot = J theta_dot and x_dd = J theta_dd + J_dot theta_dot.

The Pinocchio model and data are built once in `load_robot`; the per-call methods only compute.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin
import yaml

from .exceptions import ConfigError
from .robot_files import lock_joints

__all__ = [
    "PAPER_3R_FLEXIBILITY",
    "PAPER_3R_URDF",
    "JointFlexibility",
    "PointKinematics",
    "RobotModel",
    "load_robot",
    "paper_3r",
]

_ROBOTS_DIR = Path(__file__).resolve().parent / "robots"
PAPER_3R_URDF = _ROBOTS_DIR / "paper_3r.urdf"
PAPER_3R_FLEXIBILITY = _ROBOTS_DIR / "paper_3r_flexibility.yaml"

# URDF elements (inside <link> and <joint>) whose attributes must be finite numbers
_URDF_NUMERIC = {
    "origin": ("xyz", "rpy"),
    "axis": ("xyz",),
    "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
}
_REVOLUTE_JOINTS = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")

# YAML keys of one joint entry -> (JointFlexibility attribute, strictly positive?)
_JOINT_KEYS = {
    "stiffness_n_m_per_rad": ("stiffness", True),
    "damping_n_m_s_per_rad": ("damping", False),
    "rotor_inertia_kg_m2": ("rotor_inertia", True),
    "rotor_damping_n_m_s_per_rad": ("rotor_damping", False),
    "gear_ratio": ("gear_ratio", True),
}
_TOP_KEYS = ("end_effector_frame", "initial_pose_deg", "gravity_m_s2", "joints")


@dataclass(frozen=True)
class JointFlexibility:
    """Per-joint transmission and rotor parameters, in URDF joint order (model values, scales applied).

    Attributes:
        stiffness: k_i [N m/rad], transmission spring.
        damping: d_i [N m s/rad], transmission structural damping (link side).
        rotor_inertia: I_i^r [kg m^2], rotor inertia about its axis, motor side (not reflected).
        rotor_damping: D_i^r [N m s/rad], rotor viscous damping, motor side (not reflected).
        gear_ratio: r_i [-].
    """

    stiffness: np.ndarray
    damping: np.ndarray
    rotor_inertia: np.ndarray
    rotor_damping: np.ndarray
    gear_ratio: np.ndarray


@dataclass(slots=True)
class PointKinematics:
    """End-effector frame state and its first-order kinematics, in the world frame.

    What the maps of surfaces.py and orientation.py need: the end point, the tool rotation, the joint
    state, and the translational and angular Jacobians with their time variation (Pinocchio frame
    Jacobian, LOCAL_WORLD_ALIGNED: rows 0:3 translational, 3:6 angular, both in world axes). Treat it as
    read-only (a plain slotted dataclass: it is built per iterate of eq (29), a frozen one costs ~10 us);
    theta and theta_dot are the caller's arrays, not copies.

    Attributes:
        x: (3,) end point position [m].
        x_dot: (3,) end point velocity [m/s], J theta_dot.
        J: (3, n) translational Jacobian of the end point [m/rad].
        J_dot: (3, n) its time derivative along theta_dot [m/(rad s)]; x_dd = J theta_dd + J_dot theta_dot.
        theta: (n,) joint angles [rad] the kinematics were computed at.
        theta_dot: (n,) joint rates [rad/s].
        R: (3, 3) rotation of the end-effector frame in the world (columns: the frame's axes in world axes).
        J_w: (3, n) angular Jacobian [1]: w = J_w theta_dot, the frame's angular velocity in world axes.
        J_w_dot: (3, n) its time derivative [1/s]; w_dot = J_w theta_dd + J_w_dot theta_dot.
    """

    x: np.ndarray
    x_dot: np.ndarray
    J: np.ndarray
    J_dot: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    R: np.ndarray
    J_w: np.ndarray
    J_w_dot: np.ndarray


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


class RobotModel:
    """Link-side rigid dynamics (Pinocchio) plus the joint flexibility of eqs (1)-(2).

    Build it with `load_robot` or `paper_3r`. Attributes:
        n: number of joints.
        joint_names: URDF joint names in model order (the order of every joint vector).
        K, D: (n,) diagonals of the stiffness [N m/rad] and transmission damping [N m s/rad] matrices.
        I_r, D_r: (n,) reflected rotor inertia r^2 I^r [kg m^2] and damping r^2 D^r [N m s/rad].
        flexibility: the per-joint parameters these were computed from (scales applied).
        end_effector_frame: name of the frame whose origin is the end point.
        initial_pose: (n,) theta_0 [rad] from the YAML, or None.
        gravity_m_s2: (3,) gravity vector in the world frame [m/s^2].
        pin_model, pin_data: the Pinocchio model and its data (shared by all methods; not thread safe).

    The arrays returned by the per-call methods are fresh unless stated; treat them as read-only.
    """

    def __init__(
        self,
        pin_model: pin.Model,
        flexibility: JointFlexibility,
        end_effector_frame: str,
        *,
        initial_pose: np.ndarray | None = None,
    ) -> None:
        self.pin_model = pin_model
        self.pin_data = pin_model.createData()
        self.n = int(pin_model.nv)
        self.joint_names: tuple[str, ...] = tuple(pin_model.names[1:])
        self.flexibility = flexibility
        self.end_effector_frame = end_effector_frame
        self.initial_pose = None if initial_pose is None else _readonly(initial_pose)
        self.gravity_m_s2 = _readonly(pin_model.gravity.linear)
        r2 = flexibility.gear_ratio**2
        self.K = _readonly(flexibility.stiffness)
        self.D = _readonly(flexibility.damping)
        self.I_r = _readonly(r2 * flexibility.rotor_inertia)
        self.D_r = _readonly(r2 * flexibility.rotor_damping)
        self._frame_id = pin_model.getFrameId(end_effector_frame)
        self._lower = np.tril_indices(self.n, -1)
        pairs = tuple(zip(self._lower[0].tolist(), self._lower[1].tolist(), strict=True))
        self._lower_pairs = pairs if self.n <= 8 else None
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    # -- dynamics ---------------------------------------------------------------------------------------
    def mass_matrix(self, theta: np.ndarray) -> np.ndarray:
        """M(theta) (n, n) [kg m^2], symmetric (the CRBA upper triangle mirrored)."""
        M = pin.crba(self.pin_model, self.pin_data, theta)  # a copy of data.M
        if self._lower_pairs is not None:  # a few scalar copies beat fancy indexing for small n
            for i, j in self._lower_pairs:
                M[i, j] = M[j, i]
        else:
            M[self._lower] = M.T[self._lower]
        return M

    def nonlinear_effects(self, theta: np.ndarray, theta_dot: np.ndarray) -> np.ndarray:
        """Q(theta, theta_dot) = C theta_dot + G(theta) (n,) [N m] of eq (1) (RNEA at zero acceleration)."""
        return pin.nonLinearEffects(self.pin_model, self.pin_data, theta, theta_dot)

    def gravity(self, theta: np.ndarray) -> np.ndarray:
        """G(theta) (n,) [N m]: joint torques that hold the links against gravity (dU/dtheta)."""
        return pin.computeGeneralizedGravity(self.pin_model, self.pin_data, theta)

    # -- kinematics -------------------------------------------------------------------------------------
    def point_kinematics(self, theta: np.ndarray, theta_dot: np.ndarray) -> PointKinematics:
        """End-effector frame state at (theta, theta_dot), all in the world frame (see PointKinematics)."""
        model, data, fid = self.pin_model, self.pin_data, self._frame_id
        # forward kinematics with velocities, joint Jacobians data.J and their time variation data.dJ
        pin.computeJointJacobiansTimeVariation(model, data, theta, theta_dot)
        placement = pin.updateFramePlacement(model, data, fid)  # a view into data: copy what is kept
        J6 = pin.getFrameJacobian(model, data, fid, self._lwa)  # (6, n), fresh
        J6_dot = pin.getFrameJacobianTimeVariation(model, data, fid, self._lwa)
        J = J6[:3]
        return PointKinematics(
            placement.translation.copy(),
            J @ theta_dot,
            J,
            J6_dot[:3],
            theta,
            theta_dot,
            placement.rotation.copy(),
            J6[3:],
            J6_dot[3:],
        )

    def point_jacobians(
        self, theta: np.ndarray, theta_dot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x (3,), J and J_dot (3, n) of the end point in the world frame: point_kinematics without x_dot and
        without the dataclass (the controller's per-iterate path)."""
        model, data, fid = self.pin_model, self.pin_data, self._frame_id
        pin.computeJointJacobiansTimeVariation(model, data, theta, theta_dot)
        pin.updateFramePlacement(model, data, fid)
        return (
            data.oMf[fid].translation.copy(),
            pin.getFrameJacobian(model, data, fid, self._lwa)[:3],
            pin.getFrameJacobianTimeVariation(model, data, fid, self._lwa)[:3],
        )

    def jacobians(self, theta: np.ndarray, theta_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """J and J_dot (3, n) only."""
        return self.point_jacobians(theta, theta_dot)[1:]

    def end_point(self, theta: np.ndarray) -> np.ndarray:
        """x = phi(theta) (3,) [m] only (cheaper than point_kinematics)."""
        pin.forwardKinematics(self.pin_model, self.pin_data, theta)
        return pin.updateFramePlacement(self.pin_model, self.pin_data, self._frame_id).translation.copy()

    # -- energies ---------------------------------------------------------------------------------------
    def kinetic_energy(self, theta: np.ndarray, theta_dot: np.ndarray) -> float:
        """Link kinetic energy 1/2 theta_dot^T M(theta) theta_dot [J] (rotors not included)."""
        M = self.mass_matrix(theta)
        return 0.5 * float(theta_dot @ M @ theta_dot)

    def potential_energy(self, theta: np.ndarray) -> float:
        """Gravity potential energy of the links [J], zero for masses at the world origin height."""
        return float(pin.computePotentialEnergy(self.pin_model, self.pin_data, theta))


# ---------------------------------------------------------------------------------------------------------
# loading and validation


class _YamlLoader(yaml.SafeLoader):
    """SafeLoader that also reads exponent floats without a dot (``5e-5``) as floats (YAML 1.2)."""


_YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _number(field: str, value: object, *, positive: bool = False, nonnegative: bool = False) -> float:
    accepted = "a finite number" + (" > 0" if positive else " >= 0" if nonnegative else "")
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ConfigError(field, value, accepted)
    x = float(value)
    if not math.isfinite(x) or (positive and x <= 0.0) or (nonnegative and x < 0.0):
        raise ConfigError(field, value, accepted)
    return x


def _vector(field: str, value: object, length: int) -> np.ndarray:
    accepted = f"a list of {length} finite numbers"
    if not isinstance(value, list | tuple | np.ndarray) or len(value) != length:
        raise ConfigError(field, value, accepted)
    return np.array([_number(f"{field}[{i}]", v) for i, v in enumerate(value)])


def _load_urdf(urdf_path: str | os.PathLike, locked_joints: Mapping[str, float] | None = None) -> pin.Model:
    path = Path(urdf_path)
    if not path.is_file():
        raise ConfigError("urdf_path", str(urdf_path), "an existing URDF file")
    file_mass = _check_urdf_numbers(path)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (ValueError, RuntimeError) as exc:
        raise ConfigError("urdf_path", str(urdf_path), f"a well-formed URDF ({exc})") from None
    model = lock_joints(model, locked_joints or {})
    if model.njoints < 2:
        raise ConfigError("urdf_path", str(urdf_path), "a URDF with at least one movable joint")
    for name, joint in zip(model.names[1:], model.joints[1:], strict=True):
        kind = joint.shortname()
        if kind not in _REVOLUTE_JOINTS or joint.nq != 1 or joint.nv != 1:
            raise ConfigError(
                f"urdf.joints.{name}",
                kind,
                "revolute 1-DoF joints only (URDF type revolute; lock the others: locked_joints)",
            )
    _check_finite_urdf(model, urdf_path)
    parsed_mass = sum(model.inertias[i].mass for i in range(model.njoints))  # the base's mass is in [0]
    if abs(parsed_mass - file_mass) > 1e-9 * max(1.0, file_mass):
        raise ConfigError(
            "urdf_path",
            str(urdf_path),
            f"inertials Pinocchio reads completely (file: {file_mass:.6g} kg, read: {parsed_mass:.6g} kg)",
        )
    return model


def _check_urdf_numbers(path: Path) -> float:
    """Parse the URDF's XML and refuse non-numeric or non-finite link and joint values; return the total mass.

    urdfdom only logs an inertial it cannot parse (e.g. mass "nan") and drops it, leaving a massless link:
    this check turns that into an error, and the caller compares the total mass with Pinocchio's.
    """
    try:
        root = ElementTree.parse(path).getroot()
    except (ElementTree.ParseError, OSError) as exc:
        raise ConfigError("urdf_path", str(path), f"a well-formed URDF ({exc})") from None
    total = 0.0
    for kind in ("link", "joint"):
        for element in root.iter(kind):
            name = element.get("name", "?")
            for part in element.iter():
                if part is element or part.tag not in _URDF_NUMERIC:
                    continue
                for attr in _URDF_NUMERIC[part.tag]:
                    text = part.get(attr)
                    if text is None:
                        continue
                    field = f"urdf.{kind}s.{name}.{part.tag}.{attr}"
                    try:
                        numbers = [float(v) for v in text.split()]
                    except ValueError:
                        raise ConfigError(field, text, "finite numbers") from None
                    if not all(math.isfinite(v) for v in numbers):
                        raise ConfigError(field, text, "finite numbers")
                    if part.tag == "mass":
                        if len(numbers) != 1 or numbers[0] < 0.0:
                            raise ConfigError(field, text, "one finite number >= 0 [kg]")
                        total += numbers[0]
    return total


def _check_finite_urdf(model: pin.Model, urdf_path: str | os.PathLike) -> None:
    """Refuse NaN/Inf in any inertial, joint origin or frame origin of the parsed URDF."""
    for i in range(1, model.njoints):
        inertia, placement = model.inertias[i], model.jointPlacements[i]
        numbers = np.concatenate(
            (
                [inertia.mass],
                np.ravel(inertia.lever),
                np.ravel(inertia.inertia),
                np.ravel(placement.homogeneous),
            )
        )
        if not np.isfinite(numbers).all():
            raise ConfigError(
                "urdf_path", str(urdf_path), f"finite inertial and origin values (joint {model.names[i]})"
            )
    for frame in model.frames:
        if not np.isfinite(frame.placement.homogeneous).all():
            raise ConfigError("urdf_path", str(urdf_path), f"finite origin values (frame {frame.name})")


def _load_yaml(path_like: str | os.PathLike) -> dict:
    path = Path(path_like)
    if not path.is_file():
        raise ConfigError("flexibility_yaml_path", str(path_like), "an existing YAML file")
    try:
        doc = yaml.load(path.read_text(encoding="utf-8"), Loader=_YamlLoader)  # a SafeLoader
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        detail = " ".join(str(exc).split())
        raise ConfigError("flexibility_yaml_path", str(path_like), f"valid YAML ({detail})") from None
    if not isinstance(doc, dict):
        raise ConfigError(
            "flexibility_yaml_path", str(path_like), "a YAML mapping with keys " + ", ".join(_TOP_KEYS)
        )
    for key in doc:
        if key not in _TOP_KEYS:
            raise ConfigError(str(key), doc[key], "top-level keys " + ", ".join(_TOP_KEYS))
    return doc


def _flexibility(doc: dict, joint_names: tuple[str, ...]) -> JointFlexibility:
    joints = doc.get("joints")
    names = ", ".join(joint_names)
    if not isinstance(joints, dict):
        raise ConfigError("joints", joints, f"a mapping from URDF joint name ({names}) to its parameters")
    for name in joints:
        if name not in joint_names:
            raise ConfigError(f"joints.{name}", joints[name], f"entries for the URDF joints {names} only")
    values: dict[str, list[float]] = {attr: [] for attr, _ in _JOINT_KEYS.values()}
    for name in joint_names:
        entry = joints.get(name)
        if not isinstance(entry, dict):
            raise ConfigError(
                f"joints.{name}",
                entry,
                "a mapping with keys " + ", ".join(_JOINT_KEYS) + " for every URDF joint",
            )
        for key in entry:
            if key not in _JOINT_KEYS:
                raise ConfigError(f"joints.{name}.{key}", entry[key], "keys " + ", ".join(_JOINT_KEYS))
        for key, (attr, positive) in _JOINT_KEYS.items():
            field = f"joints.{name}.{key}"
            if key not in entry:
                raise ConfigError(field, None, "a finite number" + (" > 0" if positive else " >= 0"))
            values[attr].append(_number(field, entry[key], positive=positive, nonnegative=not positive))
    return JointFlexibility(**{attr: np.array(v) for attr, v in values.items()})


def load_robot(
    urdf_path: str | os.PathLike,
    flexibility_yaml_path: str | os.PathLike,
    *,
    end_effector_frame: str | None = None,
    locked_joints: Mapping[str, float] | None = None,
    mass_scale: float = 1.0,
    stiffness_scale: float = 1.0,
    rotor_inertia_scale: float = 1.0,
) -> RobotModel:
    """Build a RobotModel from a URDF (link side) and a flexibility YAML (schema: robots/*.yaml).

    Args:
        urdf_path: URDF file; every movable joint must be a 1-DoF revolute joint.
        flexibility_yaml_path: flexibility YAML with one entry per URDF joint, gravity and optionally
            end_effector_frame and initial_pose_deg.
        end_effector_frame: frame whose origin is the end point; None takes the YAML's end_effector_frame.
        locked_joints: {URDF joint name: position [rad or m]} fixed before anything else (e.g. a gripper's
            fingers, robot_files.lock_joints); the flexibility YAML then lists the remaining joints only.
        mass_scale: factor (> 0) on every link's mass and rotational inertia (model error studies).
        stiffness_scale: factor (> 0) on every k_i.
        rotor_inertia_scale: factor (> 0) on every I_i^r.

    Raises:
        ConfigError: naming the offending field for any missing, malformed or out-of-range input.
    """
    scales = {
        "mass_scale": _number("mass_scale", mass_scale, positive=True),
        "stiffness_scale": _number("stiffness_scale", stiffness_scale, positive=True),
        "rotor_inertia_scale": _number("rotor_inertia_scale", rotor_inertia_scale, positive=True),
    }
    model = _load_urdf(urdf_path, locked_joints)
    doc = _load_yaml(flexibility_yaml_path)
    joint_names = tuple(model.names[1:])
    n = model.nv
    flex = _flexibility(doc, joint_names)
    flex = JointFlexibility(
        stiffness=flex.stiffness * scales["stiffness_scale"],
        damping=flex.damping,
        rotor_inertia=flex.rotor_inertia * scales["rotor_inertia_scale"],
        rotor_damping=flex.rotor_damping,
        gear_ratio=flex.gear_ratio,
    )

    if "gravity_m_s2" not in doc:
        raise ConfigError("gravity_m_s2", None, "a list of 3 finite numbers (world gravity [m/s^2])")
    model.gravity.linear = _vector("gravity_m_s2", doc["gravity_m_s2"], 3)

    initial_pose = None
    if doc.get("initial_pose_deg") is not None:
        initial_pose = np.deg2rad(_vector("initial_pose_deg", doc["initial_pose_deg"], n))

    frame = end_effector_frame if end_effector_frame is not None else doc.get("end_effector_frame")
    frames = [f.name for f in model.frames]
    if not isinstance(frame, str) or not model.existFrame(frame):
        raise ConfigError("end_effector_frame", frame, "one of the URDF frames " + ", ".join(frames))

    s = scales["mass_scale"]
    if s != 1.0:
        for i in range(1, model.njoints):
            inertia = model.inertias[i]
            model.inertias[i] = pin.Inertia(
                inertia.mass * s, np.array(inertia.lever), np.array(inertia.inertia) * s
            )

    robot = RobotModel(model, flex, frame, initial_pose=initial_pose)
    if initial_pose is not None:
        eigenvalues = np.linalg.eigvalsh(robot.mass_matrix(initial_pose))
        if not eigenvalues[0] > 0.0:
            raise ConfigError(
                "urdf_path",
                str(urdf_path),
                f"link inertials giving a positive definite M(theta) at initial_pose_deg "
                f"(smallest eigenvalue {eigenvalues[0]:.3g})",
            )
    return robot


def paper_3r(
    *, mass_scale: float = 1.0, stiffness_scale: float = 1.0, rotor_inertia_scale: float = 1.0
) -> RobotModel:
    """The packaged 3R spatial arm of section 4 (gravity -y, end point A, theta_0 = (-30, 120, -150) deg).

    Keyword arguments are load_robot's scales.
    """
    return load_robot(
        PAPER_3R_URDF,
        PAPER_3R_FLEXIBILITY,
        mass_scale=mass_scale,
        stiffness_scale=stiffness_scale,
        rotor_inertia_scale=rotor_inertia_scale,
    )
