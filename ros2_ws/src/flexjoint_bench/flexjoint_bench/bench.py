"""`make bench` (project issue #7): performance of the controller step, the plant, the ROS loop, 1 kHz real
time and the recorder, measured in one run on this machine; writes results/bench.json and prints tables.

    python -m flexjoint_bench.bench

Sections (in this order; each prints its table when done):
  core      the controller step over the recorded ideal scenario at h = 1 ms (median, p99, iterations),
            with the paper's start of eq (29), with warm_start, and with the garbage collector off;
            the plant step at the scenario's substeps; the cost of the step's building blocks
  profile   pyinstrument profile of the controller step: where the time goes
  scaling   the same controller on n-joint flexible chains (flexjoint_core.chain_robot), n = 3, 6, 7, 12:
            closed-loop check (converges, tracks), cost per step against n, log-log exponent
  lockstep  the real plant, controller and trajectory nodes in lockstep over DDS (5 s simulated), with a
            two-process ping-pong of a FlexJointState before and after it: the ceiling of any lockstep loop
  realtime  1 kHz for 30 s per configuration (bench_realtime): deadline misses, latency, jitter; the best
  recorder  the real nodes with the recorder for 60 s simulated: messages per second, recorder VmRSS growth

Environment (all optional):
  FLEXJOINT_BENCH_QUICK=1        short runs (about 1 min in all): fewer repeats, 1 s real time per
                                 configuration, 10 s simulated with the recorder, 2 s ping-pong
  FLEXJOINT_BENCH_SECTIONS       comma-separated subset of: core, profile, scaling, lockstep, realtime,
                                 recorder
  FLEXJOINT_BENCH_REALTIME_S     seconds per real-time configuration (default 30)
  FLEXJOINT_BENCH_RECORDER_S     simulated seconds of the recorder run (default 60)
  FLEXJOINT_BENCH_LOCKSTEP_S     simulated seconds of the lockstep run (default 5)
  FLEXJOINT_BENCH_DOMAIN_BASE    first ROS_DOMAIN_ID used (default 60; the run uses up to 12 from there)
  FLEXJOINT_RESULTS_DIR          output folder (default <repo>/results)
  FLEXJOINT_BENCH_KEEP=1         keep the temp folders (node logs, the recorder's bag); also kept when a
                                 section failed

Nothing here asserts a timing: the goals are printed with met / not met and stored in bench.json. The
machine is shared and noisy: compare figures of one run (ratios), not runs of different days.
"""

from __future__ import annotations

import gc
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from flexjoint_bench import bench_core, bench_realtime, bench_ros
from flexjoint_bench.bench_stats import Goal, check_goals, format_table, machine_info

SECTIONS = ("core", "profile", "scaling", "lockstep", "realtime", "recorder")
CHAIN_SIZES = (3, 6, 7, 12)

GOALS = (
    Goal("controller_step_us_median", 40.0, "controller step median, 3R ideal, h = 1 ms [us]"),
    Goal("controller_step_us_p99", 150.0, "controller step p99, 3R ideal [us]"),
    Goal("lockstep_to_pingpong_ratio", 0.60, "lockstep rate / ping-pong ceiling", at_least=True),
    Goal("realtime_deadline_miss_ratio", 0.001, "1 kHz deadline misses (best configuration)"),
    Goal("realtime_latency_us_p99", 500.0, "1 kHz latency publish -> torque p99 (best) [us]"),
    Goal("recorder_rss_growth_mb", 5.0, "recorder memory flat: VmRSS growth over the run [MB]"),
)


def _env_float(name: str, default: float) -> float:
    value = os.environ.get(name)
    if value is None or value == "":
        return default
    try:
        return float(value)
    except ValueError:
        print(f"[bench] {name}={value!r} is not a number; using {default}", file=sys.stderr)
        return default


