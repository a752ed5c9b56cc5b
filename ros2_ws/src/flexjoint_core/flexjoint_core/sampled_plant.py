"""A stateful sampled plant: the protocol a closed loop drives, and its adapter for the eq-(30) plant.

At sample k the loop reads `state` (theta_k, theta_dot_k, psi_k, psi_dot_k at t_k) and `contact_force()`
(lambda_k), computes the torque T_{k+1} and calls `hold(T_{k+1})`, which applies it over [t_k, t_k + h_s]
with a zero-order hold and advances the plant to sample k + 1. Two plants implement it: `Eq30Plant`
(the eq-(30) model, FlexJointPlant) and `mujoco_plant.MujocoPlant` (MuJoCo), so either can be driven by
the same loop.

Sign of lambda (both plants): the surface pushes the end point with -n lambda, n the plane normal of
PlaneConstraint, so pressing into the surface along +n gives lambda > 0 (eq 30, F^c = E^T lambda on the
left of eq 1).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .plant import FlexJointPlant, PlantState

__all__ = ["Eq30Plant", "SampledPlant"]


@runtime_checkable
class SampledPlant(Protocol):
    """A plant advanced one sampling period at a time by a held torque.

    Attributes:
        n: number of joints.
        m: number of contact force components (constraints).
        h_s: sampling period [s].
    """

    n: int
    m: int
    h_s: float

    @property
    def state(self) -> PlantState:
        """theta, theta_dot, psi, psi_dot, t_s and step at the current sample k (a copy)."""
        ...

    def contact_force(self) -> np.ndarray:
        """lambda_k (m,) [N], eq (30)'s sign convention (pressing into the surface: lambda > 0)."""
        ...

    def hold(self, torque: np.ndarray) -> PlantState:
        """Apply torque (n,) [N m] over [t_k, t_k + h_s] (zero-order hold), advance to k + 1, return it."""
        ...

    def constraint_violation(self) -> float:
        """|g| of the constraint at the current state [m]."""
        ...


def _copy(state: PlantState) -> PlantState:
    return PlantState(
        state.theta.copy(),
        state.theta_dot.copy(),
        state.psi.copy(),
        state.psi_dot.copy(),
        state.t_s,
        state.step,
    )


class Eq30Plant:
    """The eq-(30) plant (ideal bilateral constraint, RK4 over each period) as a SampledPlant.

    Args:
        plant: the FlexJointPlant (robot, constraint, h_s, substeps).
        state0: the initial state (copied).
    """

    def __init__(self, plant: FlexJointPlant, state0: PlantState) -> None:
        self.plant = plant
        self.n = plant.robot.n
        self.m = plant.m
        self.h_s = plant.h_s
        self._state = _copy(state0)

    @property
    def state(self) -> PlantState:
        return _copy(self._state)

    def contact_force(self) -> np.ndarray:
        return self.plant.contact_force(self._state)

    def hold(self, torque: np.ndarray) -> PlantState:
        self._state = self.plant.step(self._state, torque)  # a new state, RK4 with the torque held
        return _copy(self._state)

    def constraint_violation(self) -> float:
        return self.plant.constraint_violation(self._state)
