"""Tracking figures of a run over a window: what the scenario targets are stated in.

Per kind of task row (simulation meta `task_rows`): plane coordinates give the position error [m] (norm of
the tangent errors), orientation coordinates the orientation error [deg] (the angle asin |s - s_d| of
orientation.OrientationTask's coordinates; exact when the desired rotation is the reference and all three
coordinates are kept), joint coordinates the joint error [rad]. The force error is |lambda_d - lambda| of the
plant's true contact force, |g| the plant's constraint violation.

Torque spikes at segment boundaries: the largest per-sample torque change |T_{k+1} - T_k| (over joints) at
the samples next to a boundary of the desired trajectory, against the largest elsewhere in the window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["TrackingSummary", "tracking_summary"]

BOUNDARY_SAMPLES = 2  # samples on each side of a boundary that count as "at the boundary"


@dataclass(frozen=True)
class TrackingSummary:
    """Maxima over t >= window_start_s (NaN where the task has no such rows); iterations of the whole run."""

    window_start_s: float
    position_error_m: float
    orientation_error_deg: float
    joint_error_rad: float
    force_error_n: float
    constraint_violation_m: float
    torque_max_nm: float
    torque_step_at_boundaries_nm: float
    torque_step_elsewhere_nm: float
    iteration_histogram: dict[int, int]

    def lines(self) -> list[str]:
        """The figures as text; a kind of coordinate the task does not have is said to be absent."""

        def row_error(label: str, value: float, text: str) -> str:
            if math.isnan(value):
                return f"  {label} error: none in the task"
            return f"  {label} error max {text}"

        return [
            f"window t >= {self.window_start_s:g} s:",
            row_error("position", self.position_error_m, f"{self.position_error_m * 1e3:.4f} mm"),
            row_error("orientation", self.orientation_error_deg, f"{self.orientation_error_deg:.5f} deg"),
            row_error("joint coordinate", self.joint_error_rad, f"{self.joint_error_rad:.3g} rad"),
            f"  force error max {self.force_error_n:.4f} N",
            f"  |g| max {self.constraint_violation_m:.2e} m",
            f"  |T| max {self.torque_max_nm:.2f} N m; |T_k+1 - T_k| max at boundaries "
            f"{self.torque_step_at_boundaries_nm:.3f} N m, elsewhere {self.torque_step_elsewhere_nm:.3f} N m",
            f"  iterations of (29), whole run: {self.iteration_histogram}",
        ]


def _rows_max(error: np.ndarray, rows: np.ndarray) -> np.ndarray:
    if not rows.any():
        return np.full(error.shape[0], math.nan)
    return np.linalg.norm(error[:, rows], axis=1)


def tracking_summary(result, window_start_s: float) -> TrackingSummary:
    """The figures of a run_result.RunResult over t >= window_start_s."""
    kinds = np.array(result.meta["task_rows"])
    window = result.t >= window_start_s - 1e-12
    error = result.y_desired - result.y
    position = _rows_max(error, kinds == "plane")
    s = _rows_max(error, kinds == "orientation")
    orientation = np.degrees(np.arcsin(np.minimum(s, 1.0)))
    joints = _rows_max(error, kinds == "joints")
    force = np.abs(result.lambda_desired - result.contact_force).max(axis=1)
    steps = np.abs(np.diff(result.torque, axis=0)).max(axis=1)  # steps[k] = |T row k+1 - T row k|
    near = np.zeros(len(steps), dtype=bool)
    h = result.meta["h_s"]
    for b in result.meta.get("boundaries_s", []):
        k = int(round(b / h))
        near[max(0, k - BOUNDARY_SAMPLES) : k + BOUNDARY_SAMPLES + 1] = True
    in_window = window[1:]
    at_b = steps[in_window & near]
    away = steps[in_window & ~near]
    return TrackingSummary(
        window_start_s=window_start_s,
        position_error_m=float(np.max(position[window])),
        orientation_error_deg=float(np.max(orientation[window])),
        joint_error_rad=float(np.max(joints[window])),
        force_error_n=float(force[window].max()),
        constraint_violation_m=float(result.constraint_violation_m[window].max()),
        torque_max_nm=float(np.abs(result.torque[window]).max()),
        torque_step_at_boundaries_nm=float(at_b.max()) if at_b.size else 0.0,
        torque_step_elsewhere_nm=float(away.max()) if away.size else 0.0,
        iteration_histogram=dict(sorted(result.meta["iteration_histogram"].items())),
    )
