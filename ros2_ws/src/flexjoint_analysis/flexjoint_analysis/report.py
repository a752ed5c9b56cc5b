"""`report`: the results of every recorded scenario against the paper's section 4.

    python -m flexjoint_analysis.report [--results results] [--sampling-study auto|run|skip]

For every results/<scenario>/bag (the five scenarios of the paper first, then any other) it reads the bag
(run_data.load_run: the recorded messages, not an in-process run), writes results/<scenario>/summary.json
(run_analysis.SUMMARY_KEYS) and the figures results/<scenario>/fig_*.png (the paper's Figs 2-9 and a log
error plot), then results/comparison_errors.png and results/report.md: the comparison table, what the
paper states, and a paragraph for every difference, with the numbers of the bags.

The sampling-time study (sampling_study.py, in-process runs) is read from results/sampling_study.json;
`auto` runs it when that file is missing, `run` always, `skip` never.

Exit status: 0; 2 if a scenario could not be reported (the reason on stderr, e.g. a bag without
/flexjoint/state) or no bag was found.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexjoint_analysis.run_analysis import (
    SETTLED_FROM_S,
    StaticPrediction,
    constraint_violation,
    force_error,
    gravity_torque_bound,
    iteration_statistics,
    jerk_step_response,
    last_motion_jerk_steps,
    position_error,
    static_prediction,
    summarize,
)
from flexjoint_analysis.run_data import (
    MissingTopicError,
    RunData,
    RunTiming,
    load_run,
    run_timing,
    scenario_params,
)

__all__ = ["PAPER_SCENARIOS", "ScenarioReport", "find_scenarios", "analyse_scenario", "render_report", "main"]

PAPER_SCENARIOS = (
    "ideal",
    "model_error",
    "model_error_integral",
    "model_error_consistent",
    "model_error_integral_consistent",
)
PAPER_DEFLECTION_DEG = (0.0, 0.36, -0.51)
PAPER_MAX_ITERATIONS = 3


@dataclass
class ScenarioReport:
    """Everything the report says about one scenario."""

    run: RunData
    params: dict[str, dict]
    params_source: str
    timing: RunTiming
    summary: dict[str, Any]
    violation: np.ndarray
    iterations: dict[str, Any]
    static: StaticPrediction
    figures: dict[str, Path] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.run.scenario


def find_scenarios(results_dir: Path) -> list[str]:
    """Scenario folders with a bag: the paper's five in their order, then the others sorted."""
    found = sorted(p.parent.name for p in Path(results_dir).glob("*/bag") if p.is_dir())
    return [s for s in PAPER_SCENARIOS if s in found] + [s for s in found if s not in PAPER_SCENARIOS]


def analyse_scenario(
    results_dir: Path, scenario: str, *, config_dir: Path | None = None, figures: bool = True
) -> ScenarioReport:
    """Read one scenario's bag, write its summary.json (and figures); return the analysis."""
    run = load_run(results_dir, scenario)
    params, params_source = scenario_params(run, config_dir)
    timing = run_timing(results_dir, run)
    violation = constraint_violation(run, params)
    summary = summarize(run, params, timing, violation)
    out_dir = Path(results_dir) / scenario
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    cp = params["flexjoint_controller"]
    report = ScenarioReport(
        run=run,
        params=params,
        params_source=params_source,
        timing=timing,
        summary=summary,
        violation=violation,
        iterations=iteration_statistics(run, cp["tolerance"], cp["h_s"]),
        static=static_prediction(params, run.theta[-1], run.contact_force[-1], float(run.t[-1])),
    )
    if figures:
        from flexjoint_analysis.report_figures import scenario_figures

        report.figures = dict(scenario_figures(run, out_dir))
    return report


# ------------------------------------------------------------------------------------------ formatting


def _g(x: float, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}g}"


def _mm(x_m: float) -> str:
    return _g(1e3 * x_m)


def _deg(values) -> str:
    return "(" + ", ".join(f"{v:+.3f}" if abs(v) >= 5e-4 else "0.000" for v in values) + ")"


def _at(run: RunData, t: float) -> int:
    return int(min(np.searchsorted(run.t, t - 1e-9), len(run.t) - 1))


def _model_error_label(s: dict[str, Any]) -> str:
    me = s["model_error"]
    if all(v == 1.0 for v in me.values()):
        return "none"
    if len(set(me.values())) == 1:
        return f"all x{next(iter(me.values())):g}"
    return ", ".join(f"{k.split('_')[0]} x{v:g}" for k, v in me.items())


def _comparison_table(reports: list[ScenarioReport]) -> list[str]:
    rows = [
        ("force source (ControllerState)", lambda r: r.summary["force_source"]),
        ("integral terms C5, B3", lambda r: "yes" if r.summary["integral"] else "no"),
        ("model error (mass, stiffness, rotor inertia)", lambda r: _model_error_label(r.summary)),
        (
            "h [ms] / recorded duration [s]",
            lambda r: f"{1e3 * r.summary['h_s']:g} / {r.summary['duration_s']:g}",
        ),
        ("max ‖y^d − y‖, t ≥ 0.15 s [mm]", lambda r: _mm(r.summary["max_position_error_m"])),
        ("rms ‖y^d − y‖, t ≥ 0.15 s [mm]", lambda r: _mm(r.summary["rms_position_error_m"])),
        ("final ‖y^d − y‖ [µm]", lambda r: _g(1e6 * r.summary["final_position_error_m"])),
        ("max abs(λ^d − λ), t ≥ 0.15 s [N]", lambda r: _g(r.summary["max_force_error_n"])),
        ("rms abs(λ^d − λ), t ≥ 0.15 s [N]", lambda r: _g(r.summary["rms_force_error_n"])),
        ("final abs(λ^d − λ) [N]", lambda r: _g(r.summary["final_force_error_n"])),
        ("max abs(T) [N m]", lambda r: _g(r.summary["max_abs_torque_nm"], 4)),
        ("max abs(T_{k+1} − T_k) [N m]", lambda r: _g(r.summary["max_torque_step_nm"])),
        (
            "iterations of (29): max / p99",
            lambda r: f"{r.summary['iterations_max']} / {r.summary['iterations_p99']:g}",
        ),
        ("max abs(g(θ)) [m]", lambda r: _g(r.summary["max_constraint_violation_m"], 2)),
        ("final θ − ψ [deg]", lambda r: _deg(r.summary["final_spring_deflection_deg"])),
        (
            "wall time [s] / deadline misses",
            lambda r: f"{_g(r.summary['wall_time_s'])} / {r.summary['deadline_misses']}",
        ),
    ]
    head = "| quantity | " + " | ".join(f"`{r.name}`" for r in reports) + " |"
    lines = [head, "|---|" + "---|" * len(reports)]
    for label, get in rows:
        lines.append(f"| {label} | " + " | ".join(get(r) for r in reports) + " |")
    return lines


