"""The simulated robot: constrained flexible-joint dynamics, eq (30), and its fixed-step integrator.

Eq (30) of the paper, with F^c = E^T lambda on the left of eq (1) and I = diag(r_i^2 I_i^r):

    [ M  0  E^T ] [ theta_dd ]   [ -Q - D (theta_dot - psi_dot) - K (theta - psi)                ]
    [ 0  I  0   ] [ psi_dd   ] = [ T - D^r psi_dot + D (theta_dot - psi_dot) + K (theta - psi)    ]
    [ E  0  0   ] [ lambda   ]   [ -E_dot theta_dot - G_dot                                      ]

The rotor row is diagonal and decoupled; the link rows are solved for (theta_dd, lambda) by
`contact.constrained_accelerations` (one Cholesky factorisation of M, lambda from the m x m system
E M^-1 E^T), never by inverting the KKT matrix.

Integrator. Each sampling period h_s is covered by `substeps` classical fourth-order Runge-Kutta steps on
(theta, theta_dot, psi, psi_dot), with the torque held constant over the period (zero-order hold, as a
digital controller applies it). RK4 is used instead of the paper's predictor-corrector because it is
self-starting: a multistep predictor-corrector builds each step from a history of past derivatives, and at
every sample the held torque jumps, so that history straddles a discontinuity of the right-hand side and
the method loses its order (or must be restarted, with a lower-order starter, at every sample). RK4 uses
only the current state and derivatives inside the period, where the right-hand side is smooth; it costs a
fixed four evaluations per substep (no corrector iterations, predictable run time for a real-time loop),
and it is fourth-order accurate. The acceleration-level constraint is integrated as is (no stabilisation):
|g| and |E theta_dot + G| drift only by the truncation error, which `constraint_violation` lets one watch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral

import numpy as np

from .contact import constrained_accelerations
from .exceptions import ConfigError
from .robot_model import RobotModel
from .surfaces import ConstraintModel, MapTerms

__all__ = ["FlexJointPlant", "PlantState", "static_equilibrium"]


@dataclass
class PlantState:
    """State of the flexible-joint robot at one instant.

    Attributes:
        theta: (n,) link angles [rad].
        theta_dot: (n,) link rates [rad/s].
        psi: (n,) rotor angles divided by the gear ratio [rad]; theta - psi is the spring deflection.
        psi_dot: (n,) their rates [rad/s].
        t_s: time [s].
        step: number of sampling periods integrated since the start.
    """

    theta: np.ndarray
    theta_dot: np.ndarray
    psi: np.ndarray
    psi_dot: np.ndarray
    t_s: float = 0.0
    step: int = 0


class FlexJointPlant:
    """Forward dynamics of eq (30) and its RK4 integration over sampling periods of length h_s.

    Args:
        robot: the (true) robot model.
        constraint: the end point constraint g(x, t) = 0; None for an unconstrained robot (m = 0).
        h_s: sampling period [s] over which a torque is held, > 0.
        substeps: RK4 steps per period, integer >= 1.

    Energy: with T = 0, no damping and a fixed (scleronomic) constraint, `energy(...)["total"]` is a
    constant of the motion; a moving constraint (e.g. offset_rate_m_s != 0) does work on the robot.
    """

    robot: RobotModel
    constraint: ConstraintModel | None
    m: int
    h_s: float
    substeps: int
    _n: int
    _slices: tuple[slice, slice, slice, slice]
    _K: np.ndarray
    _D: np.ndarray
    _inv_I_r: np.ndarray
    _D_r: np.ndarray
    _has_D: bool
    _has_D_r: bool
    _terms: MapTerms
    _no_lambda: np.ndarray

    def __init__(
        self, robot: RobotModel, constraint: ConstraintModel | None, *, h_s: float, substeps: int = 4
    ) -> None:
        if isinstance(h_s, bool) or not isinstance(h_s, int | float | np.integer | np.floating):
            raise ConfigError("h_s", h_s, "a finite number > 0 [s]")
        if not (math.isfinite(float(h_s)) and float(h_s) > 0.0):
            raise ConfigError("h_s", h_s, "a finite number > 0 [s]")
        if isinstance(substeps, bool) or not isinstance(substeps, Integral) or substeps < 1:
            raise ConfigError("substeps", substeps, "an integer >= 1")
        m = 0 if constraint is None else int(constraint.m)
        if not 0 <= m <= robot.n:
            raise ConfigError("constraint.m", m, f"0 <= m <= n = {robot.n}")
        self.robot = robot
        self.constraint = constraint
        self.m = m
        self.h_s = float(h_s)
        self.substeps = int(substeps)
        n = robot.n
        self._n = n
        self._slices = (slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n), slice(3 * n, 4 * n))
        self._K = np.array(robot.K)
        self._D = np.array(robot.D)
        self._inv_I_r = 1.0 / np.array(robot.I_r)
        self._D_r = np.array(robot.D_r)
        self._has_D = bool(np.any(self._D != 0.0))
        self._has_D_r = bool(np.any(self._D_r != 0.0))
        self._terms = MapTerms.zeros(m, n)
        self._no_lambda = np.zeros(0)

    # -- eq (30) ----------------------------------------------------------------------------------------
    def _accel(self, theta, theta_dot, psi, psi_dot, torque, t):
        """theta_dd, psi_dd, lambda of eq (30) at one state (arrays may be views)."""
        robot = self.robot
        M = robot.mass_matrix(theta)
        Q = robot.nonlinear_effects(theta, theta_dot)
        elastic = self._K * (theta - psi)  # K (theta - psi) + D (theta_dot - psi_dot)
        if self._has_D:
            elastic += self._D * (theta_dot - psi_dot)
        f = -(Q + elastic)
        if self.m:
            kin = robot.point_kinematics(theta, theta_dot)
            constraint = self.constraint
            assert constraint is not None  # m > 0
            terms = constraint.evaluate(kin, t, self._terms)
            bias = terms.jac_dot @ theta_dot + terms.rate_dot  # E_dot theta_dot + G_dot
            theta_dd, lam = constrained_accelerations(M, terms.jac, f, bias)
        else:
            theta_dd, lam = constrained_accelerations(M, self._terms.jac, f, self._no_lambda)
        rotor = torque + elastic
        if self._has_D_r:
            rotor -= self._D_r * psi_dot
        psi_dd = rotor * self._inv_I_r
        return theta_dd, psi_dd, lam

    def _derivative(self, y: np.ndarray, torque: np.ndarray, t: float) -> np.ndarray:
        s0, s1, s2, s3 = self._slices
        theta_dd, psi_dd, _ = self._accel(y[s0], y[s1], y[s2], y[s3], torque, t)
        return np.concatenate((y[s1], theta_dd, y[s3], psi_dd))

    def accelerations(
        self, state: PlantState, torque: np.ndarray, t: float | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Solve eq (30): theta_dd (n,) [rad/s^2], psi_dd (n,) [rad/s^2], lambda (m,) [N].

        Args:
            state: the robot state.
            torque: (n,) joint-side motor torque T of eq (2) [N m].
            t: time [s] for time-dependent constraints; None uses state.t_s.
        """
        t = state.t_s if t is None else t
        return self._accel(state.theta, state.theta_dot, state.psi, state.psi_dot, torque, t)

    # -- integration ------------------------------------------------------------------------------------
    def step(self, state: PlantState, torque: np.ndarray) -> PlantState:
        """Integrate one sampling period h_s with `torque` held constant (zero-order hold), RK4.

        Args:
            state: state at t_s.
            torque: (n,) joint-side torque T [N m] applied over [t_s, t_s + h_s).

        Returns:
            A new state at t_s + h_s with step + 1 (the input state is not modified).

        Raises:
            ValueError: torque of the wrong shape or not finite.
        """
        tau = np.array(torque, dtype=float)
        if tau.shape != (self._n,) or not np.isfinite(tau).all():
            raise ValueError(f"torque: got {tau!r}; accepted: {self._n} finite values [N m]")
        y = np.concatenate((state.theta, state.theta_dot, state.psi, state.psi_dot))
        h = self.h_s / self.substeps
        half = 0.5 * h
        sixth = h / 6.0
        f = self._derivative
        for i in range(self.substeps):
            t = state.t_s + i * h
            k1 = f(y, tau, t)
            k2 = f(y + half * k1, tau, t + half)
            k3 = f(y + half * k2, tau, t + half)
            k4 = f(y + h * k3, tau, t + h)
            y = y + sixth * (k1 + 2.0 * (k2 + k3) + k4)
        s0, s1, s2, s3 = self._slices
        return PlantState(
            theta=y[s0].copy(),
            theta_dot=y[s1].copy(),
            psi=y[s2].copy(),
            psi_dot=y[s3].copy(),
            t_s=state.t_s + self.h_s,
            step=state.step + 1,
        )

    # -- outputs ----------------------------------------------------------------------------------------
    def contact_force(self, state: PlantState) -> np.ndarray:
        """lambda (m,) [N] at the state (eq 28 / 30; it does not depend on the torque)."""
        return self._accel(state.theta, state.theta_dot, state.psi, state.psi_dot, 0.0, state.t_s)[2]

    def constraint_violation(self, state: PlantState) -> float:
        """|g(x, t)| at the state (Euclidean norm over the m rows) [m for position constraints]."""
        if not self.m:
            return 0.0
        kin = self.robot.point_kinematics(state.theta, state.theta_dot)
        assert self.constraint is not None  # m > 0
        g = self.constraint.evaluate(kin, state.t_s, self._terms).value
        return float(math.sqrt(float(g @ g)))

    def energy(self, state: PlantState) -> dict[str, float]:
        """Energies [J]: link_kinetic, rotor_kinetic, spring, gravity (potential) and their total."""
        robot = self.robot
        link = robot.kinetic_energy(state.theta, state.theta_dot)
        rotor = 0.5 * float(state.psi_dot @ (robot.I_r * state.psi_dot))
        deflection = state.theta - state.psi
        spring = 0.5 * float(deflection @ (robot.K * deflection))
        gravity = robot.potential_energy(state.theta)
        return {
            "link_kinetic": link,
            "rotor_kinetic": rotor,
            "spring": spring,
            "gravity": gravity,
            "total": link + rotor + spring + gravity,
        }


def static_equilibrium(robot: RobotModel, theta0: np.ndarray) -> PlantState:
    """The robot at rest at theta0 with the springs holding gravity and zero contact force.

    Eq (1) at rest with lambda = 0: G(theta0) + K (theta0 - psi0) = 0, so psi0 = theta0 + K^-1 G(theta0);
    eq (2) then needs the holding torque T = -K (theta0 - psi0) = G(theta0).

    Args:
        robot: the robot.
        theta0: (n,) link angles [rad].

    Returns:
        PlantState with zero velocities, t_s = 0 and step = 0.
    """
    theta = np.array(theta0, dtype=float)
    if theta.shape != (robot.n,) or not np.isfinite(theta).all():
        raise ConfigError("theta0", theta0, f"{robot.n} finite joint angles [rad]")
    psi = theta + robot.gravity(theta) / robot.K
    return PlantState(theta, np.zeros(robot.n), psi, np.zeros(robot.n), 0.0, 0)