class Settings:
    def __init__(self) -> None:
        self.quick = os.environ.get("FLEXJOINT_BENCH_QUICK", "") not in ("", "0")
        q = self.quick
        self.repeats = 2 if q else 5
        self.plant_repeats = 1 if q else 2
        self.profile_passes = 3 if q else 10
        self.chain_duration_s = 0.8
        self.chain_repeats = 2 if q else 4
        self.lockstep_s = _env_float("FLEXJOINT_BENCH_LOCKSTEP_S", 2.0 if q else 5.0)
        self.pingpong_s = 2.0 if q else 5.0
        self.realtime_s = _env_float("FLEXJOINT_BENCH_REALTIME_S", 1.0 if q else 30.0)
        self.recorder_s = _env_float("FLEXJOINT_BENCH_RECORDER_S", 10.0 if q else 60.0)
        self.domain_base = int(_env_float("FLEXJOINT_BENCH_DOMAIN_BASE", 60))
        chosen = os.environ.get("FLEXJOINT_BENCH_SECTIONS", "")
        self.sections = tuple(s.strip() for s in chosen.split(",") if s.strip()) or SECTIONS
        unknown = [s for s in self.sections if s not in SECTIONS]
        if unknown:
            raise SystemExit(
                f"[bench] FLEXJOINT_BENCH_SECTIONS: unknown {unknown}; accepted: {', '.join(SECTIONS)}"
            )
        root = bench_ros.repo_root()
        self.results_dir = Path(os.environ.get("FLEXJOINT_RESULTS_DIR") or root / "results")


def log(text: str = "") -> None:
    print(text, flush=True)


def _r(v: Any, nd: int = 1) -> Any:
    return round(v, nd) if isinstance(v, float) and math.isfinite(v) else v


# --------------------------------------------------------------------------------------------- sections


def _workdir(state: dict[str, Any], prefix: str) -> Path:
    """A temp folder for a section's logs and files; removed at the end unless FLEXJOINT_BENCH_KEEP=1."""
    path = bench_ros.temp_workdir(prefix)
    state.setdefault("workdirs", []).append(path)
    return path


def section_core(s: Settings, out: dict[str, Any], state: dict[str, Any]) -> None:
    rec, sim = bench_core.ideal_recording("ideal")
    state["rec"] = rec
    ctrl = bench_core.bench_controller("ideal", rec, s.repeats)
    # the same replay with the garbage collector off: how much of the tail is collection pauses
    gc.collect()
    gc.disable()
    try:
        params = bench_core.load_params("ideal")
        cp, tp = params["flexjoint_controller"], params["flexjoint_trajectory"]
        no_gc = bench_core.replay_controller(
            lambda: bench_core.build_controller(cp, bench_core.build_trajectory(tp)), rec, s.repeats
        )
    finally:
        gc.enable()
    ctrl["paper_start_gc_disabled"] = no_gc
    plant = bench_core.bench_plant("ideal", rec, s.plant_repeats)
    prims = bench_core.primitive_costs()
    base = ctrl["paper_start"]
    out["controller_step_us_median"] = base["step_us"]["median"]
    out["controller_step_us_p99"] = base["step_us"]["p99"]
    out["controller_step_warm_start_us_median"] = ctrl["warm_start"]["step_us"]["median"]
    out["controller_step_warm_start_us_p99"] = ctrl["warm_start"]["step_us"]["p99"]
    out["controller_step_gc_disabled_us_p99"] = no_gc["step_us"]["p99"]
    out["controller_iterations_mean"] = base["iterations_mean"]
    out["plant_step_us_median"] = plant["step_us"]["median"]
    out["plant_substep_us_median"] = plant["per_substep_us_median"]
    out["controller"] = ctrl
    out["plant"] = plant
    out["primitives_us_median"] = prims
    out["in_process_simulation"] = {
        "steps": int(len(sim.t)),
        "wall_s": sim.meta["wall_time_s"],
        "steps_per_s": len(sim.t) / sim.meta["wall_time_s"],
    }
    log("\n== controller step, 3R ideal scenario, h = 1 ms (replay of the in-process run) ==")
    rows = []
    for label, r in (
        ("paper start of (29)", base),
        ("warm_start", ctrl["warm_start"]),
        ("paper start, gc off", no_gc),
    ):
        rows.append(
            [label, r["step_us"]["median"], r["step_us"]["p99"], r["step_us"]["max"]]
            + [r["iterations_mean"], r["iterations_max"], r["us_per_iterate"]]
        )
    log(
        format_table(
            [
                "variant",
                "median us",
                "p99 us",
                "max us",
                "iters mean",
                "iters max",
                "us/iterate",
            ],
            rows,
        )
    )
    log(
        f"iterations of eq (29), paper start: {base['iteration_histogram']}; warm start: "
        f"{ctrl['warm_start']['iteration_histogram']}; one iterate ~{base['us_per_iterate']:.1f} us "
        "(slope of the step time over its iteration count)"
    )
    log(
        f"replayed torques equal the run's within {base['max_torque_deviation_from_run_nm']:.1e} N m "
        f"(warm start: {ctrl['warm_start']['max_torque_deviation_from_run_nm']:.1e})"
    )
    log(
        f"plant step (RK4, {plant['substeps']} substeps): median {plant['step_us']['median']:.0f} us, "
        f"p99 {plant['step_us']['p99']:.0f} us; per substep {plant['per_substep_us_median']:.0f} us; "
        f"one eq (30) evaluation {plant['eq30_evaluation_us_median']:.1f} us "
        f"(x {plant['eq30_evaluations_per_step']} per step)"
    )
    log(f"in-process closed loop (simulate): {out['in_process_simulation']['steps_per_s']:.0f} steps/s")
    log(
        "building blocks (each timed alone, median us): "
        + "; ".join(f"{k} {v:.2f}" for k, v in prims.items())
    )