# ------------------------------------------------------------------------------------------ the text


def _gamma_identity(r: ScenarioReport) -> float:
    """max |lambda_used_k - Gamma_k| with Gamma_k the command of the previous sample (same step chain)."""
    run = r.run
    ok = np.diff(run.step) == 1
    d = np.abs(run.lambda_used[1:] - run.gamma[:-1])[ok]
    return float(d.max()) if d.size else math.nan


def _slowest_motion_pole(params: dict[str, dict]) -> float:
    from flexjoint_core.assembly import build_gains
    from flexjoint_core.gains import closed_loop_poles

    cp = params["flexjoint_controller"]
    poles = closed_loop_poles(build_gains(cp, 2, 1)).motion
    return float(np.min(np.abs(poles.real)))


def _paper_table(by: dict[str, ScenarioReport], study: dict | None) -> list[str]:
    lines = [
        "| the paper (section 4) | scenario | this reproduction (from the bags) | reproduced? |",
        "|---|---|---|---|",
    ]

    def pos(r):
        s = r.summary
        return (
            f"max ‖e‖ {_mm(s['max_position_error_m'])} mm (t ≥ 0.15 s), final "
            f"{_g(1e6 * s['final_position_error_m'])}"
            f" µm; max force error {_g(s['max_force_error_n'])} N, final {_g(s['final_force_error_n'])} N"
        )

    if "ideal" in by:
        lines.append(
            f"| Figs 2, 3: good tracking of motion and force without model error | `ideal` | "
            f"{pos(by['ideal'])} | yes |"
        )
    for name in ("model_error", "model_error_consistent"):
        if name in by:
            r = by[name]
            large_ss = r.summary["final_force_error_n"] > 1.0 or r.summary["final_position_error_m"] > 1e-4
            verdict = "tracking error: slightly larger than ideal; steady-state: " + (
                "force offset only (see b)" if large_ss else "no (see a)"
            )
            lines.append(
                f"| Figs 4, 5: with 20 % model error and no integral terms 'the tracking and "
                f"steady-state errors are considerably large' | `{name}` | {pos(r)} | {verdict} |"
            )
    for name in ("model_error_integral", "model_error_integral_consistent"):
        if name in by:
            r = by[name]
            ok = r.summary["final_force_error_n"] < 0.1 and r.summary["final_position_error_m"] < 1e-4
            verdict = "final errors negligible: yes" if ok else "no: a force offset remains (see b)"
            lines.append(
                f"| Figs 7, 8: with the integral terms 'errors are reduced to negligible levels' | "
                f"`{name}` | {pos(r)} | {verdict}; during the motion not smaller than without (see f) |"
            )
    for name in ("model_error_integral", "model_error_integral_consistent"):
        if name in by:
            d = by[name].summary["final_spring_deflection_deg"]
            match = [abs(a - b) < 0.01 for a, b in zip(d, PAPER_DEFLECTION_DEG, strict=False)]
            verdict = ", ".join(f"joint {i + 1} {'yes' if m else 'no'}" for i, m in enumerate(match))
            lines.append(
                f"| final spring deflections θ − ψ = (0, 0.36°, −0.51°) | `{name}` | {_deg(d)} deg | "
                f"{verdict} (within 0.01°; see c) |"
            )
    if by:
        worst = max(r.summary["iterations_max"] for r in by.values())
        lines.append(
            f"| 'for ε = 1e-10, at most three iterations were sufficient' | all | at most {worst} "
            f"(ε = {next(iter(by.values())).iterations['tolerance']:g}) | "
            f"{'yes' if worst <= PAPER_MAX_ITERATIONS else 'no (see d)'} |"
        )
    if study:
        for s in (
            _pick(study)
            + _pick(study, integral=True)
            + _pick(study, scenario="model_error_integral", integral=True)
        ):
            verdict = (
                "yes, with margin"
                if s["first_fail_h_s"] > 1.1 * s["rule_h_s"]
                else "just: no margin"
                if s["first_fail_h_s"] > s["rule_h_s"]
                else "no: fails inside the rule's limit"
            )
            if s["rule_h_s"] < 1e-3:
                verdict += (
                    f"; the paper's h = 1 ms is beyond this h_rule"
                    f"{' and fails' if s['first_fail_h_s'] <= 1e-3 else ''}"
                )
            lines.append(
                "| 'sampling frequency not less than about ten times the largest closed-loop natural "
                "frequency' "
                f"| {_series_label(s)} (in process) | h_rule = {1e3 * s['rule_h_s']:.3f} ms; ok up to "
                f"{1e3 * s['last_ok_h_s']:.3f} ms, fails from {1e3 * s['first_fail_h_s']:.3f} ms | "
                f"{verdict} |"
            )
    return lines


