"""Settings of `make bench` (environment variables), its goals and the helpers every section uses."""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import Any

from flexjoint_bench import bench_ros
from flexjoint_bench.bench_stats import Goal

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


def _workdir(state: dict[str, Any], prefix: str) -> Path:
    """A temp folder for a section's logs and files; removed at the end unless FLEXJOINT_BENCH_KEEP=1."""
    path = bench_ros.temp_workdir(prefix)
    state.setdefault("workdirs", []).append(path)
    return path
