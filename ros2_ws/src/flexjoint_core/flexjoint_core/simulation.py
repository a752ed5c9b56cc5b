"""Plant and controller in one loop, without ROS: the reference for the ROS run, the tests and the benchmarks.

Sample k: the plant's state at t_k (and its true contact force, as a sensor would give it) goes to the
controller, whose torque T_{k+1} the plant holds over [t_k, t_{k+1}]. The same order as the ROS lockstep mode.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import parameters
from .assembly import CONFIG_DIR, build_controller, build_plant, build_trajectory, motion_start
from .exceptions import ConfigError
from .surface_assembly import task_row_kinds


@dataclass
class SimulationResult:
    """Time histories, one row per sample k = 0..N-1 (the torque row k is T_{k+1}, applied after t_k)."""

    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    psi: np.ndarray
    psi_dot: np.ndarray
    contact_force: np.ndarray  # plant's true lambda at t_k [N]
    torque: np.ndarray
    y: np.ndarray
    y_dot: np.ndarray
    y_desired: np.ndarray
    lambda_used: np.ndarray
    lambda_desired: np.ndarray
    z: np.ndarray
    gamma: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    compute_time_s: np.ndarray
    constraint_violation_m: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def save_npz(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: v for k, v in self.__dict__.items() if isinstance(v, np.ndarray)}
        np.savez_compressed(path, **arrays, meta=np.array(repr(self.meta)))
        return path


def scenario_path(name_or_path: str | Path) -> Path:
    """A packaged scenario name (`ideal`, `model_error`, ...) or a path to a parameter file."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        return p
    return CONFIG_DIR / f"{name_or_path}.yaml"


def scenario_names() -> list[str]:
    return sorted(p.stem for p in CONFIG_DIR.glob("*.yaml"))


def load_params(name_or_path: str | Path, overrides: dict[str, dict[str, Any]] | None = None):
    """Validated parameters of each node for a scenario file, with optional per-node overrides.

    An override under the node `/**` applies to every node whose table declares the parameter, as `/**` in
    the file does; an unknown node is refused."""
    raw = parameters.load_scenario_file(scenario_path(name_or_path))
    tables = parameters.NODE_TABLES
    for node, values in (overrides or {}).items():
        if node == "/**":
            for name, value in values.items():
                declared = [n for n, table in tables.items() if any(s.name == name for s in table)]
                if not declared:
                    raise ConfigError(name, value, "a parameter of " + ", ".join(tables))
                for n in declared:
                    raw[n][name] = value
        elif node in tables:
            raw[node].update(values)
        else:
            raise ConfigError("node", node, " | ".join(("/**", *tables)))
    return {
        node: parameters.validate(parameters.NODE_TABLES[node], raw[node]) for node in parameters.NODE_TABLES
    }


def simulate(
    name_or_path: str | Path, overrides: dict[str, dict[str, Any]] | None = None
) -> SimulationResult:
    """Run a scenario in process and return its time histories."""
    params = load_params(name_or_path, overrides)
    pp, cp, tp = params["flexjoint_plant"], params["flexjoint_controller"], params["flexjoint_trajectory"]
    setup = build_plant(pp)
    y0 = motion_start(setup.task, setup.robot, setup.state0.theta)  # for NaN start values (kind segments)
    trajectory = build_trajectory(tp, motion_start=y0, force_dim=setup.constraint.m)
    controller = build_controller(cp, trajectory)
    plant, state = setup.plant, setup.state0
    n, m = setup.robot.n, setup.constraint.m
    h = pp["h_s"]
    steps = int(round(pp["duration_s"] / h)) + 1
    H = {
        "theta": (n,),
        "theta_dot": (n,),
        "psi": (n,),
        "psi_dot": (n,),
        "contact_force": (m,),
        "torque": (n,),
        "y": (n - m,),
        "y_dot": (n - m,),
        "y_desired": (n - m,),
        "lambda_used": (m,),
        "lambda_desired": (m,),
        "z": (n - m,),
        "gamma": (m,),
    }
    hist = {k: np.zeros((steps, *shape)) for k, shape in H.items()}
    iterations = np.zeros(steps, dtype=np.int32)
    residual = np.zeros(steps)
    compute = np.zeros(steps)
    drift = np.zeros(steps)
    t = np.arange(steps) * h

    lam = plant.contact_force(state)
    controller.reset(0.0, state.theta, state.theta_dot, lam)
    wall0 = time.perf_counter()
    for k in range(steps):
        t_k = k * h
        lam = plant.contact_force(state)
        res = controller.step(k, t_k, state.theta, state.theta_dot, state.psi, state.psi_dot, lam)
        hist["theta"][k] = state.theta
        hist["theta_dot"][k] = state.theta_dot
        hist["psi"][k] = state.psi
        hist["psi_dot"][k] = state.psi_dot
        hist["contact_force"][k] = lam
        hist["torque"][k] = res.torque
        hist["y"][k] = res.y
        hist["y_dot"][k] = res.y_dot
        hist["y_desired"][k] = res.y_desired
        hist["lambda_used"][k] = res.lambda_used
        hist["lambda_desired"][k] = res.lambda_desired
        hist["z"][k] = res.z
        hist["gamma"][k] = res.gamma
        iterations[k] = res.iterations
        residual[k] = res.residual
        compute[k] = res.compute_time_s
        drift[k] = plant.constraint_violation(state)
        if k + 1 < steps:
            state = plant.step(state, res.torque)
    wall = time.perf_counter() - wall0
    meta = {
        "scenario": str(name_or_path),
        "force_source": cp["force_source"],
        "integral": cp["gains.integral"],
        "model_error": {k: cp[k] for k in cp if k.startswith("model_error.")},
        "h_s": h,
        "duration_s": pp["duration_s"],
        "substeps": pp["substeps"],
        "wall_time_s": wall,
        "iteration_histogram": dict(sorted(controller.iteration_counts.items())),
        "joint_names": list(setup.robot.joint_names),
        "task_rows": list(task_row_kinds(controller.task)),
        "boundaries_s": sorted({b for p in (*trajectory.motion, *trajectory.force) for b in p.boundaries}),
    }
    return SimulationResult(
        t=t,
        iterations=iterations,
        residual=residual,
        compute_time_s=compute,
        constraint_violation_m=drift,
        meta=meta,
        **hist,
    )
