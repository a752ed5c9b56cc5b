"""flexjoint_ros.node_main: the executor choice (FLEXJOINT_EXECUTOR refused when unknown), the stop signals.

A node process stops on SIGINT / SIGTERM with status 0 on either executor (EventsExecutor's own blocking
spin() never does; node_main polls with spin_once), and it does so with rclpy's signal handlers off: with
them, rclpy's signal thread triggered an executor guard condition the main thread had just destroyed
(SIGSEGV in 5 of 140 controller processes, CI included)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import rclpy
from rclpy.node import Node
from rclpy.task import Future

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


RUNS_PER_CASE = 3  # the old race killed ~1 process in 30: repeated runs make a regression likely to show


@pytest.mark.parametrize(
    ("executor", "signum"),
    [("events", signal.SIGINT), ("single", signal.SIGINT), ("single", signal.SIGTERM)],
)
def test_a_node_exits_0_on_a_stop_signal_with_either_executor(executor, signum):
    env = dict(os.environ, FLEXJOINT_EXECUTOR=executor)
    cmd = [str(CONTROLLER), "--ros-args", "--params-file", str(scenario_path("ideal"))]
    for _ in range(RUNS_PER_CASE):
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
            proc.send_signal(signum)
            out, _ = proc.communicate(timeout=HANG_LIMIT_S)
            assert proc.returncode == 0, seen + out
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def _node_that(act: Callable[[], object], name: str = "flexjoint_node_main_test") -> Node:
    """A bare node calling act() once from a timer (i.e. from inside the spin loop)."""
    node = Node(name)

    def once() -> None:
        timer.cancel()
        act()

    timer = node.create_timer(0.01, once)
    return node


# A fresh interpreter, as a node process is: rclpy's signal handlers are process-wide, and other tests of this
# session may have installed them (rclpy.init with its defaults).
_MAIN_IN_A_FRESH_PROCESS = """
import json, os, signal, sys
from rclpy.node import Node
from rclpy.signals import get_current_signal_handlers_options
from flexjoint_ros import node_main

before = {int(s): repr(signal.getsignal(s)) for s in node_main.STOP_SIGNALS}
seen = {}

def build():
    node = Node("flexjoint_node_main_test")
    def once():
        timer.cancel()
        seen["rclpy handlers"] = get_current_signal_handlers_options().name
        seen["sigint handler is StopSignals"] = isinstance(
            getattr(signal.getsignal(signal.SIGINT), "__self__", None), node_main.StopSignals)
        os.kill(os.getpid(), signal.SIGINT)
    timer = node.create_timer(0.01, once)
    return node

node_main.main("test", build, [], exit_status=lambda node: 7)  # a stop signal: status 0, not 7
after = {int(s): repr(signal.getsignal(s)) for s in node_main.STOP_SIGNALS}
print(json.dumps(dict(seen, restored=after == before)))
"""


def test_main_stops_on_its_own_flag_with_rclpy_handlers_off_and_restores_the_handlers():
    proc = subprocess.run(
        [sys.executable, "-c", _MAIN_IN_A_FRESH_PROCESS], capture_output=True, text=True, timeout=HANG_LIMIT_S
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    seen = json.loads(proc.stdout.strip().splitlines()[-1])
    assert seen == {"rclpy handlers": "NO", "sigint handler is StopSignals": True, "restored": True}, seen


def test_main_exits_with_the_nodes_status_when_until_is_done():
    done = Future()
    with pytest.raises(SystemExit) as exit_info:
        node_main.main(
            "test", lambda: _node_that(lambda: done.set_result(True)), [],
            until=lambda node: done, exit_status=lambda node: 3,
        )
    assert exit_info.value.code == 3 and not rclpy.ok()


def _deliver(signum: int) -> None:
    os.kill(os.getpid(), signum)
    for _ in range(1000):  # Python runs the handler on this thread between bytecodes
        pass


def test_stop_signals_note_the_first_signal_and_escalate_on_the_second():
    with node_main.StopSignals() as stopped:
        assert not stopped() and stopped.name == ""
        _deliver(signal.SIGTERM)
        assert stopped() and stopped.name == "SIGTERM"
        with pytest.raises(KeyboardInterrupt):
            _deliver(signal.SIGINT)
    with node_main.StopSignals(escalate=False) as stopped:
        _deliver(signal.SIGINT)
        _deliver(signal.SIGINT)
        assert stopped.received == [signal.SIGINT, signal.SIGINT]
