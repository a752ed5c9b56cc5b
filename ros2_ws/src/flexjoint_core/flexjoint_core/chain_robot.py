"""Flexible-joint serial chains of n joints, built like the paper's 3R (section 4), for scaling studies.

Geometry (world y vertical, gravity -y, as in paper_3r.urdf): joint 1 turns about the world y axis at the
origin, link 1 is the vertical rod of height 0.25 m; links 2..n are rods along their own x axis, of equal
length reach / (n - 1), so that every chain reaches as far as the 3R (reach 2 m). Joint axes (in the
child link's frame): 1: y, 2: z, 3: z, then alternating y, z, y, ... from joint 4 on, so that a chain of
more than 3 joints leaves the vertical plane of joint 1 (a spatial chain). With n = 3 the chain is the
paper's 3R (same axes, lengths, masses, inertias and flexibility).

Masses scale with the link length: the rods' line density goes linearly from 8.6 kg/m (link 2) to 4.3 kg/m
(link n), the motor of joint j >= 2 (0.4 kg -> 0.2 kg per metre of link, times the link length; a point
mass at the joint) is carried by the preceding link, merged into its inertial (parallel axis theorem), as
in paper_3r.urdf; link 1 is the paper's 18 kg rod plus the motor of joint 2. Flexibility like the paper's:
k = 5000 N m/rad, no damping, gear ratio 100, rotor inertias 4e-5 kg m^2 (joint 1) and 5e-5 -> 2.3e-5 kg m^2
(joints 2..n).

Set-up of the scaling scenario (`chain_setup`): one contact constraint, the plane x1 = x1_0 through the end
point at the initial pose, and n - 1 task coordinates: the end point's 2 plane coordinates (x2, x3) and the
joint angles theta_4 .. theta_n (`surfaces.JointCoordinatesTask`). The desired motion: the joint
coordinates held at their initial values, a small cycloidal move along the plane, and the contact force
rising on a cycloid to a constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .exceptions import ConfigError
from .robot_model import PointKinematics, RobotModel, load_robot
from .surfaces import JointCoordinatesTask, PlaneConstraint, PlaneCoordinatesTask, StackedTask
from .trajectory import HybridTrajectory, Profile, Segment, SegmentKind

__all__ = [
    "ChainRobotModel",
    "ChainSetup",
    "ChainSpec",
    "JointStateKinematics",
    "chain_axes",
    "chain_flexibility_yaml",
    "chain_initial_pose_deg",
    "chain_setup",
    "chain_urdf",
    "load_chain",
    "write_chain",
]

_AXES = {"y": "0 1 0", "z": "0 0 1"}


@dataclass(frozen=True)
class ChainSpec:
    """Parameters of an n-joint chain (defaults: the paper's 3R values, spread over the links).

    Attributes:
        n_joints: n >= 3.
        base_height_m: length of the vertical link 1 [m].
        reach_m: total length of links 2..n [m].
        base_mass_kg: mass of link 1 [kg].
        line_density_kg_m: (link 2, link n) rod mass per length [kg/m], linear in between.
        motor_mass_kg: (joint 2, joint n) motor and gear box mass [kg] for a 1 m link, linear in between;
            times the link length ratio reach / (n - 1) / 1 m.
        stiffness_n_m_per_rad: k_i of every joint.
        rotor_inertia_kg_m2: (joint 1, joint 2, joint n) I_i^r [kg m^2], linear over joints 2..n.
        gear_ratio: r_i of every joint.
    """

    n_joints: int
    base_height_m: float = 0.25
    reach_m: float = 2.0
    base_mass_kg: float = 18.0
    line_density_kg_m: tuple[float, float] = (8.6, 4.3)
    motor_mass_kg: tuple[float, float] = (0.4, 0.2)
    stiffness_n_m_per_rad: float = 5000.0
    rotor_inertia_kg_m2: tuple[float, float, float] = (4.0e-5, 5.0e-5, 2.3e-5)
    gear_ratio: float = 100.0

    def __post_init__(self) -> None:
        n = self.n_joints
        if isinstance(n, bool) or not isinstance(n, int) or not 3 <= n <= 64:
            raise ConfigError("n_joints", n, "an integer 3..64")
        for field in ("base_height_m", "reach_m", "base_mass_kg", "stiffness_n_m_per_rad", "gear_ratio"):
            value = getattr(self, field)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise ConfigError(field, value, "a finite number > 0")

    @property
    def link_length_m(self) -> float:
        """Length of each of links 2..n [m]."""
        return self.reach_m / (self.n_joints - 1)


def _interp(ends: tuple[float, float], count: int) -> np.ndarray:
    return np.linspace(ends[0], ends[1], count) if count > 1 else np.array([ends[0]])


def chain_axes(n: int) -> list[str]:
    """Joint axis names ('y' or 'z', in the child link frame): y, z, z, then y, z, y, ... from joint 4."""
    return ["y", "z", "z"] + ["y" if (j - 4) % 2 == 0 else "z" for j in range(4, n + 1)]


def _link_inertials(spec: ChainSpec) -> list[tuple[float, tuple[float, float, float], float]]:
    """Per link 1..n: (mass [kg], COM (x, y, z) in the link frame [m], I about the COM perpendicular to the
    rod [kg m^2]); the motor of joint j + 1 is merged into link j as a point mass at its far end."""
    n, L = spec.n_joints, spec.link_length_m
    density = _interp(spec.line_density_kg_m, n - 1)  # links 2..n
    motors = _interp(spec.motor_mass_kg, n - 1) * L  # joints 2..n: for a 1 m link, times L [m]
    out = []
    # link 1: vertical rod along y plus the motor of joint 2 at its top
    h, m_rod, m_mot = spec.base_height_m, spec.base_mass_kg, motors[0]
    mass = m_rod + m_mot
    c = (m_rod * h / 2 + m_mot * h) / mass
    inertia = m_rod * h**2 / 12 + m_rod * (h / 2 - c) ** 2 + m_mot * (h - c) ** 2
    out.append((mass, (0.0, c, 0.0), inertia))
    for i in range(2, n + 1):  # link i: rod along x of length L, plus the motor of joint i + 1 at x = L
        m_rod = float(density[i - 2]) * L
        m_mot = float(motors[i - 1]) if i < n else 0.0
        mass = m_rod + m_mot
        c = (m_rod * L / 2 + m_mot * L) / mass
        inertia = m_rod * L**2 / 12 + m_rod * (L / 2 - c) ** 2 + m_mot * (L - c) ** 2
        out.append((mass, (c, 0.0, 0.0), inertia))
    return out


def chain_urdf(spec: ChainSpec) -> str:
    """URDF text of the chain (link side only): joints joint1..jointn, end point frame `end_effector`."""
    n, L = spec.n_joints, spec.link_length_m
    axes = chain_axes(n)
    inertials = _link_inertials(spec)
    lines = [
        '<?xml version="1.0"?>',
        f"<!-- {n}-joint flexible chain generated by flexjoint_core.chain_robot (link side only) -->",
        f'<robot name="chain_{n}">',
        '  <link name="base_link"/>',
    ]
    parent = "base_link"
    for j in range(1, n + 1):
        if j == 1:
            origin = "0 0 0"
        elif j == 2:
            origin = f"0 {spec.base_height_m:.15g} 0"
        else:
            origin = f"{L:.15g} 0 0"
        mass, com, inertia = inertials[j - 1]
        # rods: no inertia about their own axis (as in paper_3r.urdf)
        if j == 1:
            ixx, iyy, izz = inertia, 0.0, inertia
        else:
            ixx, iyy, izz = 0.0, inertia, inertia
        lines += [
            f'  <joint name="joint{j}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="link{j}"/>',
            f'    <origin xyz="{origin}" rpy="0 0 0"/>',
            f'    <axis xyz="{_AXES[axes[j - 1]]}"/>',
            '    <limit lower="-3.14159265358979" upper="3.14159265358979" effort="1000" velocity="10"/>',
            "  </joint>",
            f'  <link name="link{j}">',
            "    <inertial>",
            f'      <origin xyz="{com[0]:.15g} {com[1]:.15g} {com[2]:.15g}" rpy="0 0 0"/>',
            f'      <mass value="{mass:.15g}"/>',
            f'      <inertia ixx="{ixx:.15g}" ixy="0" ixz="0" iyy="{iyy:.15g}" iyz="0" izz="{izz:.15g}"/>',
            "    </inertial>",
            "  </link>",
        ]
        parent = f"link{j}"
    lines += [
        '  <joint name="end_effector_joint" type="fixed">',
        f'    <parent link="link{n}"/>',
        '    <child link="end_effector"/>',
        f'    <origin xyz="{L:.15g} 0 0" rpy="0 0 0"/>',
        "  </joint>",
        '  <link name="end_effector"/>',
        "</robot>",
    ]
    return "\n".join(lines) + "\n"


def chain_initial_pose_deg(n: int) -> list[float]:
    """theta_0 [deg]: the paper's (-30, 120, -150) for n = 3. For n > 3 the elbow bend of -150 deg is shared
    by joint 3 and the later z joints, and the y joints are bent by 10 deg (alternating sign): a regular
    pose (cond [E; P] < 30 for n <= 12) with the end point 0.3 m (n = 3) to 1 m in front of the base."""
    axes = chain_axes(n)
    pitch = [j for j in range(3, n + 1) if axes[j - 1] == "z"]
    pose = [-30.0, 120.0] + [0.0] * (n - 2)
    for j in pitch:
        pose[j - 1] = -150.0 / len(pitch)
    sign = 1.0
    for j in range(4, n + 1):
        if axes[j - 1] == "y":
            pose[j - 1] = 10.0 * sign
            sign = -sign
    return pose


def chain_flexibility_yaml(spec: ChainSpec) -> str:
    """Flexibility YAML text (schema of robots/paper_3r_flexibility.yaml) for the chain."""
    n = spec.n_joints
    rotor = np.concatenate(([spec.rotor_inertia_kg_m2[0]], _interp(spec.rotor_inertia_kg_m2[1:], n - 1)))
    pose = ", ".join(f"{v:.15g}" for v in chain_initial_pose_deg(n))
    lines = [
        f"# {n}-joint flexible chain generated by flexjoint_core.chain_robot",
        "end_effector_frame: end_effector",
        f"initial_pose_deg: [{pose}]",
        "gravity_m_s2: [0.0, -9.81, 0.0]",
        "joints:",
    ]
    for j in range(1, n + 1):
        lines += [
            f"  joint{j}:",
            f"    stiffness_n_m_per_rad: {spec.stiffness_n_m_per_rad:.15g}",
            "    damping_n_m_s_per_rad: 0.0",
            f"    rotor_inertia_kg_m2: {float(rotor[j - 1]):.15g}",
            "    rotor_damping_n_m_s_per_rad: 0.0",
            f"    gear_ratio: {spec.gear_ratio:.15g}",
        ]
    return "\n".join(lines) + "\n"


def write_chain(spec: ChainSpec, directory: str | Path) -> tuple[Path, Path]:
    """Write chain_<n>.urdf and chain_<n>_flexibility.yaml into `directory` (created); return their paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    urdf = directory / f"chain_{spec.n_joints}.urdf"
    flex = directory / f"chain_{spec.n_joints}_flexibility.yaml"
    urdf.write_text(chain_urdf(spec))
    flex.write_text(chain_flexibility_yaml(spec))
    return urdf, flex


JointStateKinematics = PointKinematics
"""Former name of the kinematics that carry theta: every RobotModel's point_kinematics now do."""


class ChainRobotModel(RobotModel):
    """A RobotModel built from a generated chain. Its point_kinematics are RobotModel's (they carry theta,
    so tasks may use joint coordinates); the class stays for the callers that name it."""

    @classmethod
    def from_model(cls, robot: RobotModel) -> ChainRobotModel:
        """The same robot (Pinocchio model shared, new data) as a ChainRobotModel."""
        return cls(
            robot.pin_model, robot.flexibility, robot.end_effector_frame, initial_pose=robot.initial_pose
        )


def load_chain(
    spec: ChainSpec | int,
    directory: str | Path,
    *,
    mass_scale: float = 1.0,
    stiffness_scale: float = 1.0,
    rotor_inertia_scale: float = 1.0,
) -> ChainRobotModel:
    """Write the chain's files into `directory` and load them (scales as load_robot's)."""
    spec = ChainSpec(spec) if isinstance(spec, int) else spec
    urdf, flex = write_chain(spec, directory)
    model = load_robot(
        urdf,
        flex,
        mass_scale=mass_scale,
        stiffness_scale=stiffness_scale,
        rotor_inertia_scale=rotor_inertia_scale,
    )
    return ChainRobotModel.from_model(model)


@dataclass
class ChainSetup:
    """The scaling scenario of one chain: robot, surface, task, desired trajectory, initial pose."""

    robot: ChainRobotModel
    constraint: PlaneConstraint
    task: StackedTask
    trajectory: HybridTrajectory
    theta0: np.ndarray  # [rad]
    x0: np.ndarray  # end point at theta0 [m]


def _cycloid_profile(name: str, v0: float, dv: float, t_hold: float, t_move: float) -> Profile:
    inf = math.inf
    if dv == 0.0:
        return Profile([Segment(SegmentKind.CONSTANT, 0.0, inf, v0, v0)], name=name)
    return Profile(
        [
            Segment(SegmentKind.CONSTANT, 0.0, t_hold, v0, v0),
            Segment(SegmentKind.CYCLOIDAL, t_hold, t_move, v0, v0 + dv),
            Segment(SegmentKind.CONSTANT, t_hold + t_move, inf, v0 + dv, v0 + dv),
        ],
        name=name,
    )


def chain_setup(
    spec: ChainSpec | int,
    directory: str | Path,
    *,
    travel_m: tuple[float, float] = (0.05, -0.05),
    force_n: float = 20.0,
    t_hold_s: float = 0.05,
    t_move_s: float = 0.5,
    **scales: float,
) -> ChainSetup:
    """Robot, plane constraint x1 = x1_0 through the initial end point, task (x2, x3, theta_4..theta_n) and
    the desired motion: the plane coordinates start at the initial end point (no initial error), hold for
    t_hold_s, move by travel_m on a cycloid over t_move_s and hold; the joint coordinates stay at theta_0;
    the contact force rises on a cycloid 0 -> force_n over t_hold_s, then stays constant.
    """
    spec = ChainSpec(spec) if isinstance(spec, int) else spec
    robot = load_chain(spec, directory, **scales)
    n = robot.n
    theta0 = np.array(robot.initial_pose, dtype=float)
    x0 = robot.end_point(theta0)
    constraint = PlaneConstraint((1.0, 0.0, 0.0), float(x0[0]))
    plane = PlaneCoordinatesTask([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    joints = JointCoordinatesTask(range(3, n), n)
    task = StackedTask([plane, joints] if joints.dim else [plane])
    motion = [
        _cycloid_profile("x2", float(x0[1]), travel_m[0], t_hold_s, t_move_s),
        _cycloid_profile("x3", float(x0[2]), travel_m[1], t_hold_s, t_move_s),
    ] + [_cycloid_profile(f"theta{i + 1}", float(theta0[i]), 0.0, t_hold_s, t_move_s) for i in range(3, n)]
    inf = math.inf
    force = Profile(
        [
            Segment(SegmentKind.CYCLOIDAL, 0.0, t_hold_s, 0.0, force_n),
            Segment(SegmentKind.CONSTANT, t_hold_s, inf, force_n, force_n),
        ],
        name="lambda",
    )
    return ChainSetup(robot, constraint, task, HybridTrajectory(motion, [force]), theta0, x0)
