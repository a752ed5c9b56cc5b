"""A state sample, and what a state or contact-force sample may hold, checked before the controller uses it.

Each check returns None for a valid sample, else (reason, detail): the reason it is counted under
(supervision_outcome.REJECT_*) and one line naming the field, what was expected and what was received.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .supervision_outcome import (
    REJECT_STATE_LENGTH,
    REJECT_STATE_NON_FINITE,
    REJECT_STATE_STAMP,
    REJECT_WRENCH_NON_FINITE,
)

STATE_ARRAYS = ("theta", "theta_dot", "psi", "psi_dot")
REST_RATE_RAD_S = 1e-6  # a state with all |theta'|, |psi'| below this is at rest

Refusal = tuple[str, str]


@dataclass(frozen=True)
class StateSample:
    """A validated state of sample `step` (stamp t_ns [ns]); angles [rad], rates [rad/s]; torque_held: the
    torque the plant held over the period that ended at this sample [N m] (None: not reported)."""

    step: int
    t_ns: int
    theta: np.ndarray
    theta_dot: np.ndarray
    psi: np.ndarray
    psi_dot: np.ndarray
    torque_held: np.ndarray | None = None

    def at_rest(self) -> bool:
        return bool(np.all(np.abs(self.theta_dot) <= REST_RATE_RAD_S) and
                    np.all(np.abs(self.psi_dot) <= REST_RATE_RAD_S))


def check_state(
    n: int,
    m: int,
    h_s: float,
    step: int,
    t_ns: int,
    arrays: Sequence[np.ndarray],
    contact_force: np.ndarray,
    torque_held: np.ndarray,
) -> Refusal | None:
    """A state of sample `step`: theta, theta_dot, psi, psi_dot (`arrays`) n finite values each,
    contact_force m or none, torque_held n or none (finite), and its stamp t_ns [ns] k h_s within h_s / 2."""
    for name, values in zip(STATE_ARRAYS, arrays, strict=True):
        if len(values) != n or not np.all(np.isfinite(values)):
            reason = REJECT_STATE_LENGTH if len(values) != n else REJECT_STATE_NON_FINITE
            got = floats(values)
            return reason, f"FlexJointState.{name}: need {n} finite values, got {got} (step {step})"
    for name, values, size, none_ok in (("contact_force", contact_force, m, ""),
                                        ("torque", torque_held, n, " or none")):
        if len(values) not in (0, size):
            detail = f"FlexJointState.{name}: need {size} values{none_ok}, got {floats(values)} (step {step})"
            return REJECT_STATE_LENGTH, detail
        if not np.all(np.isfinite(values)):
            detail = f"FlexJointState.{name}: need {size} finite values, got {floats(values)} (step {step})"
            return REJECT_STATE_NON_FINITE, detail
    if abs(t_ns - step * h_s * 1e9) > 0.5 * h_s * 1e9:
        detail = f"FlexJointState step {step} at {t_ns * 1e-9:.6f} s: not k h_s with h_s = {h_s:g} s"
        return REJECT_STATE_STAMP, detail
    return None


def check_wrench(t_ns: int, values: Sequence[float]) -> Refusal | None:
    """A contact wrench of stamp t_ns: force and torque, 6 finite values."""
    if all(math.isfinite(v) for v in values):
        return None
    detail = (f"WrenchStamped.wrench: need finite values, got {list(values)} (stamp {t_ns * 1e-9:.6f} s): "
              "stepping with the extrapolated force")
    return REJECT_WRENCH_NON_FINITE, detail


def floats(values: np.ndarray) -> list[float]:
    """Values as plain floats, for a message naming what was received."""
    return [float(v) for v in values]
