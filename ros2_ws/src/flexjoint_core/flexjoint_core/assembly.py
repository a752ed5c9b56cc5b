"""Build the core objects (robot models, surface, trajectory, plant, controller) from validated parameters.

Used by the ROS nodes at configure time and by the in-process simulation, so both build exactly the same
objects from the same parameter file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .controller import ControllerConfig, ForceSource, ImplicitInverseDynamicsController
from .exceptions import ConfigError
from .gains import Gains
from .plant import FlexJointPlant, PlantState, static_equilibrium
from .robot_model import RobotModel, load_robot
from .surfaces import MapTerms, PlaneConstraint, PlaneCoordinatesTask
from .trajectory import HybridTrajectory, paper_trajectory

ROBOTS_DIR = Path(__file__).resolve().parent / "robots"
DEFAULT_URDF = ROBOTS_DIR / "paper_3r.urdf"
DEFAULT_FLEXIBILITY = ROBOTS_DIR / "paper_3r_flexibility.yaml"
CONFIG_DIR = Path(__file__).resolve().parent / "config"
SURFACE_TOLERANCE_M = 1e-6  # |g(theta_0)| above this: the initial pose is off the constraint surface


def robot_files(params: dict[str, Any]) -> tuple[Path, Path]:
    urdf = Path(params["robot.urdf_path"]) if params["robot.urdf_path"] else DEFAULT_URDF
    flex = Path(params["robot.flexibility_path"]) if params["robot.flexibility_path"] else DEFAULT_FLEXIBILITY
    return urdf, flex


def _flexibility_doc(path: Path) -> dict[str, Any]:
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError("robot.flexibility_path", str(path), "an existing YAML file") from None
    except yaml.YAMLError:
        raise ConfigError("robot.flexibility_path", str(path), "valid YAML") from None
    if not isinstance(doc, dict):
        raise ConfigError("robot.flexibility_path", str(path), "a YAML mapping")
    return doc


def build_robot(
    params: dict[str, Any], *, mass_scale=1.0, stiffness_scale=1.0, rotor_inertia_scale=1.0
) -> RobotModel:
    urdf, flex = robot_files(params)
    frame = _flexibility_doc(flex).get("end_effector_frame", "end_effector")
    return load_robot(
        urdf,
        flex,
        end_effector_frame=frame,
        mass_scale=mass_scale,
        stiffness_scale=stiffness_scale,
        rotor_inertia_scale=rotor_inertia_scale,
    )


def initial_pose(params: dict[str, Any], robot: RobotModel) -> np.ndarray:
    """theta_0 [rad] from `initial_pose_deg`, or the flexibility YAML's `initial_pose_deg`."""
    deg = params["initial_pose_deg"]
    if len(deg) == 1 and math.isnan(deg[0]):
        _, flex = robot_files(params)
        deg = _flexibility_doc(flex).get("initial_pose_deg")
        if deg is None:
            raise ConfigError(
                "initial_pose_deg", "[nan]", f"{robot.n} angles (the flexibility YAML has none)"
            )
    deg = np.asarray(deg, dtype=float)
    if deg.shape != (robot.n,) or not np.all(np.isfinite(deg)):
        raise ConfigError("initial_pose_deg", deg.tolist(), f"{robot.n} finite angles [deg], one per joint")
    return np.radians(deg)


def build_surface(params: dict[str, Any], robot: RobotModel, theta0: np.ndarray):
    """(constraint, task): the plane n.x = offset + rate t with y its tangent coordinates (the paper's case;
    the core's surfaces module has more, e.g. SphereConstraint, for code that builds its own).
    A NaN offset puts the plane through the initial end point.

    Refuses an initial pose off the surface (|g| > SURFACE_TOLERANCE_M).
    """
    kin0 = robot.point_kinematics(theta0, np.zeros(robot.n))
    x0 = kin0.x.copy()
    if robot.n != 3:
        raise ConfigError(
            "robot.urdf_path", robot.n, "3 joints (a point contact on a plane: x is the end point)"
        )
    normal = np.asarray(params["constraint.normal"], dtype=float)
    if normal.shape != (3,) or not np.linalg.norm(normal) > 0:
        raise ConfigError("constraint.normal", normal.tolist(), "3 numbers, not all zero")
    normal = normal / np.linalg.norm(normal)
    offset = params["constraint.offset_m"]
    if math.isnan(offset):
        offset = float(normal @ x0)
    constraint = PlaneConstraint(normal, offset, params["constraint.offset_rate_m_s"])
    task = PlaneCoordinatesTask(_tangent_basis(normal))
    gap = float(np.max(np.abs(constraint.evaluate(kin0, 0.0, MapTerms.empty(constraint.m, robot.n)).value)))
    if gap > SURFACE_TOLERANCE_M:
        raise ConfigError(
            "initial_pose_deg",
            np.degrees(theta0).round(4).tolist(),
            f"a pose on the constraint surface (|g| = {gap:.3g} m > {SURFACE_TOLERANCE_M:g} m)",
        )
    return constraint, task


