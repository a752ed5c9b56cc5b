"""A plant sampled every h_s with the torque held over each period (zero-order hold): the protocol every
simulated robot implements, so that the closed loop, the plant node and the tests can run any of them.

`FlexJointPlant` (eq 30) is functional, state in and state out; `Eq30Plant` holds its state and advances it.
Other engines (e.g. MuJoCo) implement `SampledPlant` directly.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .plant import FlexJointPlant, PlantState

__all__ = ["Eq30Plant", "SampledPlant"]


@runtime_checkable
class SampledPlant(Protocol):
    """A simulated robot at sample k: its state, its force sensor, and one held torque to the next sample.

    Attributes:
        n: joints.
        m: constraints (contact force components).
        h_s: sample period [s].
    """

    n: int
    m: int
    h_s: float

    @property
    def state(self) -> PlantState:
        """The state at the current sample k (state.step == k, state.t_s == k h_s)."""
        ...

    def contact_force(self) -> np.ndarray:
        """lambda_k (m,) [N] at the current sample, in the sign of eq (30) (pushing into the surface: > 0)."""
        ...

    def hold(self, torque: np.ndarray) -> PlantState:
        """Hold `torque` (n,) [N m] over [t_k, t_k + h_s], advance to sample k + 1 and return its state."""
        ...

    def constraint_violation(self) -> float:
        """|g(x, t)| at the current sample [m]."""
        ...


class Eq30Plant:
    """The eq-(30) plant (`FlexJointPlant`, RK4 under zero-order hold) with its state held between samples.

    Args:
        plant: the functional plant.
        state0: the state at sample 0 (e.g. `static_equilibrium`).
    """

    def __init__(self, plant: FlexJointPlant, state0: PlantState) -> None:
        self.plant = plant
        self.n = plant.robot.n
        self.m = plant.m
        self.h_s = plant.h_s
        self._state = state0
        self._lam: np.ndarray | None = None

    @property
    def state(self) -> PlantState:
        return self._state

    def contact_force(self) -> np.ndarray:
        if self._lam is None:
            self._lam = self.plant.contact_force(self._state)
        return self._lam

    def hold(self, torque: np.ndarray) -> PlantState:
        self._state = self.plant.step(self._state, torque)
        self._lam = None
        return self._state

    def constraint_violation(self) -> float:
        return self.plant.constraint_violation(self._state)