def _paragraphs(by: dict[str, ScenarioReport]) -> list[str]:
    out: list[str] = []
    ideal, me, mei = by.get("ideal"), by.get("model_error"), by.get("model_error_integral")
    mec, meic = by.get("model_error_consistent"), by.get("model_error_integral_consistent")

    # 0. what is left without model error
    if ideal is not None:
        from flexjoint_core.assembly import build_gains

        t_b, jumps = last_motion_jerk_steps(ideal.params)
        cp = ideal.params["flexjoint_controller"]
        gains = build_gains(cp, len(jumps), 1)
        peak, t_peak = jerk_step_response(gains.C[:, 0], gains.integral)
        run = ideal.run
        win = (run.t >= t_b) & (run.t <= t_b + 0.2)
        abs_e = np.abs(run.y_desired - run.y)[win]
        if win.any():
            err, t_err = abs_e.max(axis=0), run.t[win][np.argmax(abs_e, axis=0)]
            in_bag = (
                f"({', '.join(_mm(v) for v in err)}) mm at t = ({', '.join(f'{v:.3g}' for v in t_err)}) s in "
                "the bag"
            )
        else:
            in_bag = "not in this recording (it ends before)"
        s = ideal.summary
        out += [
            "### 0. Without model error: what the remaining error is",
            "",
            f"`ideal` tracks well: max ‖e‖ {_mm(s['max_position_error_m'])} mm and max force error "
            f"{_g(s['max_force_error_n'])} N for t ≥ 0.15 s, {_g(s['final_position_error_m'] * 1e6)} µm and "
            f"{_g(s['final_force_error_n'])} N at the end, as in the paper's Figs 2 and 3. After the initial "
            "step the error left is two bumps at the ends of the cycloidal motion, where the desired jerk "
            "jumps "
            "(the paper: 'at the boundaries of the cycloidal trajectories the jerks are discontinuous'). The "
            "integration constants keep z and z' continuous, so the real jerk y(3) = z' cannot follow the "
            "jump: "
            "e(3) jumps by the jerk step and the error rings out through eq (12). At t = "
            f"{t_b:g} s the desired jerk steps by ({', '.join(f'{v:.4g}' for v in jumps)}) m/s³; the "
            f"4th-order ITAE dynamics with α = {float(cp['gains.alpha_rad_s'][0]):g} rad/s turn a unit jerk "
            f"step into a peak error of {peak:.3g} m, {t_peak * 1e3:.0f} ms later: "
            f"({', '.join(_mm(abs(v) * peak) for v in jumps)}) mm at t = {t_b + t_peak:.3g} s predicted, "
            f"{in_bag}. The same happens at t = 0.05 s, on top of the initial-step transient. It is the "
            "price of a "
            "bounded torque, independent of h, and not caused by the force ramp-down of t = 0.55-0.60 s that "
            "coincides with it (motion and force are decoupled when the model is exact).",
            "",
        ]
    # a. no steady-state error from a constant model error
    if me is not None:
        s, run = me.summary, me.run
        lam_f, gam_f = run.contact_force[-1], run.gamma[-1]
        ideal_txt = ""
        if ideal is not None:
            ideal_txt = (
                f" against {_mm(ideal.summary['max_position_error_m'])} mm and "
                f"{_g(ideal.summary['max_force_error_n'])} N without model error (`ideal`)"
            )
        alpha = float(me.params["flexjoint_controller"]["gains.alpha_rad_s"][0])
        out += [
            "### a. A constant model error leaves no steady-state error, even without the integral terms",
            "",
            f"`model_error` (20 % heavier and stiffer model, no C5, B3, measured force) ends with "
            f"‖y^d − y‖ = {_g(s['final_position_error_m'] * 1e6)} µm and abs(λ^d − λ) = "
            f"{_g(s['final_force_error_n'])} N at t = {run.t[-1]:g} s; its tracking errors for t ≥ 0.15 s "
            "are "
            f"at most {_mm(s['max_position_error_m'])} mm (rms {_mm(s['rms_position_error_m'])} mm) and "
            f"{_g(s['max_force_error_n'])} N{ideal_txt}. The paper's 'considerably large' tracking and "
            "steady-state errors are not reproduced. The reason is in eqs (20)-(23): integrating eq (10) "
            "twice "
            "makes the command acceleration z = A + B t + y_d'' + C1 e' + C2 e + C3 ∫e + C4 ∫∫e, so even the "
            "set 'without integral terms' (C5 = 0) holds one and two integrals of the error. With a model "
            "error "
            "the real acceleration is y'' = z + δ (δ: what the wrong model gets wrong); subtracting from "
            "y_d'' "
            "and differentiating twice, e'''' + C1 e''' + C2 e'' + C3 e' + C4 e = −δ''. A constant (even a "
            "ramping) δ drives nothing; only the changes of δ during the motion do, through "
            f"1/(s⁴ + C1 s³ + C2 s² + C3 s + C4) with static gain 1/C4 = 1/α⁴ = {1 / alpha**4:.2g} s⁴. The "
            f"bags show the constant part of δ being held: at t = {run.t[-1]:g} s the arm is at rest but "
            f"z = ({', '.join(f'{v:.3g}' for v in run.z[-1])}) m/s², i.e. z = −δ. The force channel is "
            "alike: "
            "Γ = A + B t + λ_d + B1 ∫p + B2 ∫∫p (p = λ^d − λ) gives p'' + B1 p' + B2 p = −d'' for a force "
            f"mismatch d = λ − Γ; at the end Γ = {_g(gam_f[0])} N while λ = {_g(lam_f[0])} N, so the "
            f"generator has absorbed d = {_g(lam_f[0] - gam_f[0])} N (the static analysis of the final pose "
            f"predicts λ − Γ = {_g(me.static.force_offset_n[0])} N and z = "
            f"({', '.join(f'{v:.3g}' for v in me.static.z_standing)}) m/s², see b).",
            "",
        ]
    # b. the consistent force source
    cons = [r for r in (mec, meic) if r is not None]
    if cons:
        parts = []
        for r in cons:
            k8 = _at(r.run, 0.8 * r.run.t[-1])
            parts.append(
                f"`{r.name}`: max abs(λ_used,k − Γ_k) = {_g(_gamma_identity(r), 2)} N; final λ = "
                f"{_g(r.run.contact_force[-1][0])} N against λ^d = {_g(r.run.lambda_desired[-1][0])} N "
                f"(force error {_g(force_error(r.run)[k8])} N at t = {r.run.t[k8]:.2g} s, "
                f"{_g(r.summary['final_force_error_n'])} N at the end; static prediction λ − Γ = "
                f"{_g(r.static.force_offset_n[0])} N)"
            )
        measured = [r for r in (me, mei) if r is not None]
        meas_txt = ""
        if measured:
            meas_txt = (
                " With the measured force the same offset is taken up by Γ: final Γ = "
                + ", ".join(f"{_g(r.run.gamma[-1][0])} N (`{r.name}`)" for r in measured)
                + ", final force error "
                + ", ".join(f"{_g(r.summary['final_force_error_n'])} N" for r in measured)
                + "."
            )
        out += [
            "### b. The paper's literal force source leaves a force offset that no integral term removes",
            "",
            "With `force_source: consistent` the controller computes λ_k from eq (28) with the rotor "
            "position "
            "ψ_k of eq (26). Eq (26) is built so that the model, with that ψ_k, produces exactly the "
            "commanded "
            "θ'' and the contact force Γ_k; eq (28) then returns λ_k = Γ_k identically. The force loop of "
            "eq (23) compares λ^d with Γ, not with the real force, and drives Γ to λ^d; B3 ∫(λ^d − Γ) can "
            "only "
            "do the same. The real force differs from Γ by whatever the model gets wrong in the normal "
            "direction, which the position feedback cannot see (the arm cannot move normal to the plane). At "
            "rest: the controller's torque is T = G_m + (M_m + I_m) R⁻¹[0; z] + Eᵀ Γ (eqs 26, 29, 27, 17 "
            "with "
            "θ' = ψ' = 0; I_m because eq (17) pays for the rotor rate h R⁻¹[0; z] eq (27) asks for), the "
            "real "
            "arm carries T − G = Eᵀ λ, and the model's 20 % surplus gravity G_m − G splits into a standing z "
            "along the plane and a force λ − Γ into it. "
            + "; ".join(parts)
            + ". The offset is the same with "
            "and without the integral terms; at t = 1 s it is still settling towards the static value. "
            "During the motion the inertial part of the model error adds to it: the real force departs from "
            "λ^d by up to "
            + " and ".join(f"{_g(float(force_error(r.run).max()))} N (`{r.name}`)" for r in cons)
            + " while λ_used follows λ^d to within "
            + " and ".join(
                f"{_g(float(np.abs(r.run.lambda_desired - r.run.lambda_used).max()), 2)} N" for r in cons
            )
            + " (fig_force)."
            + meas_txt,
            "",
        ]
    # c. spring deflections
    defl = [r for r in (mei, meic) if r is not None] or [r for r in (me, ideal) if r is not None]
    if defl:
        r0 = defl[0]
        bound = gravity_torque_bound(r0.params, r0.run.theta[-1])
        k = bound["stiffness_n_m_per_rad"]
        need = np.radians(np.abs(PAPER_DEFLECTION_DEG)) * k
        lines = []
        for r in defl:
            lines.append(
                f"`{r.name}`: recorded θ − ψ = {_deg(r.summary['final_spring_deflection_deg'])}°, "
                f"−K⁻¹(G + Eᵀλ) with the recorded final λ = {_g(r.run.contact_force[-1][0])} N: "
                f"{_deg(r.static.deflection_deg)}°, −K⁻¹G: {_deg(r.static.deflection_no_force_deg)}°"
            )
        g_f = r0.static.gravity_torque_nm
        cons_txt = ""
        if meic is not None:
            d = meic.summary["final_spring_deflection_deg"]
            cons_txt = (
                f" With the literal force source the leftover normal force (λ = "
                f"{_g(meic.run.contact_force[-1][0])} N, b) adds −K⁻¹Eᵀλ: `{meic.name}` ends at "
                f"{_deg(d)}°, which brings joint 2 to {d[1]:.2f}°, near the printed value, but moves "
                f"joint 1 off 0 and leaves joint 3 at {d[2]:.2f}°."
            )
        out += [
            "### c. Final spring deflections: (0, 0.36°, −0.51°) in the paper",
            "",
            "At rest eq (1) reads G(θ) + K(θ − ψ) + Eᵀλ = 0, so θ − ψ = −K⁻¹(G(θ) + Eᵀλ), and −K⁻¹G(θ) once "
            "the force is back to zero. " + "; ".join(lines) + ". The recorded deflections are this static "
            "equilibrium. Joint 1 turns about the vertical, so gravity cannot load it: 0, as printed. At "
            "the "
            f"final pose G = ({', '.join(f'{v:.3g}' for v in g_f)}) N m. Over all poses the largest gravity "
            f"torque of joint 3 is {bound['max_gravity_torque_nm'][2]:.3g} N m (m3 g CA/2 for the uniform "
            f"4.3 kg, 1 m link), {bound['max_deflection_deg'][2]:.3g}° at k3 = {k[2]:g} N m/rad; the printed "
            f"−0.51° needs {need[2]:.3g} N m, more than twice that (all of m3 at A would give "
            f"{2 * bound['max_gravity_torque_nm'][2]:.3g} N m, still short), so −0.51° is not reachable with "
            "the printed parameters (also not by the deflection of the model, 20 % heavier and stiffer: "
            "the same "
            f"−K⁻¹G). Joint 2's 0.36° needs {need[1]:.3g} N m against {abs(g_f[1]):.3g} N m "
            f"here (its largest over all poses is {bound['max_gravity_torque_nm'][1]:.3g} N m)." + cons_txt,
            "",
        ]
    # d. iterations
    if by:
        rows = [
            "| scenario | "
            + " | ".join(f"N = {n}" for n in range(1, 1 + max(r.iterations["max"] for r in by.values())))
            + " | max first correction [rad/s] | median ρ | max ρ |",
            "|---|" + "---|" * (3 + max(r.iterations["max"] for r in by.values())),
        ]
        nmax = max(r.iterations["max"] for r in by.values())
        for r in by.values():
            it = r.iterations
            rows.append(
                f"| `{r.name}` | "
                + " | ".join(str(it["histogram"].get(n, 0)) for n in range(1, nmax + 1))
                + f" | {_g(it['first_correction_max_rad_s'], 2)} (t = {it['t_first_correction_max_s']:.3g} s)"
                f" | {_g(it['rho_median'], 2)} | {_g(it['rho_max'], 2)} |"
            )
        ref = ideal or next(iter(by.values()))
        it = ref.iterations
        eps = it["tolerance"]
        n_pred = 1 + math.log(it["first_correction_max_rad_s"] / eps) / math.log(1 / it["rho_max"])
        h = ref.summary["h_s"]
        out += [
            "### d. Functional iterations of eq (29): up to "
            f"{max(r.iterations['max'] for r in by.values())}, not 3",
            "",
            "Samples per number N of solves of eq (29) until two iterates differ by less than ε = "
            f"{eps:g} rad/s (ControllerState.iterations), with the estimated contraction factor ρ per "
            "iteration "
            "(module run_analysis: ρ ≈ (last change / first correction)^(1/(N−1)), the first correction "
            "taken "
            "as abs(θ'_{k+1} − θ'_k) from consecutive states):",
            "",
            *rows,
            "",
            "The iteration starts from θ'_k, so its first correction is the whole step h θ'' and every "
            "further "
            "one shrinks by ρ; it stops after N ≈ 1 + log(first/ε)/log(1/ρ) solves. ρ is set by how much "
            "A(θ_k + h v, v) and b move with v, i.e. ~h abs(θ') (median ρ/(h abs(θ')) = "
            f"{_g(it['rho_per_h_speed_median'], 2)} in `{ref.name}` while the arm moves fast, peak abs(θ') = "
            f"{_g(it['speed_max_rad_s'], 2)} rad/s, h = {1e3 * h:g} ms). In `{ref.name}` the first "
            "correction "
            f"reaches {_g(it['first_correction_max_rad_s'], 2)} rad/s (at t = "
            f"{it['t_first_correction_max_s']:.3g} s, the arm accelerating after the initial step) and ρ "
            f"reaches {_g(it['rho_max'], 2)}: 1 + log({_g(it['first_correction_max_rad_s'], 2)}/{eps:g})"
            f"/log(1/{_g(it['rho_max'], 2)}) = {n_pred:.1f}, so 4-5 solves are what a 1e-10 tolerance on the "
            "absolute change costs at this speed and h. Three would need ρ below about "
            f"{_g(math.sqrt(eps / it['first_correction_max_rad_s']), 2)}; the paper does not say how it "
            "counted (e.g. excluding the first solve and the final check would make our 5 into 3).",
            "",
        ]
    # e. constraint drift
    if by:
        items = []
        for r in by.values():
            v = r.violation
            n = len(v)
            items.append(
                f"`{r.name}` {_g(float(v.max()), 2)} m (first half: {_g(float(v[: n // 2 + 1].max()), 2)} m)"
            )
        worst = max(float(r.violation.max()) for r in by.values())
        smallest = min(r.summary["final_position_error_m"] for r in by.values())
        out += [
            "### e. Constraint drift of the plant integrator",
            "",
            "The plant integrates eq (30) at the acceleration level (E θ'' + Ė θ' + Ġ = 0) with RK4, "
            "4 substeps of h/4 per sample and no stabilisation, so g(θ) = 0 and ġ = 0 hold only up to the "
            "accumulated truncation and round-off error, which nothing pulls back. abs(g) from the recorded "
            "θ "
            "with the core's kinematics, max over the run (and over its first half): "
            + "; ".join(items)
            + f". The drift grows over the run but stays {smallest / worst:.2g} times below even the "
            "smallest final "
            "position error and some 8 orders of magnitude below the tracking errors during the motion, so "
            "it "
            "does not affect any result here; runs much longer than these would need a stabilised "
            "constraint (e.g. Baumgarte terms in eq 30) or a projection.",
            "",
        ]
    # f. integral case transients
    if me is not None and mei is not None:
        e_me, e_mei = position_error(me.run), position_error(mei.run)
        settled = mei.run.t >= SETTLED_FROM_S
        t_max = float(mei.run.t[settled][np.argmax(e_mei[settled])])
        early = mei.run.t < SETTLED_FROM_S
        k_peak = int(np.argmax(np.where(mei.run.t > 0.06, e_mei, 0.0) * early))
        # the generators' own running integral I1 = sum_k h e_k (rectangle rule, as command_generator)
        area_me = me.summary["h_s"] * np.sum(me.run.y_desired - me.run.y, axis=0)
        area_mei = mei.summary["h_s"] * np.sum(mei.run.y_desired - mei.run.y, axis=0)
        where = (
            "at the start of that window, still on the way down"
            if t_max <= SETTLED_FROM_S + 2 * mei.summary["h_s"]
            else f"at t = {t_max:.3g} s"
        )
        out += [
            "### f. The integral terms do not reduce the errors during the motion",
            "",
            "For t ≥ 0.15 s `model_error_integral` has max ‖e‖ = "
            f"{_mm(mei.summary['max_position_error_m'])} mm "
            f"against {_mm(me.summary['max_position_error_m'])} mm without the integral terms, {where}. It "
            "is the "
            "response to the initial 57 mm step of the desired position, not to the model error: with "
            "C5 ∫e in eq (10) the steady state of e'''' + C1 e''' + C2 e'' + C3 e' + C4 e + C5 ∫e = 0 needs "
            "∫₀^∞ e dt = 0, so the positive area of the initial error must be paid back by an overshoot. The "
            f"bags show it: ‖e‖ = {_mm(e_mei[k_peak])} mm at t = {mei.run.t[k_peak]:.2g} s (against "
            f"{_mm(e_me[k_peak])} mm without integral terms), and the running integral the controller keeps, "
            f"Σ_k h (y^d − y)_k over the run, is "
            f"({', '.join(f'{v:.2g}' for v in area_mei)}) m s against "
            f"({', '.join(f'{v:.2g}' for v in area_me)}) "
            f"m s. The fifth-order ITAE set with the same α is also a little slower (slowest pole real part "
            f"−{_slowest_motion_pole(mei.params):.3g} rad/s against −{_slowest_motion_pole(me.params):.3g} "
            "rad/s). "
            "Both sets end with negligible errors when the measured force is fed back (a).",
            "",
        ]
    # g. the largest torque step
    if by:
        items = []
        for r in by.values():
            d = np.abs(np.diff(r.run.torque, axis=0))
            k, j = np.unravel_index(int(np.argmax(d)), d.shape)
            items.append(
                f"`{r.name}` {_g(float(d[k, j]))} N m (T{j + 1}, between t = {r.run.t[k]:.3g} and "
                f"{r.run.t[k + 1]:.3g} s)"
            )
        ratio = ""
        if me is not None and mei is not None:
            from flexjoint_core.assembly import build_gains

            c_me = build_gains(me.params["flexjoint_controller"], 2, 1).C[3, 0]
            c_mei = build_gains(mei.params["flexjoint_controller"], 2, 1).C[3, 0]
            ratio = (
                " The integral set's step is "
                f"{mei.summary['max_torque_step_nm'] / me.summary['max_torque_step_nm']:.2g}"
                f" times larger, about its C4 ratio ({c_mei:.3g} / {c_me:.3g} = {c_mei / c_me:.2g})."
            )
        out += [
            "### g. The largest torque step is the answer to the initial position step",
            "",
            "Max abs(T_{k+1} − T_k): " + "; ".join(items) + ". The start is bumpless (z and z' continue the "
            "measured rest), but from the second sample on z'' = y_d'''' + C1 e''' + ... + C4 e (eq 10) "
            "carries C4 e(0) with e(0) the 57 mm initial step, and a flexible-joint robot's torque is tied "
            "to "
            "the fourth derivative of y (T acts on ψ'', which reaches y only through K and the links): z'' "
            "steps, so T steps once." + ratio,
            "",
        ]
    return out


