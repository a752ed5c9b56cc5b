"""Bumpless (re)start of the controller from one measured state: where the command generators start.

`ImplicitInverseDynamicsController.reset(t, theta, theta_dot, lambda, y_ddot, y_dddot, lambda_dot)` starts the
command acceleration z at y'' with rate y''', and the command force Gamma at the measured lambda with rate
lambda'. Taken from the controller's own model at the measured state,

    M theta'' = -(Q + D (theta' - psi') + K (theta - psi) + E^T lambda)           eq (1) solved for theta''
    y''       = P theta'' + P' theta' + H'                                        eq (5) differentiated

the consistent rotor positions of eq (26) (computed from z_k = y'', Gamma_k = lambda) equal the measured psi
when the model is exact, so the first torque continues the torque the plant is holding. The rates y''' and
lambda' need the torque T the plant holds (eq 2 gives psi''): with it, `restart_point` integrates the
model's constrained dynamics (eq 30 on the controller's model and surface) two small steps delta from the
measured state and takes second-order differences of y'' and lambda. Without the rates (zero-rate start) the
first commands do not continue the motion's rate, and the torque steps by tens to hundreds of N m after an
outage (docs/reliability.md); with them the step stays within the run's own sample-to-sample changes.

ROS-free; allocates (a restart is not per sample).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .compiled import AnyController
from .contact import constrained_accelerations
from .plant import FlexJointPlant, PlantState
from .surfaces import MapTerms

__all__ = ["RESTART_DELTA_S", "RestartPoint", "restart_point", "task_acceleration"]

RESTART_DELTA_S = 1e-5  # step of the differences [s]: small against 1/omega of the springs (~1e-3 s)


@dataclass(frozen=True)
class RestartPoint:
    """Where the command generators restart: y'' [m/s^2], y''' [m/s^3] (n - m,), lambda [N], lambda' [N/s]."""

    y_ddot: np.ndarray
    y_dddot: np.ndarray | None
    lambda_n: np.ndarray
    lambda_dot: np.ndarray | None


def task_acceleration(
    controller: AnyController,
    t_s: float,
    theta: np.ndarray,
    theta_dot: np.ndarray,
    psi: np.ndarray,
    psi_dot: np.ndarray,
    lambda_measured: np.ndarray,
) -> np.ndarray:
    """y'' [m/s^2] (n - m,) of the controller's model at a measured state and contact force lambda [N] (m,).

    theta, psi [rad], theta_dot, psi_dot [rad/s] at time t_s [s].
    """
    model, n, m = controller.model, controller.n, controller.m
    kin = model.point_kinematics(theta, theta_dot)
    g = controller.constraint.evaluate(kin, t_s, MapTerms.empty(m, n))
    y = controller.task.evaluate(kin, t_s, MapTerms.empty(n - m, n))
    f = -(
        model.nonlinear_effects(theta, theta_dot)
        + model.D * (theta_dot - psi_dot)
        + model.K * (theta - psi)
        + g.jac.T @ np.asarray(lambda_measured, dtype=float)
    )
    theta_ddot = np.linalg.solve(model.mass_matrix(theta), f)
    return y.jac @ theta_ddot + y.jac_dot @ theta_dot + y.rate_dot


def _model_point(
    controller: AnyController, state: PlantState
) -> tuple[np.ndarray, np.ndarray]:
    """(y'', lambda) of the model at a state, lambda from the model's own constraint (eq 28 / 30)."""
    model, n, m = controller.model, controller.n, controller.m
    kin = model.point_kinematics(state.theta, state.theta_dot)
    g = controller.constraint.evaluate(kin, state.t_s, MapTerms.empty(m, n))
    f = -(
        model.nonlinear_effects(state.theta, state.theta_dot)
        + model.D * (state.theta_dot - state.psi_dot)
        + model.K * (state.theta - state.psi)
    )
    _, lam = constrained_accelerations(model.mass_matrix(state.theta), g.jac, f, g.jac_dot @ state.theta_dot
                                       + g.rate_dot)
    y_ddot = task_acceleration(controller, state.t_s, state.theta, state.theta_dot, state.psi, state.psi_dot,
                               lam)
    return y_ddot, lam


def restart_point(
    controller: AnyController,
    t_s: float,
    theta: np.ndarray,
    theta_dot: np.ndarray,
    psi: np.ndarray,
    psi_dot: np.ndarray,
    lambda_measured: np.ndarray,
    torque_held: np.ndarray | None,
    *,
    delta_s: float = RESTART_DELTA_S,
) -> RestartPoint:
    """The generators' start at a measured state: y'' from the measured force, and, when the torque the plant
    holds is known, the rates y''' and lambda' of the model's motion under that torque (central differences
    over two RK4 steps of delta_s of eq (30) on the controller's model and surface).

    Returns rates None when torque_held is None (then reset() starts with zero rates).
    """
    lam = np.asarray(lambda_measured, dtype=float)
    y_ddot = task_acceleration(controller, t_s, theta, theta_dot, psi, psi_dot, lam)
    if torque_held is None:
        return RestartPoint(y_ddot, None, lam.copy(), None)
    torque = np.asarray(torque_held, dtype=float)
    state = PlantState(np.array(theta, float), np.array(theta_dot, float), np.array(psi, float),
                       np.array(psi_dot, float), float(t_s), 0)
    model_plant = FlexJointPlant(controller.model, controller.constraint, h_s=delta_s, substeps=1)
    one = model_plant.step(state, torque)
    two = model_plant.step(one, torque)
    (y0, l0), (y1, l1), (y2, l2) = (_model_point(controller, s) for s in (state, one, two))
    # second-order one-sided differences: f'(0) = (-3 f0 + 4 f1 - f2) / (2 delta)
    return RestartPoint(y_ddot, (4.0 * y1 - 3.0 * y0 - y2) / (2.0 * delta_s), lam.copy(),
                        (4.0 * l1 - 3.0 * l0 - l2) / (2.0 * delta_s))
