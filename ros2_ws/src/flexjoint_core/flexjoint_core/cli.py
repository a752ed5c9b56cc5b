"""`flexjoint-sim`: run a named scenario in process (no ROS) and save its time histories.

flexjoint-sim ideal --out results/sim/ideal.npz
flexjoint-sim config/model_error.yaml --set flexjoint_controller.gains.integral=true
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import yaml

from .exceptions import ConfigError, ConvergenceError
from .simulation import scenario_names, simulate


def _overrides(items: list[str]) -> dict:
    out: dict = {}
    for item in items:
        key, sep, value = item.partition("=")
        node, dot, name = key.partition(".")
        if not sep or not dot:
            raise SystemExit(f"--set {item!r}: expected NODE.PARAM=VALUE, e.g. flexjoint_plant.h_s=0.002")
        out.setdefault(node, {})[name] = yaml.safe_load(value)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="flexjoint-sim", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", help=f"one of {', '.join(scenario_names())}, or a parameter file")
    ap.add_argument("--out", help="output .npz (default results/sim/<scenario>.npz)")
    ap.add_argument(
        "--set", action="append", default=[], metavar="NODE.PARAM=VALUE", help="override a parameter"
    )
    args = ap.parse_args(argv)
    try:
        res = simulate(args.scenario, _overrides(args.set))
    except (ConfigError, ConvergenceError, ValueError) as exc:
        print(f"flexjoint-sim: {exc}", file=sys.stderr)
        return 2
    out = args.out or f"results/sim/{res.meta['scenario'].split('/')[-1].removesuffix('.yaml')}.npz"
    res.save_npz(out)
    e = np.linalg.norm(res.y_desired - res.y, axis=1)
    ef = np.abs(res.lambda_desired - res.contact_force).max(axis=1)
    late = res.t >= 0.15
    drift = res.constraint_violation_m if res.constraint_violation_m is not None else np.zeros(1)
    print(
        f"{res.meta['scenario']}: {len(res.t)} samples, h = {res.meta['h_s'] * 1e3:g} ms, "
        f"wall {res.meta['wall_time_s']:.2f} s\n"
        f"  position error max (t >= 0.15 s) {e[late].max() * 1e3:.3f} mm, final {e[-1] * 1e3:.3f} mm\n"
        f"  force error max (t >= 0.15 s) {ef[late].max():.3f} N, final {ef[-1]:.3f} N\n"
        f"  |T| max {np.abs(res.torque).max():.1f} N m, iterations {res.meta['iteration_histogram']}\n"
        f"  constraint drift max {np.max(drift):.2e} m\n"
        f"  saved {out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