def _series_label(s: dict) -> str:
    return (
        f"`{s.get('scenario', 'ideal')}`, β = {s['beta_rad_s']:g} rad/s, {s['force_source']} force, "
        f"{'with' if s['integral'] else 'no'} integral terms"
    )


def _limit_ratio(s: dict) -> float:
    ok, bad = s["last_ok_h_s"], s["first_fail_h_s"]
    return (2 * math.pi / (0.5 * (ok + bad)) / s["omega_max_rad_s"]) if ok and bad else math.nan


def _pick(study: dict, *, scenario="ideal", force_source="measured", integral=False, beta=None) -> list[dict]:
    return [
        s
        for s in study["series"]
        if s.get("scenario", "ideal") == scenario
        and s["force_source"] == force_source
        and s["integral"] == integral
        and (beta is None or s["beta_rad_s"] == beta)
        and s["first_fail_h_s"]
    ]


def _ringing(run: RunData, t0: float = 0.002, t1: float = 0.15) -> tuple[float, float]:
    """Dominant frequency [Hz] of the force error's high-frequency part over [t0, t1] (second difference,
    Hann window) and its spectral peak over the median (how clearly it rings)."""
    win = (run.t > t0) & (run.t < t1)
    x = np.diff((run.lambda_desired - run.contact_force)[win, 0], 2)
    if len(x) < 16:
        return math.nan, math.nan
    spectrum = np.abs(np.fft.rfft(x * np.hanning(len(x))))
    freq = np.fft.rfftfreq(len(x), float(np.median(np.diff(run.t))))
    i = int(np.argmax(spectrum[1:])) + 1
    return float(freq[i]), float(spectrum[i] / np.median(spectrum))


