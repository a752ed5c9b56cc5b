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
    native = out.get("controller_step_native_us_median")
    if ctrl and out.get("controller_implementation") == "compiled" and native is not None:
        step = ctrl["step_us"]["median"]
        f.append(
            f"The compiled step's native call takes ~{native:.0f} us of the {step:.0f} us per step "
            f"({100 * native / step:.0f} %): the rest is the Python wrapper around it (the arguments, the "
            "StepResult, the perf_counter pair of the replay)"
        )
    elif ctrl and prims and out.get("controller_implementation") == "python":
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
            "Python step: compiled work (Pinocchio calls and Eigen LU solves, timed alone) is "
            f"~{pin_us:.0f} us of the {step:.0f} us step ({100 * pin_us / step:.0f} %): the rest is the "
            "interpreter and the "
            f"per-call overhead of the equivalent of ~{(step - pin_us) / one_op:.0f} small numpy operations "
            "on 2- and 3-element arrays"
        )
    if ctrl:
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
            f"The Python reference step grows as n^{out['scaling_exponent']:.2f} from 3 to 12 joints: its "
            "per-call overhead, not the O(n) Pinocchio algorithms or the O(n^3) solves, dominates"
        )
    compiled_p = out.get("scaling_compiled_exponent")
    if compiled_p is not None and math.isfinite(compiled_p):
        f.append(f"The compiled step grows as n^{compiled_p:.2f} from 3 to 12 joints")
    rt = out.get("realtime_configs")
    if rt:
        steps = [r["echo"]["controller_step_us_median"] for r in rt if r.get("echo")]
        if steps and ctrl:
            f.append(
                f"Inside the echo process the controller step costs {np.median(steps):.0f} us (median over "
                f"the configurations) against {ctrl['step_us']['median']:.0f} us in a tight loop: between "
                "messages the executor's Python code evicts the step's code and data from the caches"
            )
    floor = out.get("realtime_noise_floor_miss_ratio")
    miss = out.get("realtime_deadline_miss_ratio")
    if floor is not None and miss is not None:
        f.append(
            f"A bare busy loop on the same 1 kHz grid misses {floor * 100:.2f} % of its deadlines in this "
            "run (mean of a window before and one after the configurations); the best ROS configuration "
            f"misses {miss * 100:.2f} %"
            + (": the difference is the loop's own cost (messages, executors, the step), not the machine's"
               if miss > 2 * floor else ": within twice the machine's own floor")
        )
    return f


# --------------------------------------------------------------------------------------------- main
