"""flexjoint_ros.node_main's executor choice: FLEXJOINT_EXECUTOR refused when unknown, and a node on
EventsExecutor stops on SIGINT (its own blocking spin() never does; node_main polls with spin_once)."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from flexjoint_core.exceptions import ConfigError
from flexjoint_core.simulation import scenario_path
from flexjoint_ros import node_main

INSTALL = Path(__file__).resolve().parents[2] / "ros2_ws" / "install"
CONTROLLER = INSTALL / "flexjoint_controller" / "lib" / "flexjoint_controller" / "controller_node"
HANG_LIMIT_S = 20.0  # a hung process never exits: this only bounds the wait, it times nothing


def test_executor_kind_defaults_overrides_and_refuses(monkeypatch):
    monkeypatch.delenv(node_main.EXECUTOR_ENV, raising=False)
    assert node_main.executor_kind() == "single" and node_main.executor_kind("events") == "events"
    monkeypatch.setenv(node_main.EXECUTOR_ENV, "single")
    assert node_main.executor_kind("events") == "single"
    monkeypatch.setenv(node_main.EXECUTOR_ENV, "multi")
    with pytest.raises(ConfigError, match=r"^FLEXJOINT_EXECUTOR: got 'multi'.*single \| events"):
        node_main.executor_kind("events")


def test_an_unknown_executor_exits_2_with_one_line():
    env = dict(os.environ, FLEXJOINT_EXECUTOR="multi")
    cmd = [str(CONTROLLER), "--ros-args", "--params-file", str(scenario_path("ideal"))]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=HANG_LIMIT_S)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "flexjoint_controller: FLEXJOINT_EXECUTOR: got 'multi'; accepted: single | events"
    ]


@pytest.mark.parametrize("executor", ["events", "single"])
def test_a_node_exits_0_on_sigint_with_either_executor(executor):
    env = dict(os.environ, FLEXJOINT_EXECUTOR=executor)
    cmd = [str(CONTROLLER), "--ros-args", "--params-file", str(scenario_path("ideal"))]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + HANG_LIMIT_S
        seen = ""
        while "active: answering states" not in seen and time.monotonic() < deadline:  # spinning by now
            line = proc.stdout.readline()
            if not line:
                break
            seen += line
        assert "active: answering states" in seen, seen
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=HANG_LIMIT_S)
        assert proc.returncode == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