def _study_section(study: dict, by: dict[str, ScenarioReport] | None = None) -> list[str]:
    lines = [
        "## Sampling time (section 4's rule)",
        "",
        "![sampling study](sampling_study.png)",
        "",
        f"{study['source'][0].upper() + study['source'][1:]}; 1 s each, at increasing h until a run fails "
        f"({study['failure']}; divergence_m = {study['divergence_m']:g} m, divergence_n = "
        f"{study.get('divergence_n', float('nan')):g} N), then bisection between the last good and the first "
        "failed h; every number is in `sampling_study.json`. ω_max is the largest closed-loop natural "
        "frequency "
        "(flexjoint_core.gains.closed_loop_poles), the rule's limit h_rule = 2π/(10 ω_max).",
        "",
        "| series | ω_max [rad/s] | h_rule [ms] | last ok h [ms] | first failed h [ms] | "
        "2π/h/ω_max at the limit | λ = Γ recursion stable up to [ms] |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in study["series"]:
        ok, bad = s["last_ok_h_s"], s["first_fail_h_s"]
        lines.append(
            f"| {_series_label(s)} | {s['omega_max_rad_s']:.0f} | {1e3 * s['rule_h_s']:.3f} | "
            f"{'–' if ok is None else f'{1e3 * ok:.3f}'} | {'–' if bad is None else f'{1e3 * bad:.3f}'} | "
            f"{_g(_limit_ratio(s))} | {1e3 * s['force_loop_bound_h_s']:.3f} |"
        )
    lines.append("")
    base = sorted(_pick(study), key=lambda s: -s["beta_rad_s"])
    if base:
        a = base[0]
        below = [r for r in a["runs"] if r["status"] == "ok" and r["h_s"] <= a["rule_h_s"] + 1e-12]
        txt = (
            f"**Where the rule holds.** Without the integral terms it holds with margin: for β = "
            f"{a['beta_rad_s']:g} rad/s every h up to h_rule = {1e3 * a['rule_h_s']:.3f} ms works and the "
            f"control fails only from {1e3 * a['first_fail_h_s']:.3f} ms "
            f"({100 * (a['first_fail_h_s'] / a['rule_h_s'] - 1):.0f} % beyond), at a sampling frequency of "
            f"about {_limit_ratio(a):.2g} ω_max instead of 10 ω_max."
        )
        if len(base) > 1:
            b = base[1]
            txt += (
                f" Halving the force bandwidth to β = {b['beta_rad_s']:g} rad/s moves the limit to "
                f"{1e3 * b['first_fail_h_s']:.3f} ms, {b['first_fail_h_s'] / a['first_fail_h_s']:.2f} times "
                f"as far (the rule: {b['rule_h_s'] / a['rule_h_s']:.2f}), at {_limit_ratio(b):.2g} ω_max: "
                "the "
                "threshold scales with 1/ω_max as the rule says; the fastest loop, the force loop "
                "(ω_max = β ≫ α), is the one that goes unstable."
            )
        if below:
            pe = [r["max_position_error_m"] for r in below]
            fe = [r["max_force_error_n"] for r in below]
            txt += (
                f" Below h_rule the position error hardly depends on h ({_mm(min(pe))}-{_mm(max(pe))} mm max "
                f"for t ≥ 0.15 s) while the force error grows about in proportion to h "
                f"({_g(min(fe))}-{_g(max(fe))} N): 'not sensitive to the size of the time step' holds for "
                "the motion."
            )
        lines += [txt, ""]
    integ = _pick(study, integral=True)
    integ_me = _pick(study, scenario="model_error_integral", integral=True)
    if integ:
        s = integ[0]
        inside = s["first_fail_h_s"] < s["rule_h_s"]
        txt = (
            f"With the integral terms the rule is not enough: ω_max = {s['omega_max_rad_s']:.0f} rad/s "
            f"(the ITAE_3 force poles), h_rule = {1e3 * s['rule_h_s']:.3f} ms, and without model error the "
            f"control fails from {1e3 * s['first_fail_h_s']:.3f} ms, "
            + (
                f"{100 * (1 - s['first_fail_h_s'] / s['rule_h_s']):.1f} % inside the rule's limit"
                if inside
                else f"{100 * (s['first_fail_h_s'] / s['rule_h_s'] - 1):.1f} % beyond it"
            )
            + f" ({_limit_ratio(s):.3g} ω_max). The paper's own h = 1 ms is outside its rule for this gain "
            f"set (2π/h = {2 * math.pi / 1e-3:.0f} rad/s = {2 * math.pi / 1e-3 / s['omega_max_rad_s']:.2g} "
            "ω_max) and does not work on the exact model."
        )
        if integ_me:
            m = integ_me[0]
            txt += (
                f" In the paper's Figs 7-9 setting (`model_error_integral`) it works up to "
                f"{1e3 * m['last_ok_h_s']:.3f} ms and fails from {1e3 * m['first_fail_h_s']:.3f} ms: at "
                f"h = 1 ms it is {100 * (1 - 1e-3 / m['first_fail_h_s']):.0f} % from its stability limit."
            )
        variants = study.get("integral_h1ms_model_error_variants") or []
        if variants:

            def lab(r):
                o = r["controller_overrides"]
                return "/".join(
                    f"{o.get(f'model_error.{k}', 1.0):g}"
                    for k in ("mass_scale", "stiffness_scale", "rotor_inertia_scale")
                )

            okv = [lab(r) for r in variants if r["status"] == "ok"]
            badv = [lab(r) for r in variants if r["status"] != "ok"]
            txt += (
                " At h = 1 ms with the integral terms, model scales (mass/stiffness/rotor inertia) "
                f"{', '.join(okv) or 'none'} run and {', '.join(badv) or 'none'} fail: the paper's run is "
                "stable only thanks to its particular model error (all three 20 % high)."
            )
        mei = (by or {}).get("model_error_integral")
        me = (by or {}).get("model_error")
        if mei is not None:
            f_mei, q_mei = _ringing(mei.run)
            txt += (
                f" The bag of `model_error_integral` shows how close it is: its force error rings at "
                f"{f_mei:.0f} Hz (a period of {1 / (f_mei * mei.summary['h_s']):.2g} samples, spectral peak "
                f"{q_mei:.0f} times the median) and dies out slowly (fig_force)"
            )
            if me is not None:
                f_me, q_me = _ringing(me.run)
                txt += f", while `model_error` has no such line (peak {q_me:.0f} times the median)"
            txt += "."
        lines += [txt, ""]
    cons = _pick(study, force_source="consistent")
    if cons:
        s = cons[0]
        lines += [
            "**Why about 8 ω_max.** With the consistent force source (λ_used = Γ_k, see b) the force loop is "
            "exactly the recursion of the command generator: e_k = λ^d − Γ_k, I1_k = I1_{k−1} + h e_k, "
            "I2_k = I2_{k−1} + h I1_k, Γ_{k+1} = λ^d + B1 I1_k + B2 I2_k, with characteristic equation "
            "(z − 1)² + B1 h (z − 1) + B2 h² z = 0, stable (Jury) for βh < 1.041 with B1 = 1.4 β, B2 = β²: "
            f"h < {1e3 * s['force_loop_bound_h_s']:.3f} ms at β = {s['beta_rad_s']:g} rad/s. Those runs fail "
            f"from {1e3 * s['first_fail_h_s']:.3f} ms (at {1e3 * s['last_ok_h_s']:.3f} ms, just past the "
            "bound, "
            "the growth is still too slow to fail within 1 s): the recursion bound is the limit. With the "
            "measured force the real force follows Γ through the springs and the rotor dynamics, which adds "
            "phase lag, and the limit drops to βh ≈ "
            + (
                f"{base[0]['beta_rad_s'] * 0.5 * (base[0]['last_ok_h_s'] + base[0]['first_fail_h_s']):.2g}"
                if base
                else "?"
            )
            + " (2π/(βh) ≈ 8), and the rule's factor 10 leaves some 20 % margin over it. The ITAE_3 set of "
            "the integral terms is less tolerant: its recursion alone is stable only for βh < "
            + (f"{integ[0]['beta_rad_s'] * integ[0]['force_loop_bound_h_s']:.3g}" if integ else "?")
            + ", and with the measured force it needs 2π/h ≥ "
            + (f"{_limit_ratio(integ[0]):.3g}" if integ else "?")
            + " ω_max: there the rule has no margin.",
            "",
        ]
    return lines


def _pace_sentence(reports: list[ScenarioReport]) -> str:
    """How fast the runs went: wall time per simulated time, and what a 'miss' means in lockstep."""
    ratios = [
        r.summary["wall_time_s"] / r.summary["duration_s"] for r in reports if r.summary["duration_s"] > 0
    ]
    if not ratios:
        return ""
    text = (
        f"The runs took {min(ratios):.2g}-{max(ratios):.2g} s of wall time per simulated second "
        f"({'slower' if min(ratios) > 1 else 'faster' if max(ratios) < 1 else 'around'} than real time)."
    )
    modes = {r.params["flexjoint_plant"]["mode"] for r in reports if r.timing.source == "plant log"}
    if modes == {"lockstep"}:
        text += (
            " In lockstep mode the plant waits for each torque, so a 'miss' is a torque that did not come "
            "within timeout_s, not a missed real-time deadline."
        )
    return text


def render_report(reports: list[ScenarioReport], study: dict | None, results_dir: Path) -> str:
    """The text of results/report.md."""
    by = {r.name: r for r in reports}
    origins = sorted({r.run.origin for r in reports})
    timing_src = sorted({r.timing.source for r in reports})
    param_src = sorted(
        {
            r.params_source.split(":")[0] if ":" in r.params_source else "config/<scenario>.yaml"
            for r in reports
        }
    )
    lines = [
        "# flexjoint: the paper's numerical example, reproduced",
        "",
        "Generated by `python -m flexjoint_analysis.report` from the recorded bags `results/<scenario>/bag/` "
        "(every number and curve below is read from the bags' messages: /flexjoint/state, "
        "/flexjoint/controller_state, /flexjoint/torque), except the sampling-time study (in-process runs, "
        "see its section) and the model quantities (G, M, |g|) that the core computes from the recorded θ.",
        "",
        f"- Bags from: {'; '.join(origins)}.",
        f"- Scenario parameters (model error, integral terms, gains, h): {', '.join(param_src)} "
        + (
            "(the bags' metadata.yaml carries no parameters: custom_data is empty)"
            if all(r.params_source.startswith("config/") for r in reports)
            else "(from the bags' metadata.yaml custom_data where present)"
        )
        + "; force source: ControllerState.force_source.",
        f"- Wall time and deadline misses: {', '.join(timing_src)} "
        "(the plant node logs 'done: N samples, M misses, ..., wall time X s' and publishes no /diagnostics; "
        "without its log the bag's wall-clock span of /flexjoint/state is used and misses are state samples "
        "without a recorded TorqueCommand). " + _pace_sentence(reports),
        "- Errors: position ‖y^d − y‖ from ControllerState (y from the measured θ), force abs(λ^d − λ) "
        "with λ the "
        "plant's true contact force (FlexJointState.contact_force); max and rms over t ≥ "
        f"{SETTLED_FROM_S:g} s.",
        "",
        "## Summary",
        "",
        *_comparison_table(reports),
        "",
        "## What the paper states, and what the bags show",
        "",
        *_paper_table(by, study),
        "",
        "## The differences, explained",
        "",
        *_paragraphs(by),
    ]
    if study:
        lines += _study_section(study, by)
    lines += [
        "## Figures",
        "",
        "Per scenario: position response y1, y2 against y^d (the paper's Figs 2, 4, 7), contact force "
        "against "
        "λ^d (Figs 3, 5, 8), control torques (Figs 6, 9; the paper shows none for the ideal case) and the "
        "errors on log scales. All scenarios' errors together:",
        "",
        "![error comparison](comparison_errors.png)",
        "",
    ]
    for r in reports:
        lines += [f"### `{r.name}`", ""]
        for key, title in (
            ("position", "position"),
            ("force", "contact force"),
            ("torque", "torques"),
            ("errors", "errors (log)"),
        ):
            if key in r.figures:
                rel = os.path.relpath(r.figures[key], results_dir)
                lines.append(f"![{r.name}: {title}]({rel})")
        lines.append("")
    lines += [
        "## Run records",
        "",
        "| scenario | messages per topic | unpaired / duplicate samples | "
        "wall-time source | parameters | controller /diagnostics (last) |",
        "|---|---|---|---|---|---|",
    ]
    for r in reports:
        counts = ", ".join(f"{t}: {n}" for t, n in sorted(r.run.counts.items()))
        unpaired = ", ".join(f"{t}: {n}" for t, n in r.run.unpaired.items())
        diag = [d for _, d in r.run.diagnostics if d["name"].endswith("flexjoint_controller")]
        diag_txt = "none recorded"
        if diag:
            v = diag[-1]["values"]
            diag_txt = (
                f"{diag[-1]['message']}; samples {v.get('samples', '?')}, failed steps "
                f"{v.get('failed steps', '?')}, holding torques {v.get('holding torques', '?')}"
            )
        lines.append(
            f"| `{r.name}` | {counts} | {unpaired}; duplicates {r.run.duplicates} | "
            f"{r.timing.source}{' (' + r.timing.detail + ')' if r.timing.detail else ''} | "
            f"{r.params_source} | {diag_txt} |"
        )
    lines.append("")
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------ entry point


def _load_or_run_study(results_dir: Path, mode: str) -> dict | None:
    path = results_dir / "sampling_study.json"
    if mode == "run" or (mode == "auto" and not path.is_file()):
        from flexjoint_analysis.sampling_study import run_study

        print("report: running the sampling-time study (in process) ...", flush=True)
        path.write_text(json.dumps(run_study(), indent=2) + "\n")
    if not path.is_file():
        return None
    study = json.loads(path.read_text())
    png = results_dir / "sampling_study.png"
    if not png.is_file() or png.stat().st_mtime < path.stat().st_mtime:
        from flexjoint_analysis.sampling_study import plot_study

        plot_study(study, png)
    return study


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="report", description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--results",
        default=os.environ.get("FLEXJOINT_RESULTS_DIR", "results"),
        help="results root with <scenario>/bag folders (default: $FLEXJOINT_RESULTS_DIR or results)",
    )
    ap.add_argument(
        "--config-dir",
        default=None,
        help="scenario parameter files <scenario>.yaml (default: flexjoint_core's config/)",
    )
    ap.add_argument("--scenarios", nargs="*", default=None, help="only these scenarios (default: every bag)")
    ap.add_argument(
        "--sampling-study",
        choices=("auto", "run", "skip"),
        default="auto",
        help="auto: run the study if results/sampling_study.json is missing (default)",
    )
    ap.add_argument("--no-figures", action="store_true", help="summaries and report.md only")
    args = ap.parse_args(argv)
    results_dir = Path(args.results)
    scenarios = args.scenarios or find_scenarios(results_dir)
    if not scenarios:
        print(f"report: no <scenario>/bag folder under {results_dir}", file=sys.stderr)
        return 2
    reports, failed = [], []
    for scenario in scenarios:
        try:
            r = analyse_scenario(
                results_dir,
                scenario,
                config_dir=Path(args.config_dir) if args.config_dir else None,
                figures=not args.no_figures,
            )
        except (MissingTopicError, FileNotFoundError, ValueError) as exc:
            print(f"report: {scenario}: {exc}", file=sys.stderr)
            failed.append(scenario)
            continue
        reports.append(r)
        s = r.summary
        print(
            f"report: {scenario}: max |e| {_mm(s['max_position_error_m'])} mm, max force error "
            f"{_g(s['max_force_error_n'])} N, final {_mm(s['final_position_error_m'])} mm / "
            f"{_g(s['final_force_error_n'])} N, iterations <= {s['iterations_max']}"
        )
    if reports:
        if not args.no_figures:
            from flexjoint_analysis.report_figures import plot_error_comparison

            plot_error_comparison([r.run for r in reports], results_dir / "comparison_errors.png")
        study = _load_or_run_study(results_dir, args.sampling_study)
        (results_dir / "report.md").write_text(render_report(reports, study, results_dir))
        print(f"report: wrote {results_dir / 'report.md'}")
    return 2 if failed or not reports else 0


if __name__ == "__main__":
    sys.exit(main())
