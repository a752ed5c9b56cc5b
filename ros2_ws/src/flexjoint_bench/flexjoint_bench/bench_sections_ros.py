"""The ROS sections of `make bench`: the lockstep loop against the ping-pong ceiling, 1 kHz real time and the
recorder's memory and rate."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from flexjoint_bench import bench_core, bench_realtime, bench_ros
from flexjoint_bench.bench_settings import Settings, _workdir, log
from flexjoint_bench.bench_stats import format_table

__all__ = ["machine_stalls", "section_lockstep", "section_realtime", "section_recorder"]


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