def _tangent_basis(normal: np.ndarray) -> np.ndarray:
    """Orthonormal tangent basis (3, 2) of a plane; for n = +-x it is (e_y, e_z), the paper's y = (x2, x3)."""
    candidates = np.eye(3)
    t1 = None
    for c in candidates:
        v = c - (c @ normal) * normal
        if np.linalg.norm(v) > 1e-6:
            t1 = v / np.linalg.norm(v)
            break
    if t1 is None:
        raise ConfigError("constraint.normal", normal.tolist(), "a nonzero normal")
    t2 = np.cross(normal, t1)
    t2 /= np.linalg.norm(t2)
    # orient so that for n = (1, 0, 0): t1 = e_y, t2 = e_z
    return np.column_stack([t1, t2])


def build_trajectory(params: dict[str, Any]) -> HybridTrajectory:
    return paper_trajectory(
        T1=params["trajectory.t1_s"],
        T=params["trajectory.t_s"],
        T2=params["trajectory.t2_s"],
        y_start=tuple(params["trajectory.y_start_m"]),
        travel=tuple(params["trajectory.travel_m"]),
        force_n=params["trajectory.force_n"],
    )


def build_gains(params: dict[str, Any], n_motion: int, m: int) -> Gains:
    c, b = params["gains.explicit_c"], params["gains.explicit_b"]
    explicit_c = not (len(c) == 1 and math.isnan(c[0]))
    explicit_b = not (len(b) == 1 and math.isnan(b[0]))
    if explicit_c != explicit_b:
        raise ConfigError("gains.explicit_c", c, "both gains.explicit_c and gains.explicit_b, or neither")
    if explicit_c:
        if len(c) != 5 * n_motion:
            raise ConfigError("gains.explicit_c", c, f"5 x {n_motion} values C1..C5, row-major")
        if len(b) != 3 * m:
            raise ConfigError("gains.explicit_b", b, f"3 x {m} values B1..B3, row-major")
        return Gains.explicit(np.reshape(c, (5, n_motion)), np.reshape(b, (3, m)))
    alpha, beta = params["gains.alpha_rad_s"], params["gains.beta_rad_s"]
    if len(alpha) not in (1, n_motion):
        raise ConfigError("gains.alpha_rad_s", alpha, f"1 or {n_motion} values")
    if len(beta) not in (1, m):
        raise ConfigError("gains.beta_rad_s", beta, f"1 or {m} values")
    alpha_v = np.broadcast_to(np.asarray(alpha, float), (n_motion,))
    beta_v = np.broadcast_to(np.asarray(beta, float), (m,))
    return Gains.itae(alpha_v, beta_v, integral=params["gains.integral"])


@dataclass
class PlantSetup:
    robot: RobotModel
    plant: FlexJointPlant
    state0: PlantState
    constraint: Any
    task: Any


def build_plant(params: dict[str, Any]) -> PlantSetup:
    robot = build_robot(params)
    theta0 = initial_pose(params, robot)
    constraint, task = build_surface(params, robot, theta0)
    plant = FlexJointPlant(robot, constraint, h_s=params["h_s"], substeps=params["substeps"])
    return PlantSetup(robot, plant, static_equilibrium(robot, theta0), constraint, task)


def build_controller(
    params: dict[str, Any], trajectory: HybridTrajectory
) -> ImplicitInverseDynamicsController:
    model = build_robot(
        params,
        mass_scale=params["model_error.mass_scale"],
        stiffness_scale=params["model_error.stiffness_scale"],
        rotor_inertia_scale=params["model_error.rotor_inertia_scale"],
    )
    theta0 = initial_pose(params, model)
    constraint, task = build_surface(params, model, theta0)
    gains = build_gains(params, task.dim, constraint.m)
    limit = params["torque_limit_nm"]
    if len(limit) not in (1, model.n):
        raise ConfigError("torque_limit_nm", limit, f"1 or {model.n} values")
    config = ControllerConfig(
        h_s=params["h_s"],
        gains=gains,
        force_source=ForceSource.parse(params["force_source"]),
        tolerance=params["tolerance"],
        max_iterations=params["max_iterations"],
        torque_limit_nm=None if all(math.isinf(v) for v in limit) else tuple(limit),
        warm_start=params["warm_start"],
    )
    return ImplicitInverseDynamicsController(model, constraint, task, trajectory, config)
