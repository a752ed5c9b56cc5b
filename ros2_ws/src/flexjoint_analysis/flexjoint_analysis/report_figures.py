"""Figures of the report (matplotlib, Agg backend): the paper's Figs 2-9 per scenario, error plots.

Every function writes one PNG and returns its path. Curves are taken from a RunData (the bag).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 (after selecting the backend)
import numpy as np  # noqa: E402

from flexjoint_analysis.run_analysis import SETTLED_FROM_S, force_error, position_error  # noqa: E402
from flexjoint_analysis.run_data import RunData  # noqa: E402

__all__ = [
    "PAPER_FIGURES",
    "FIGURE_FILES",
    "plot_position",
    "plot_force",
    "plot_torque",
    "plot_errors",
    "plot_error_comparison",
    "scenario_figures",
]

# scenario -> the paper's figure numbers (position, force, torques); None: the paper has no such figure
PAPER_FIGURES: dict[str, tuple[str, str, str | None]] = {
    "ideal": ("Fig. 2", "Fig. 3", None),
    "model_error": ("Fig. 4", "Fig. 5", "Fig. 6"),
    "model_error_integral": ("Fig. 7", "Fig. 8", "Fig. 9"),
    "model_error_consistent": ("Fig. 4", "Fig. 5", "Fig. 6"),
    "model_error_integral_consistent": ("Fig. 7", "Fig. 8", "Fig. 9"),
    "mujoco_ideal": ("Fig. 2", "Fig. 3", None),  # the paper's example on the MuJoCo plant
    "mujoco_model_error": ("Fig. 4", "Fig. 5", "Fig. 6"),
}
FIGURE_FILES = {
    "position": "fig_position.png",
    "force": "fig_force.png",
    "torque": "fig_torque.png",
    "errors": "fig_errors.png",
}
DPI = 130
_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")


def _paper_ref(scenario: str, which: int) -> str:
    ref = PAPER_FIGURES.get(scenario, (None, None, None))[which]
    if ref is None:
        return "no figure in the paper"
    if scenario.endswith("_consistent"):
        return f"cf. paper {ref}, literal force source"
    if scenario.startswith("mujoco_"):
        return f"cf. paper {ref}, on MuJoCo"
    return f"cf. paper {ref}"


def _title(ax, run: RunData, what: str, which: int) -> None:
    """'<scenario>: <what> (<paper figure>)', on two lines when it would not fit the axes."""
    text = f"{run.scenario}: {what} ({_paper_ref(run.scenario, which)})"
    if len(text) > 62:
        text = f"{run.scenario}: {what}\n({_paper_ref(run.scenario, which)})"
    ax.set_title(text, fontsize=11)


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_position(run: RunData, path: Path) -> Path:
    """y1, y2 against y^d (the paper's Figs 2, 4, 7), with the error on a second axis below."""
    fig, (ax, ax_e) = plt.subplots(2, 1, figsize=(7.5, 5.6), sharex=True, height_ratios=(3, 1.3))
    for i in range(run.y.shape[1]):
        c = _COLORS[i]
        ax.plot(run.t, run.y[:, i], color=c, lw=1.6, label=f"$y_{i + 1}$ response")
        ax.plot(run.t, run.y_desired[:, i], color=c, lw=1.2, ls="--", label=f"$y_{i + 1}^d$ desired")
        ax_e.plot(
            run.t,
            1e3 * (run.y_desired[:, i] - run.y[:, i]),
            color=c,
            lw=1.1,
            label=f"$y_{i + 1}^d - y_{i + 1}$",
        )
    ax.set_ylabel("end point position [m]")
    _title(ax, run, "position response", 0)
    ax.legend(loc="center right", fontsize=8, ncols=2)
    ax.grid(alpha=0.3)
    ax_e.set_ylabel("error [mm]")
    ax_e.set_xlabel("time t [s]")
    settled = run.t >= SETTLED_FROM_S
    if settled.any():  # the initial 57 mm step would hide the rest: zoom on t >= 0.15 s
        peak = np.abs(run.y_desired[settled] - run.y[settled]).max() * 1e3
        ax_e.set_ylim(-1.3 * peak - 1e-6, 1.3 * peak + 1e-6)
        ax_e.text(
            0.99,
            0.95,
            f"zoomed on t >= {SETTLED_FROM_S:g} s (the initial step is off scale)",
            transform=ax_e.transAxes,
            ha="right",
            va="top",
            fontsize=7,
            color="0.35",
        )
    ax_e.legend(loc="lower right", fontsize=8, ncols=2)
    ax_e.grid(alpha=0.3)
    return _save(fig, path)


def plot_force(run: RunData, path: Path) -> Path:
    """Contact force against lambda^d (the paper's Figs 3, 5, 8), the force fed back if it differs, and the
    force error on a second axis below."""
    fig, (ax, ax_e) = plt.subplots(2, 1, figsize=(7.5, 5.6), sharex=True, height_ratios=(3, 1.3))
    m = run.contact_force.shape[1]
    for j in range(m):
        sub = f"_{j + 1}" if m > 1 else ""
        ax.plot(
            run.t,
            run.contact_force[:, j],
            color="tab:blue",
            lw=1.6,
            label=rf"$\lambda{sub}$ response (plant's true force)",
        )
        ax.plot(
            run.t, run.lambda_desired[:, j], color="k", lw=1.2, ls="--", label=rf"$\lambda{sub}^d$ desired"
        )
        fed_back = not np.allclose(run.lambda_used[:, j], run.contact_force[:, j], atol=1e-9, rtol=0)
        if fed_back:
            ax.plot(
                run.t,
                run.lambda_used[:, j],
                color="tab:red",
                lw=1.0,
                ls=":",
                label=rf"$\lambda{sub}$ fed back in eq (23) ({run.force_source})",
            )
        ax_e.plot(
            run.t,
            run.lambda_desired[:, j] - run.contact_force[:, j],
            color="tab:blue",
            lw=1.1,
            label=rf"$\lambda{sub}^d - \lambda{sub}$",
        )
    ax.set_ylabel("contact force [N]")
    _title(ax, run, "contact force", 1)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    ax_e.set_ylabel("error [N]")
    ax_e.set_xlabel("time t [s]")
    ax_e.legend(loc="lower right", fontsize=8)
    ax_e.grid(alpha=0.3)
    return _save(fig, path)


def plot_torque(run: RunData, path: Path) -> Path:
    """Applied torques T1..Tn (the paper's Figs 6, 9; any n)."""
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for i in range(run.torque.shape[1]):
        ax.plot(run.t, run.torque[:, i], color=f"C{i % 10}", lw=1.3, label=f"$T_{i + 1}$")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("joint torque T [N m]")
    _title(ax, run, "control torques", 2)
    ax.legend(loc="upper right", fontsize=8, ncols=2 if run.torque.shape[1] > 4 else 1)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def _floor(x: np.ndarray, floor: float) -> np.ndarray:
    return np.maximum(np.abs(x), floor)


def plot_errors(run: RunData, path: Path) -> Path:
    """|y^d - y| and |lambda^d - lambda| on log scales, so that small differences show."""
    fig, (ax, ax_f) = plt.subplots(2, 1, figsize=(7.5, 5.8), sharex=True)
    e = position_error(run)
    ax.semilogy(run.t, _floor(e, 1e-12), color="k", lw=1.4, label=r"$\|y^d - y\|$")
    for i in range(run.y.shape[1]):
        ax.semilogy(
            run.t,
            _floor(run.y_desired[:, i] - run.y[:, i], 1e-12),
            color=_COLORS[i],
            lw=0.8,
            alpha=0.8,
            label=f"$|y_{i + 1}^d - y_{i + 1}|$",
        )
    ax.axvline(SETTLED_FROM_S, color="0.5", ls=":", lw=1)
    ax.set_ylabel("position error [m]")
    ax.set_ylim(1e-9, 0.2)
    ax.set_title(f"{run.scenario}: tracking errors (log scale)")
    ax.legend(loc="upper right", fontsize=8, ncols=3)
    ax.grid(alpha=0.3, which="both")
    ax_f.semilogy(
        run.t,
        _floor(force_error(run), 1e-9),
        color="tab:blue",
        lw=1.2,
        label=r"$|\lambda^d - \lambda|$ (true force)",
    )
    if not np.allclose(run.lambda_used, run.contact_force, atol=1e-9, rtol=0):
        ax_f.semilogy(
            run.t,
            _floor(np.linalg.norm(run.lambda_desired - run.lambda_used, axis=1), 1e-9),
            color="tab:red",
            lw=0.9,
            ls=":",
            label=r"$|\lambda^d - \lambda_{used}|$ (fed back)",
        )
    ax_f.axvline(SETTLED_FROM_S, color="0.5", ls=":", lw=1)
    ax_f.set_ylabel("force error [N]")
    ax_f.set_xlabel("time t [s]")
    ax_f.set_ylim(1e-7, 100)
    ax_f.legend(loc="upper right", fontsize=8)
    ax_f.grid(alpha=0.3, which="both")
    return _save(fig, path)


def plot_error_comparison(runs: Sequence[RunData], path: Path) -> Path:
    """All scenarios' |y^d - y| and |lambda^d - lambda| (log) on two shared axes."""
    fig, (ax, ax_f) = plt.subplots(2, 1, figsize=(8.5, 6.4), sharex=True)
    styles = ("-", "--", "-.", ":", (0, (5, 1)))
    for i, run in enumerate(runs):
        kw = {
            "color": _COLORS[i % len(_COLORS)],
            "ls": styles[i % len(styles)],
            "lw": 1.2,
            "label": run.scenario,
        }
        ax.semilogy(run.t, _floor(position_error(run), 1e-12), **kw)
        ax_f.semilogy(run.t, _floor(force_error(run), 1e-9), **kw)
    ax.set_ylabel(r"$\|y^d - y\|$ [m]")
    ax.set_ylim(1e-9, 0.2)
    ax.set_title("all scenarios: tracking errors (log scale)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize=8, ncols=2)
    ax_f.set_ylabel(r"$|\lambda^d - \lambda|$ [N] (true force)")
    ax_f.set_xlabel("time t [s]")
    ax_f.set_ylim(1e-7, 100)
    ax_f.grid(alpha=0.3, which="both")
    return _save(fig, path)


def scenario_figures(run: RunData, out_dir: Path) -> Mapping[str, Path]:
    """The four figures of one scenario in out_dir (FIGURE_FILES)."""
    return {
        "position": plot_position(run, out_dir / FIGURE_FILES["position"]),
        "force": plot_force(run, out_dir / FIGURE_FILES["force"]),
        "torque": plot_torque(run, out_dir / FIGURE_FILES["torque"]),
        "errors": plot_errors(run, out_dir / FIGURE_FILES["errors"]),
    }