def section_profile(s: Settings, out: dict[str, Any], state: dict[str, Any]) -> None:
    rec = state.get("rec") or bench_core.ideal_recording("ideal")[0]
    prof = bench_core.profile_controller("ideal", rec, s.profile_passes)
    out["profile"] = {k: v for k, v in prof.items() if k != "text"}
    if prof.get("available"):
        path = s.results_dir / "bench_profile.txt"
        path.write_text(prof["text"])
        out["profile"]["text_file"] = str(path)
        log("\n== profile of the controller step (pyinstrument, self time) ==")
        log(
            format_table(
                ["share %", "function"],
                [[100.0 * t["share"], t["function"]] for t in prof["top_self_time"][:12]],
            )
        )
        log(f"(call tree: {path})")


def section_scaling(s: Settings, out: dict[str, Any], state: dict[str, Any]) -> None:
    workdir = _workdir(state, "flexjoint_chains_")
    sc = bench_core.bench_scaling(
        CHAIN_SIZES, workdir, duration_s=s.chain_duration_s, repeats=s.chain_repeats
    )
    out["scaling"] = [
        {"n_joints": r["n_joints"], "controller_step_us_median": r.get("controller_step_us_median", math.nan)}
        for r in sc["rows"]
    ]
    out["scaling_exponent"] = sc["fit"].get("exponent", math.nan)
    out["scaling_detail"] = sc
    log(
        "\n== growth with the number of joints (flexible chains, task (x2, x3, theta_4..theta_n), "
        "evaluate() path) =="
    )
    rows = []
    for r in sc["rows"]:
        c = r["check"]
        rows.append(
            [
                r["n_joints"],
                c["converged"],
                c["tracks"],
                c["max_plane_error_mm"],
                c["max_joint_coordinate_error_mrad"],
                c["max_force_error_after_0p1s_n"],
                r.get("controller_step_us_median"),
                r.get("controller_step_us_p99"),
                r.get("iterations_mean"),
                r.get("us_per_iterate"),
            ]
        )
    log(
        format_table(
            [
                "n",
                "converged",
                "tracks",
                "max |e_xy| mm",
                "max |e_q| mrad",
                "max |e_f| N (t>0.1s)",
                "median us",
                "p99 us",
                "iters",
                "us/iterate",
            ],
            rows,
        )
    )
    fit = sc["fit"]
    if fit:
        log(
            f"log-log fit: step ~ {fit['prefactor_us']:.0f} us * n^{fit['exponent']:.2f}"
        )
    if "controller_step_us_median" in out:
        n3 = next((r for r in sc["rows"] if r["n_joints"] == 3 and "controller_step_us_median" in r), None)
        if n3:
            log(
                f"n = 3 through evaluate() (StackedTask) {n3['controller_step_us_median']:.0f} us "
                f"vs the affine fast path (paper 3R) {out['controller_step_us_median']:.0f} us"
            )


