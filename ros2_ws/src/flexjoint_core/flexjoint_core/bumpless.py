"""Bumpless (re)start of the controller from one measured state: the task acceleration y'' to start z from.

`ImplicitInverseDynamicsController.reset(t, theta, theta_dot, lambda,
y_ddot)` starts the command acceleration z at y_ddot and the command force Gamma at the measured lambda. With
y_ddot the acceleration the controller's own model gives at the measured state,

    M theta'' = -(Q + D (theta' - psi') + K (theta - psi) + E^T lambda)           eq (1) solved for theta''
    y''       = P theta'' + P' theta' + H'                                        eq (5) differentiated

the consistent rotor positions of eq (26) (computed from z_k = y'', Gamma_k = lambda) equal the measured psi
when the model is exact, so the first torque continues the torque the plant is holding: a bumpless start.

Measured against y'' by a backward difference of y' over the last two states (in-process emulation of
the ideal scenario with 1 % of the states lost, and with a 30-sample outage; docs/reliability.md): the torque
jumps at the restarts are alike (after one lost sample the jump is the correction of the rotor over-speed
the held torque caused, made in one sample by eq (17)); the model's estimate tracks as well or better and
needs one state, not two, so a restarted controller answers its first state.
"""

from __future__ import annotations

import numpy as np

from .controller import ImplicitInverseDynamicsController
from .surfaces import MapTerms


def task_acceleration(
    controller: ImplicitInverseDynamicsController,
    t_s: float,
    theta: np.ndarray,
    theta_dot: np.ndarray,
    psi: np.ndarray,
    psi_dot: np.ndarray,
    lambda_measured: np.ndarray,
) -> np.ndarray:
    """y'' [m/s^2] (n - m,) of the controller's model at a measured state and contact force lambda [N] (m,).

    theta, psi [rad], theta_dot, psi_dot [rad/s] at time t_s [s]. Allocates (a restart is not per sample).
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
