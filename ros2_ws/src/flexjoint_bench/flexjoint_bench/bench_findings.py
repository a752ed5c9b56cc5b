"""`make bench`'s closing list: where the time goes, from the figures of the run."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["findings"]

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
