"""Statistics and bookkeeping for `flexjoint_bench.bench`: summaries of timing samples, log-log fits, the
machine description, goal checks and the printed tables. No ROS, no timing of its own."""

from __future__ import annotations

import math
import os
import platform
import re
import subprocess
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np

US_PER_S = 1e6


def summarize_us(samples_s: Iterable[float]) -> dict[str, float]:
    """Median, p90, p99, mean, min and max [us] of durations given in seconds (NaN for no samples)."""
    a = np.asarray(list(samples_s), dtype=float) * US_PER_S
    if a.size == 0:
        return {k: math.nan for k in ("median", "p90", "p99", "mean", "min", "max")} | {"count": 0}
    return {
        "median": float(np.median(a)),
        "p90": float(np.percentile(a, 90)),
        "p99": float(np.percentile(a, 99)),
        "mean": float(a.mean()),
        "min": float(a.min()),
        "max": float(a.max()),
        "count": int(a.size),
    }


def loglog_fit(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """Least-squares fit of log y = log c + p log x; returns (p, c). Needs two distinct x > 0 and y > 0."""
    lx, ly = np.log(np.asarray(x, dtype=float)), np.log(np.asarray(y, dtype=float))
    if lx.size < 2 or np.ptp(lx) == 0.0 or not np.all(np.isfinite(lx)) or not np.all(np.isfinite(ly)):
        raise ValueError("loglog_fit: need at least two distinct positive x and positive y")
    p, logc = np.polyfit(lx, ly, 1)
    return float(p), float(math.exp(logc))


def histogram(values: Iterable[int]) -> dict[str, int]:
    """Counts of integer values, as a JSON-friendly {"value": count} sorted by value."""
    counts: dict[int, int] = {}
    for v in values:
        counts[int(v)] = counts.get(int(v), 0) + 1
    return {str(k): counts[k] for k in sorted(counts)}


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def cpu_model() -> str:
    """CPU model name from /proc/cpuinfo (platform.processor() as a fallback)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor() or "unknown"
    match = re.search(r"^model name\s*:\s*(.+)$", text, re.M)
    return match.group(1).strip() if match else (platform.processor() or "unknown")


def machine_info() -> dict[str, object]:
    """CPU, core count, load, Python, numpy, Pinocchio, rclpy and RMW of this run."""
    import numpy

    try:
        import pinocchio

        pin_version = pinocchio.__version__
    except ImportError:  # pragma: no cover - the project needs Pinocchio
        pin_version = None
    try:
        load = os.getloadavg()
    except OSError:  # pragma: no cover
        load = (math.nan,) * 3
    kernel = platform.release()
    try:
        governor = Path("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor").read_text().strip()
    except OSError:
        governor = None
    return {
        "cpu_model": cpu_model(),
        "cpu_count": os.cpu_count(),
        "load_average_1_5_15": [round(v, 2) for v in load],
        "kernel": kernel,
        "cpufreq_governor": governor,
        "python": sys.version.split()[0],
        "numpy": numpy.__version__,
        "pinocchio": pin_version,
        "eigenpy": _version("eigenpy"),
        "rclpy": _version("ros-jazzy-rclpy") or os.environ.get("ROS_DISTRO"),
        "rmw_implementation": os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"),
        "git_commit": _git_commit(),
    }


def _git_commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=Path(__file__).resolve().parent,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


# ------------------------------------------------------------------------------------------------ goals


@dataclass(frozen=True)
class Goal:
    """A target for one measured key: `value <= limit` (or `>=` with at_least)."""

    key: str
    limit: float
    description: str
    at_least: bool = False
    was: str = ""  # the figure before the work the goal is for (e.g. issue 16's "now" column)

    def met(self, value: float | None) -> bool | None:
        """True / False, or None when the value was not measured (None or NaN)."""
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return None
        return bool(value >= self.limit) if self.at_least else bool(value <= self.limit)


def check_goals(goals: Sequence[Goal], values: dict[str, float | None]) -> list[dict[str, object]]:
    """One row per goal: key, description, goal (as text), measured value and met (True/False/None)."""
    rows = []
    for g in goals:
        v = values.get(g.key)
        rows.append(
            {
                "key": g.key,
                "description": g.description,
                "goal": f"{'>=' if g.at_least else '<='} {g.limit:g}",
                "measured": v,
                "met": g.met(v),
                "was": g.was,
            }
        )
    return rows


def format_table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """Plain-text table with right-aligned numbers and left-aligned text."""

    def cell(v: object) -> str:
        if v is None:
            return "-"
        if isinstance(v, bool):
            return "yes" if v else "no"
        if isinstance(v, float):
            if math.isnan(v):
                return "-"
            if v != 0.0 and (abs(v) >= 1e5 or abs(v) < 1e-3):
                return f"{v:.3g}"
            return f"{v:.4g}" if abs(v) < 100 else f"{v:.0f}"
        return str(v)

    text = [[cell(v) for v in r] for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in text]) for i, h in enumerate(headers)]
    numeric = [all(_is_number(r[i]) for r in rows) for i in range(len(headers))]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(
            c.rjust(w) if num else c.ljust(w) for c, w, num in zip(cells, widths, numeric, strict=True)
        )

    out = [line(headers), line(["-" * w for w in widths])]
    out += [line(r) for r in text]
    return "\n".join(s.rstrip() for s in out)


def _is_number(v: object) -> bool:
    return v is None or (isinstance(v, int | float) and not isinstance(v, bool))