def section_lockstep(s: Settings, out: dict[str, Any], state: dict[str, Any]) -> None:
    workdir = _workdir(state, "flexjoint_lockstep_")
    d = s.domain_base
    log(f"\n== ROS lockstep (real nodes, {s.lockstep_s:g} s simulated) and ping-pong ceiling ==")
    pp_before = bench_ros.pingpong(domain_id=d, duration_s=s.pingpong_s, workdir=workdir)
    lock = bench_ros.lockstep_nodes(domain_id=d + 1, duration_s=s.lockstep_s, workdir=workdir)
    pp_after = bench_ros.pingpong(domain_id=d + 2, duration_s=s.pingpong_s, workdir=workdir)
    pp_events = bench_ros.pingpong(
        domain_id=d + 3, duration_s=s.pingpong_s, workdir=workdir, executor="events"
    )
    rates = [p["roundtrips_per_s"] for p in (pp_before, pp_after) if p.get("ok")]
    ceiling = float(np.mean(rates)) if rates else math.nan
    rate = lock.get("steps_per_s", math.nan) if lock.get("ok") else math.nan
    out["lockstep_steps_per_s"] = rate
    out["pingpong_roundtrips_per_s"] = ceiling
    out["lockstep_to_pingpong_ratio"] = rate / ceiling if ceiling else math.nan
    out["lockstep"] = lock
    out["pingpong"] = {"before": pp_before, "after": pp_after, "events_executor": pp_events}
    rows = [
        [
            "ping-pong before",
            pp_before.get("roundtrips_per_s"),
            pp_before.get("rtt_us_median"),
            pp_before.get("rtt_us_p99"),
        ],
        [
            "ping-pong after",
            pp_after.get("roundtrips_per_s"),
            pp_after.get("rtt_us_median"),
            pp_after.get("rtt_us_p99"),
        ],
        [
            "ping-pong EventsExecutor",
            pp_events.get("roundtrips_per_s"),
            pp_events.get("rtt_us_median"),
            pp_events.get("rtt_us_p99"),
        ],
        ["lockstep nodes", rate, 1e6 / rate if rate and math.isfinite(rate) else None, None],
    ]
    log(format_table(["loop", "per s", "period/RTT median us", "p99 us"], rows))
    if lock.get("ok"):
        period = 1e6 / rate
        rtt = 1e6 / ceiling if ceiling else math.nan
        plant = out.get("plant_step_us_median", math.nan)
        ctrl = out.get("controller_step_us_median", math.nan)
        rest = period - rtt - plant - ctrl
        pub_us = pp_before.get("publish_us_median", math.nan)
        out["lockstep_budget_us"] = {
            "period": period,
            "pingpong_rtt": rtt,
            "plant_step": plant,
            "controller_step": ctrl,
            "rest": rest,
            "one_publish": pub_us,
        }
        log(
            f"lockstep: {lock['samples']} samples, {lock['misses']} misses, {rate:.0f} steps/s = "
            f"{out['lockstep_to_pingpong_ratio'] * 100:.0f} % of the ping-pong ceiling ({ceiling:.0f}/s)"
        )
        log(
            f"one lockstep period {period:.0f} us = round trip {rtt:.0f} + plant step {plant:.0f} "
            f"+ controller step {ctrl:.0f} (tight loop) + rest {rest:.0f} us. "
            f"One publish of a FlexJointState costs ~{pub_us:.0f} us; on the critical path per sample "
            "the plant publishes 3 more messages (/clock, "
            "/joint_states, the wrench the controller waits for), the controller's step runs cache-cold "
            "between messages, and the trajectory node (HybridReference per state) and the controller's "
            "ControllerState compete for the 2 cores"
        )
    else:
        log(f"lockstep run failed: {lock.get('error')}")


