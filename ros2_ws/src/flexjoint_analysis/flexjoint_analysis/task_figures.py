"""Figures of a scenario with a general task (task_targets: panda_table, ur5_table): the paper's position,
force and torque figures per kind of task row, and the targets' figures on log scales.

Every function writes one PNG and returns its path. Curves are taken from a RunData (the bag) annotated by
task_targets.annotate (run.meta["task_rows"], run.constraint_violation_m).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from flexjoint_analysis.report_figures import FIGURE_FILES, plot_force, plot_torque
from flexjoint_analysis.run_data import RunData
from flexjoint_analysis.task_targets import LIMITS

__all__ = ["plot_task_errors", "plot_task_position", "task_figures"]

DPI = 130


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _rows(run: RunData, kind: str) -> np.ndarray:
    return np.flatnonzero(np.array(run.meta["task_rows"]) == kind)


def _orientation_error_deg(run: RunData) -> np.ndarray:
    """asin |s^d - s| [deg] per sample (tracking_metrics' measure of the orientation coordinates)."""
    rows = _rows(run, "orientation")
    s = np.linalg.norm((run.y_desired - run.y)[:, rows], axis=1)
    return np.degrees(np.arcsin(np.minimum(s, 1.0)))


def _save(plt, fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _window_line(ax, t0: float) -> None:
    ax.axvline(t0, color="0.5", ls=":", lw=1)


def plot_task_position(run: RunData, path: Path, window_start_s: float) -> Path:
    """The end point's plane coordinates against y^d [m] (the paper's Fig. 2), their errors [mm], and the
    errors of the orientation [deg] and joint coordinates [mrad]."""
    plt = _plt()
    plane, orient, joints = (_rows(run, k) for k in ("plane", "orientation", "joints"))
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.6), sharex=True, height_ratios=(3, 1.4, 1.4))
    ax, ax_e, ax_o = axes
    error = run.y_desired - run.y
    for c, i in enumerate(plane):
        color = f"C{c}"
        ax.plot(run.t, run.y[:, i], color=color, lw=1.6, label=f"$y_{i + 1}$ response")
        ax.plot(run.t, run.y_desired[:, i], color=color, lw=1.2, ls="--", label=f"$y_{i + 1}^d$ desired")
        ax_e.plot(run.t, 1e3 * error[:, i], color=color, lw=1.1, label=f"$y_{i + 1}^d - y_{i + 1}$")
    ax.set_ylabel("tool tip on the surface [m]")
    ax.set_title(f"{run.scenario}: position response (cf. paper Fig. 2)", fontsize=11)
    ax.legend(loc="center right", fontsize=8, ncols=2)
    ax_e.set_ylabel("error [mm]")
    for c, i in enumerate(orient):
        ax_o.plot(run.t, np.degrees(np.arcsin(np.clip(error[:, i], -1, 1))), color=f"C{c + 3}", lw=1.0,
                  label=f"orientation $y_{i + 1}$ [deg]")
    for c, i in enumerate(joints):
        ax_o.plot(run.t, 1e3 * error[:, i], color=f"C{c + 7}", lw=1.0, ls="--",
                  label=f"joint $y_{i + 1}$ [mrad]")
    ax_o.set_ylabel("orientation [deg],\njoint [mrad] errors")
    ax_o.set_xlabel("time t [s]")
    for a in axes:
        a.grid(alpha=0.3)
    for a in (ax_e, ax_o):
        _window_line(a, window_start_s)
        if a.get_legend_handles_labels()[0]:
            a.legend(loc="lower right", fontsize=7, ncols=3)
    return _save(plt, fig, path)


def plot_task_errors(run: RunData, path: Path, targets: Mapping[str, Any]) -> Path:
    """The targets' figures per sample on log scales with their limits (dashed) and the window (dotted):
    position error [mm], orientation error [deg], force error [N], |g| [m]; and the iterations of (29)."""
    plt = _plt()
    t0 = float(targets["window_start_s"])
    plane = _rows(run, "plane")
    panels = [
        ("position error [mm]", 1e3 * np.linalg.norm((run.y_desired - run.y)[:, plane], axis=1),
         LIMITS["position_error_mm"]),
        ("force error [N]", np.abs(run.lambda_desired - run.contact_force).max(axis=1),
         LIMITS["force_error_n"]),
        ("|g| [m]", np.asarray(run.constraint_violation_m), LIMITS["constraint_violation_m"]),
    ]
    if _rows(run, "orientation").size:
        panels.insert(1, ("orientation error [deg]", _orientation_error_deg(run),
                          LIMITS["orientation_error_deg"]))
    fig, axes = plt.subplots(len(panels) + 1, 1, figsize=(7.5, 2.0 * (len(panels) + 1) + 0.6), sharex=True)
    for ax, (label, values, limit) in zip(axes, panels, strict=False):
        ax.semilogy(run.t, np.maximum(values, 1e-15), color="tab:blue", lw=1.1)
        ax.axhline(limit, color="tab:red", ls="--", lw=1.0, label=f"target {limit:g}")
        _window_line(ax, t0)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        ax.legend(loc="upper right", fontsize=7)
    ax_it = axes[-1]
    ax_it.step(run.t, run.iterations, where="post", color="k", lw=1.0)
    ax_it.set_ylabel("iterations of (29)")
    ax_it.set_xlabel("time t [s]")
    ax_it.grid(alpha=0.3)
    met = "all targets met" if targets["all_met"] else "a target NOT met"
    axes[0].set_title(f"{run.scenario}: errors, {targets['window']}: {met}", fontsize=10)
    return _save(plt, fig, path)


def task_figures(run: RunData, out_dir: Path, targets: Mapping[str, Any]) -> Mapping[str, Path]:
    """The four figures of one scenario in out_dir (report_figures.FIGURE_FILES)."""
    t0 = float(targets["window_start_s"])
    return {
        "position": plot_task_position(run, out_dir / FIGURE_FILES["position"], t0),
        "force": plot_force(run, out_dir / FIGURE_FILES["force"]),
        "torque": plot_torque(run, out_dir / FIGURE_FILES["torque"]),
        "errors": plot_task_errors(run, out_dir / FIGURE_FILES["errors"], targets),
    }
