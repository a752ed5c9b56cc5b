"""The compiled plant: eq (30) and its RK4 integration under zero-order hold in one native call per period.

`CompiledPlant` is a `plant.FlexJointPlant` (same constructor, checks, outputs) whose `step`,
`accelerations` and `contact_force` run in C++ (ros2_ws/src/flexjoint_kernels/src/plant.cpp) with the same
arithmetic: the link rows by the Cholesky elimination of contact.py, the rotor rows diagonal, `substeps`
classical RK4 steps per period with the torque held. Energy and constraint violation are the inherited
Python methods (outputs, not on the per-sample path of the integrator).

`make_plant(..., implementation="compiled" | "python")` picks one; "compiled" without the extension, or with
a constraint kind the kernels do not implement, raises ConfigError (no silent fallback).
"""

from __future__ import annotations

import numpy as np

from .exceptions import ConfigError
from .kernels import load_kernels, native_maps, native_robot
from .plant import FlexJointPlant, PlantState
from .robot_model import RobotModel
from .surfaces import ConstraintModel

__all__ = ["CompiledPlant", "make_plant"]


class CompiledPlant(FlexJointPlant):
    """FlexJointPlant integrated by the native kernel (see the module docstring)."""

    def __init__(
        self, robot: RobotModel, constraint: ConstraintModel | None, *, h_s: float, substeps: int = 4
    ) -> None:
        super().__init__(robot, constraint, h_s=h_s, substeps=substeps)
        k = load_kernels()
        self._kernels = k
        self._native = k.Plant(
            native_robot(robot), native_maps(constraint, None, robot.n), self.h_s, self.substeps
        )

    def _accel(self, theta, theta_dot, psi, psi_dot, torque, t):
        """theta_dd, psi_dd, lambda of eq (30) at one state (the native evaluation)."""
        y = np.concatenate((theta, theta_dot, psi, psi_dot))
        tau = np.broadcast_to(np.asarray(torque, dtype=float), (self._n,))
        try:
            return self._native.accelerations(y, tau, float(t))
        except self._kernels.LinAlgError as exc:
            raise np.linalg.LinAlgError(str(exc)) from None

    def step(self, state: PlantState, torque: np.ndarray) -> PlantState:
        """As FlexJointPlant.step: one period h_s, torque held, RK4; a new state (views of one array)."""
        tau = np.array(torque, dtype=float)
        if tau.shape != (self._n,) or not np.isfinite(tau).all():
            raise ValueError(f"torque: got {tau!r}; accepted: {self._n} finite values [N m]")
        y = np.concatenate((state.theta, state.theta_dot, state.psi, state.psi_dot))
        y_next = np.empty_like(y)
        try:
            self._native.step(y, tau, float(state.t_s), y_next)
        except self._kernels.LinAlgError as exc:
            raise np.linalg.LinAlgError(str(exc)) from None
        s0, s1, s2, s3 = self._slices
        return PlantState(
            theta=y_next[s0],
            theta_dot=y_next[s1],
            psi=y_next[s2],
            psi_dot=y_next[s3],
            t_s=state.t_s + self.h_s,
            step=state.step + 1,
        )


def make_plant(
    robot: RobotModel,
    constraint: ConstraintModel | None,
    *,
    h_s: float,
    substeps: int = 4,
    implementation: str = "compiled",
) -> FlexJointPlant:
    """The plant of the given implementation: "compiled" (native kernel) or "python" (FlexJointPlant)."""
    if implementation == "compiled":
        return CompiledPlant(robot, constraint, h_s=h_s, substeps=substeps)
    if implementation == "python":
        return FlexJointPlant(robot, constraint, h_s=h_s, substeps=substeps)
    raise ConfigError("implementation", implementation, "compiled | python")
