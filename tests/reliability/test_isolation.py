"""Isolation: every test session and every demo talks DDS on its own ROS_DOMAIN_ID, localhost only. Two demos
run at the same time on one machine (scripts/run_demo.sh with SCENARIOS=ideal and SCENARIOS=model_error, each
on its own FLEXJOINT_DOMAIN_BASE and FLEXJOINT_RESULTS_DIR) do not cross-talk: each bag holds exactly its own
samples and its own controller's torques, bitwise those of simulate() of its own scenario (the two scenarios'
torques differ, so a torque from the other controller would show), and neither plant ignored a command.
"""

from __future__ import annotations

import os
import re
import subprocess

import numpy as np
import pytest

from flexjoint_bag.bag_reader import read_bag
from flexjoint_core.simulation import simulate

DURATION_S = 0.2
SAMPLES = int(round(DURATION_S / 0.001)) + 1
SCENARIOS = ("ideal", "model_error")


def test_session_runs_on_its_own_domain_localhost_only_no_crosstalk_fault():
    """tests/conftest.py: never the default domain 0, never beyond localhost."""
    assert os.environ["ROS_DOMAIN_ID"] != "0" and 0 < int(os.environ["ROS_DOMAIN_ID"]) <= 101
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


@pytest.mark.multiprocess
def test_fault_isolation_two_demos_at_once_no_crosstalk(helpers, tmp_path):
    session = int(os.environ["ROS_DOMAIN_ID"])
    procs = {}
    for scenario in SCENARIOS:
        env = dict(os.environ)
        env.update(SCENARIOS=scenario, FLEXJOINT_DURATION_S=str(DURATION_S), FLEXJOINT_REPORT="0",
                   FLEXJOINT_RESULTS_DIR=str(tmp_path / scenario))
        procs[scenario] = subprocess.Popen(["bash", str(helpers.ROOT / "scripts" / "run_demo.sh")], env=env,
                                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    outputs = {}
    try:
        for scenario, proc in procs.items():
            outputs[scenario] = proc.communicate(timeout=180)[0]
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    torques = {}
    domains = {}
    for scenario, proc in procs.items():
        out = outputs[scenario]
        assert proc.returncode == 0, out
        leased = re.search(rf"scenario {scenario}: ROS_DOMAIN_ID=(\d+)", out)
        assert leased, out
        domains[scenario] = int(leased.group(1))
        done = re.search(r"done: (\d+) samples, (\d+) misses, (\d+) ignored commands", out)
        assert done and done.groups() == (str(SAMPLES), "0", "0"), out
        bag = read_bag(tmp_path / scenario / scenario / "bag")
        states = [m for _, m in bag["/flexjoint/state"]]
        commands = [m for _, m in bag["/flexjoint/torque"]]
        assert [m.step for m in states] == list(range(SAMPLES))
        assert [m.step for m in commands] == list(range(SAMPLES))  # one controller: its own answers only
        assert len(bag["/flexjoint/trajectory"]) == 1 and len(bag["/clock"]) == SAMPLES
        ref = simulate(scenario, {"flexjoint_plant": {"duration_s": DURATION_S}})
        torques[scenario] = np.array([m.torque for m in commands])
        np.testing.assert_array_equal(torques[scenario], ref.torque, err_msg=scenario)
        np.testing.assert_array_equal(np.array([m.theta for m in states]), ref.theta, err_msg=scenario)
        names = {s.name for _, d in bag["/diagnostics"] for s in d.status}
        assert names <= {"flexjoint_controller", "flexjoint_plant"}
    # each demo leased its own domain (run_demo.sh, flock), neither the session's
    assert len({session, *domains.values()}) == 3, (session, domains)
    difference = np.abs(torques["ideal"] - torques["model_error"]).max()
    print(f"\ntwo demos at once on domains {domains}: each bag equals its own simulate(); "
          f"the scenarios' torques differ by up to {difference:.3g} N m")
    assert difference > 1.0