def section_realtime(s: Settings, out: dict[str, Any], state: dict[str, Any]) -> None:
    rec = state.get("rec") or bench_core.ideal_recording("ideal")[0]
    workdir = _workdir(state, "flexjoint_realtime_")
    states = bench_realtime.write_states(rec, workdir / "states.npz")
    log(f"\n== real time at 1 kHz, {s.realtime_s:g} s per configuration (two processes) ==")
    noise = machine_stalls(2.0 if s.quick else 5.0)
    out["machine_stalls"] = noise
    log(
        f"machine noise floor (a busy loop without ROS, {noise['duration_s']:g} s): "
        f"{noise['lost_fraction'] * 100:.1f} % of the time in gaps > 20 us, "
        f"longest {noise['max_gap_us']:.0f} us, "
        f"{noise['gaps_over_1ms_per_s']:.1f} gaps > 1 ms per s"
    )
    results = []
    for i, name in enumerate(bench_realtime.CONFIGS):
        r = bench_realtime.run_config(
            name,
            states=states,
            replay_steps=rec.steps,
            duration_s=s.realtime_s,
            domain_id=s.domain_base + 4 + i,
            workdir=workdir,
        )
        results.append(r)
        log(
            f"  {name}: "
            + (
                "HUNG (killed at the hard timeout)"
                if r.get("hung")
                else f"misses {r.get('deadline_miss_ratio', math.nan) * 100:.2f} %, latency median "
                f"{r.get('latency_us_median', math.nan):.0f} us, "
                f"p99 {r.get('latency_us_p99', math.nan):.0f} us"
            )
        )
    best = bench_realtime.best_config(results)
    out["realtime_configs"] = results
    if best:
        out["realtime_best_config"] = best["config"]
        out["realtime_deadline_miss_ratio"] = best["deadline_miss_ratio"]
        out["realtime_latency_us_median"] = best["latency_us_median"]
        out["realtime_latency_us_p99"] = best["latency_us_p99"]
        out["realtime_latency_us_max"] = best["latency_us_max"]
        out["realtime_period_jitter_us_p99"] = best["period_jitter_us_p99"]
    rows = []
    for r in results:
        e = r.get("echo") or {}
        rows.append(
            [
                r["config"],
                "hung" if r.get("hung") else ("ok" if r.get("ok") else "failed"),
                r.get("publish_rate_hz"),
                100 * r.get("deadline_miss_ratio", math.nan),
                r.get("latency_us_median"),
                r.get("latency_us_p99"),
                r.get("latency_us_max"),
                r.get("period_jitter_us_p99"),
                e.get("controller_step_us_median"),
                e.get("publish_us_median"),
                r.get("cpu_time_s"),
            ]
        )
    log(
        format_table(
            [
                "config",
                "run",
                "rate Hz",
                "miss %",
                "lat med us",
                "lat p99 us",
                "lat max us",
                "jitter p99 us",
                "echo step us",
                "echo publish us",
                "plant cpu s",
            ],
            rows,
        )
    )
    if best:
        log(f"best: {best['config']}")


def machine_stalls(duration_s: float) -> dict[str, float]:
    """A busy loop reading perf_counter: how often and how long this process is not running (no ROS)."""
    perf = time.perf_counter
    gaps = []
    t_end = perf() + duration_s
    last = perf()
    while True:
        now = perf()
        g = now - last
        if g > 20e-6:
            gaps.append(g)
        last = now
        if now > t_end:
            break
    a = np.asarray(gaps) * 1e6
    return {
        "duration_s": duration_s,
        "lost_fraction": float(a.sum() / 1e6 / duration_s) if a.size else 0.0,
        "max_gap_us": float(a.max()) if a.size else 0.0,
        "gaps_over_1ms_per_s": float((a > 1000).sum() / duration_s),
        "gaps_over_100us_per_s": float((a > 100).sum() / duration_s),
    }


