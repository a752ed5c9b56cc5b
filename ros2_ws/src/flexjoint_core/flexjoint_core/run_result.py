"""The time histories of one closed-loop run: one result type for the in-process loop and a recorded bag.

`closed_loop.run_closed_loop` (and so `simulation.simulate`) returns a RunResult; the analysis package's
`load_run` returns a subclass of it that adds what a bag carries besides (message counts, diagnostics).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["RUN_STATUSES", "RunResult"]

RUN_STATUSES = ("ok", "convergence_error", "non_finite", "singular", "diverged")


@dataclass
class RunResult:
    """Time histories, one row per sample (row i is sample step[i]; the torque row is T_{k+1}, applied after
    t_k). A run stopped early (status != "ok") holds the samples up to the failure.

    Attributes:
        t: (N,) sample times t_k [s].
        step: (N,) sample indices k.
        theta, theta_dot, psi, psi_dot: (N, n) the plant's state at t_k [rad, rad/s].
        contact_force: (N, m) the plant's true lambda at t_k [N].
        torque: (N, n) T_{k+1} [N m].
        y, y_dot, y_desired: (N, n - m) task coordinates, rates and their reference at t_k [m, m/s].
        lambda_used, lambda_desired: (N, m) the force fed back in eq (23) and its reference [N].
        z, gamma: command acceleration z_{k+1} [m/s^2] (N, n - m) and command force Gamma_{k+1} [N] (N, m).
        iterations, residual: eq (29) per sample: iterates and last |increment| [rad/s].
        compute_time_s: (N,) wall time of each controller step, timed by its caller [s].
        constraint_violation_m: (N,) |g| of the plant at t_k [m]; None where not recorded (a bag).
        meta: scenario, h_s, wall time, iteration histogram, ...
        status: one of RUN_STATUSES; message and failure_step say why and where it stopped.
        error: the exception that stopped the run, if one did (re-raised by `simulate`).
    """

    t: np.ndarray
    step: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    psi: np.ndarray
    psi_dot: np.ndarray
    contact_force: np.ndarray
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
    constraint_violation_m: np.ndarray | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    status: str = "ok"
    message: str = ""
    failure_step: int | None = None
    error: BaseException | None = field(default=None, repr=False, compare=False)

    @property
    def samples(self) -> int:
        """Number of recorded samples."""
        return len(self.t)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every time-history array by name."""
        return {k: v for k, v in self.__dict__.items() if isinstance(v, np.ndarray)}

    def save_npz(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, Any] = dict(self.arrays(), meta=np.array(repr(self.meta)))
        np.savez_compressed(path, **arrays)
        return path