def section_recorder(s: Settings, out: dict[str, Any], state: dict[str, Any]) -> None:
    workdir = _workdir(state, "flexjoint_recorder_")
    log(f"\n== recorder over a lockstep run of {s.recorder_s:g} s simulated (real nodes) ==")
    run = bench_ros.lockstep_nodes(
        domain_id=s.domain_base + 11, duration_s=s.recorder_s, workdir=workdir, recorder=True
    )
    out["recorder"] = run
    if not run.get("ok") or "msgs_per_s" not in run:
        log(f"recorder run failed: {run.get('error') or run.get('recorder_error')}")
        return
    out["recorder_msgs_per_s"] = run["msgs_per_s"]
    out["recorder_rss_growth_mb"] = run.get("rss_growth_mb", math.nan)
    out["recorder_rss_growth_after_10pct_mb"] = run.get("rss_growth_after_10pct_mb", math.nan)
    out["lockstep_with_recorder_steps_per_s"] = run["steps_per_s"]
    log(
        f"{run['messages']} messages in {run['wall_s']:.1f} s: {run['msgs_per_s']:.0f} msgs/s sustained; "
        f"state messages lost {run['state_messages_lost']}; "
        f"lockstep {run['steps_per_s']:.0f} steps/s with the recorder"
    )
    log(
        f"recorder VmRSS {run.get('rss_start_mb', math.nan):.1f} MB at the plant's start -> "
        f"{run.get('rss_end_mb', math.nan):.1f} MB at its end "
        f"(growth {run.get('rss_growth_mb', math.nan):+.2f} MB; "
        f"after the first 10 %: {run.get('rss_growth_after_10pct_mb', math.nan):+.2f} MB; "
        f"max {run.get('rss_max_mb', math.nan):.1f} MB)"
    )


# --------------------------------------------------------------------------------------------- findings


def findings(out: dict[str, Any]) -> list[str]:
    """Where the time goes, from this run's numbers (the text of docs/performance.md explains them)."""
    f: list[str] = []
    ctrl = out.get("controller", {}).get("paper_start")
    prims = out.get("primitives_us_median")
    if ctrl and prims:
        it = ctrl["iterations_mean"]
        pin_us = (
            prims["point_kinematics (x, J, J_dot)"]
            + 2 * prims["pin.crba (mass_matrix)"]
            + 2 * prims["pin.nonLinearEffects"]
            + it * prims["jacobians (J, J_dot)"]
            + (it + 1) * prims["eigenpy LU compute + solve (3x3)"]
        )
        step = ctrl["step_us"]["median"]
        one_op = max(prims["one small numpy ufunc (out=)"], 1e-9)
        f.append(
            f"Compiled work (Pinocchio calls and Eigen LU solves, timed alone) is ~{pin_us:.0f} us of the "
            f"{step:.0f} us step ({100 * pin_us / step:.0f} %): the rest is the interpreter and the "
            f"per-call overhead of the equivalent of ~{(step - pin_us) / one_op:.0f} small numpy operations "
            "on 2- and 3-element arrays"
        )
        f.append(
            f"eq (29) takes {ctrl['iterations_mean']:.2f} iterates on average at "
            f"~{ctrl['us_per_iterate']:.0f} us each (slope of the step time over the iteration count; "
            "the profile section splits the rest)"
        )
        warm = out["controller"].get("warm_start")
        if warm:
            f.append(
                f"warm_start cuts the iterates from {ctrl['iterations_mean']:.2f} "
                f"to {warm['iterations_mean']:.2f} "
                f"per step; the median step changes {ctrl['step_us']['median']:.0f} -> "
                f"{warm['step_us']['median']:.0f} us"
            )
        nogc = out["controller"].get("paper_start_gc_disabled")
        if nogc:
            f.append(
                f"p99 with the garbage collector off: {nogc['step_us']['p99']:.0f} us (on: "
                f"{ctrl['step_us']['p99']:.0f} us): the tail is machine noise more than collection"
            )
    if out.get("scaling_exponent") is not None and math.isfinite(out.get("scaling_exponent", math.nan)):
        f.append(
            f"Cost grows as n^{out['scaling_exponent']:.2f} from 3 to 12 joints: the per-call overhead, not "
            "the O(n) Pinocchio algorithms or the O(n^3) solves, dominates up to 12 joints"
        )
    rt = out.get("realtime_configs")
    if rt:
        steps = [r["echo"]["controller_step_us_median"] for r in rt if r.get("echo")]
        if steps and ctrl:
            f.append(
                f"Inside the echo process the controller step costs {np.median(steps):.0f} us (median over "
                f"the configurations) against {ctrl['step_us']['median']:.0f} us in a tight loop: between "
                "messages the executor's Python code evicts the step's code and data from the caches"
            )
    stalls = out.get("machine_stalls")
    if stalls:
        f.append(
            f"This machine takes the CPU away from a busy process {stalls['gaps_over_1ms_per_s']:.1f} times "
            f"per second for > 1 ms (longest {stalls['max_gap_us'] / 1000:.0f} ms): a 0.1 % miss budget at "
            "1 kHz (1 per s) is below its noise floor"
        )
    return f


# --------------------------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> int:
    s = Settings()
    s.results_dir.mkdir(parents=True, exist_ok=True)
    out: dict[str, Any] = {
        "machine": machine_info(),
        "settings": {
            "quick": s.quick,
            "sections": list(s.sections),
            "realtime_s": s.realtime_s,
            "recorder_s": s.recorder_s,
            "lockstep_s": s.lockstep_s,
            "repeats": s.repeats,
        },
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    m = out["machine"]
    log(
        f"[bench] {m['cpu_model']} x{m['cpu_count']}, load {m['load_average_1_5_15']}, Python {m['python']}, "
        f"numpy {m['numpy']}, Pinocchio {m['pinocchio']}, rclpy {m['rclpy']}"
        + (" (QUICK)" if s.quick else "")
    )
    state: dict[str, Any] = {}
    t0 = time.monotonic()
    funcs = {
        "core": section_core,
        "profile": section_profile,
        "scaling": section_scaling,
        "lockstep": section_lockstep,
        "realtime": section_realtime,
        "recorder": section_recorder,
    }
    errors = {}
    for name in s.sections:
        t = time.monotonic()
        try:
            funcs[name](s, out, state)
        except Exception as exc:  # noqa: BLE001 - one failed section must not lose the others' figures
            errors[name] = f"{type(exc).__name__}: {exc}"
            log(f"[bench] section {name} failed: {errors[name]}")
        out.setdefault("section_wall_s", {})[name] = round(time.monotonic() - t, 1)
    out["errors"] = errors
    out["goals"] = check_goals(GOALS, out)
    out["findings"] = findings(out)
    out["wall_s"] = round(time.monotonic() - t0, 1)
    path = s.results_dir / "bench.json"
    path.write_text(json.dumps(_finite_or_null(out), indent=1, default=_json_default) + "\n")

    log("\n== goals (measured in this run; never asserted) ==")
    log(
        format_table(
            ["goal", "target", "measured", "met"],
            [[g["description"], g["goal"], g["measured"], g["met"]] for g in out["goals"]],
        )
    )
    log("\n== summary ==")
    keys = [
        "controller_step_us_median",
        "controller_step_us_p99",
        "plant_step_us_median",
        "lockstep_steps_per_s",
        "pingpong_roundtrips_per_s",
        "lockstep_to_pingpong_ratio",
        "realtime_best_config",
        "realtime_deadline_miss_ratio",
        "realtime_latency_us_median",
        "realtime_latency_us_p99",
        "realtime_latency_us_max",
        "recorder_msgs_per_s",
        "recorder_rss_growth_mb",
        "scaling_exponent",
    ]
    log(format_table(["key", "value"], [[k, out.get(k)] for k in keys if k in out]))
    if out["findings"]:
        log("\n== where the time goes ==")
        for line in out["findings"]:
            log(f"- {line}")
    keep = os.environ.get("FLEXJOINT_BENCH_KEEP", "") not in ("", "0") or errors
    for d in state.get("workdirs", []):
        if keep:
            log(f"[bench] kept {d}")
        else:
            shutil.rmtree(d, ignore_errors=True)
    log(f"\n[bench] wrote {path} ({out['wall_s']:.0f} s)")
    return 1 if errors else 0


def _finite_or_null(v: Any) -> Any:
    """NaN and infinities as null (strict JSON), recursively."""
    if isinstance(v, float | np.floating):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, dict):
        return {str(k): _finite_or_null(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_finite_or_null(x) for x in v]
    return v


def _json_default(v: Any) -> Any:
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, Path):
        return str(v)
    return str(v)


if __name__ == "__main__":
    sys.exit(main())
