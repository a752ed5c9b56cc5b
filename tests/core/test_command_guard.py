"""The plant's torque-input decisions without ROS: pairing (CommandGuard), actuator limit, torque-path
faults."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from flexjoint_core.command_guard import MAX_SENDERS_TRACKED, ActuatorLimit, CommandGuard, Verdict
from flexjoint_core.exceptions import ConfigError
from flexjoint_core.torque_path import LoopLatency, TorquePathFault

CONTROLLER = "/flexjoint_controller"
C1, C2, ROGUE = b"\x01" * 16, b"\x02" * 16, b"\x09" * 16


def _present(value: bool):
    calls = []

    def bound_present() -> bool:
        calls.append(1)
        return value

    bound_present.calls = calls
    return bound_present


def test_first_accepted_command_of_the_controller_node_binds_and_others_are_refused():
    guard = CommandGuard(CONTROLLER, rebind_silence_s=1.0)
    assert guard.check(ROGUE, "/fj_rogue", 0.0, _present(True)) is Verdict.REFUSE_OTHER_NODE
    assert guard.check(ROGUE, None, 0.0, _present(True)) is Verdict.REFUSE_UNKNOWN
    assert guard.bound_id is None  # refusals never bind
    verdict = guard.check(C1, CONTROLLER, 0.0, _present(True))
    assert verdict is Verdict.BIND and guard.bound_id is None  # binding takes effect at accepted()
    guard.accepted(C1, CONTROLLER, verdict, 0.0)
    assert (guard.bound_id, guard.bound_node, guard.rebinds) == (C1, CONTROLLER, 0)
    assert guard.check(C1, CONTROLLER, 0.5, _present(True)) is Verdict.ACCEPT
    # the rogue stays refused after the binding, even once it names itself like the controller's GID would
    assert guard.check(ROGUE, "/fj_rogue", 0.5, _present(True)) is Verdict.REFUSE_OTHER_NODE
    assert guard.refused == 3
    assert guard.senders[ROGUE].count == 3 and guard.senders[ROGUE].node == "/fj_rogue"
    assert "/fj_rogue (0909" in guard.summary() and "x3" in guard.summary()


def test_second_controller_publisher_is_refused_while_the_bound_one_is_alive_and_talking():
    guard = CommandGuard(CONTROLLER, rebind_silence_s=1.0)
    guard.accepted(C1, CONTROLLER, guard.check(C1, CONTROLLER, 0.0, _present(True)), 0.0)
    present = _present(True)
    assert guard.check(C2, CONTROLLER, 0.9, present) is Verdict.REFUSE_NOT_BOUND
    assert present.calls == [1]  # asked only for another publisher of the controller node
    assert guard.bound_id == C1 and guard.refused == 1


def test_rebind_after_the_bound_publisher_falls_silent_or_leaves_the_graph():
    guard = CommandGuard(CONTROLLER, rebind_silence_s=1.0)
    guard.accepted(C1, CONTROLLER, Verdict.BIND, 0.0)
    # silent for the watchdog time: the documented restart
    verdict = guard.check(C2, CONTROLLER, 1.0, _present(True))
    assert verdict is Verdict.REBIND
    guard.accepted(C2, CONTROLLER, verdict, 1.0)
    assert (guard.bound_id, guard.rebinds) == (C2, 1)
    # the old one is now the stranger
    assert guard.check(C1, CONTROLLER, 1.1, _present(True)) is Verdict.REFUSE_NOT_BOUND
    # gone from the graph: re-bind at once, silence or not
    assert guard.check(C1, CONTROLLER, 1.2, _present(False)) is Verdict.REBIND
    # never to another node, whatever the bound one does
    assert guard.check(ROGUE, "/fj_rogue", 99.0, _present(False)) is Verdict.REFUSE_OTHER_NODE


def test_accepting_a_refused_command_is_a_programming_error():
    guard = CommandGuard(CONTROLLER, rebind_silence_s=1.0)
    with pytest.raises(ValueError, match="REFUSE_OTHER_NODE"):
        guard.accepted(ROGUE, "/x", Verdict.REFUSE_OTHER_NODE, 0.0)


def test_refused_senders_tracked_up_to_a_bound():
    guard = CommandGuard(CONTROLLER, rebind_silence_s=1.0)
    for i in range(MAX_SENDERS_TRACKED + 5):
        guard.check(bytes([i]) * 16, f"/rogue{i}", 0.0, _present(True))
    assert len(guard.senders) == MAX_SENDERS_TRACKED and guard.refused_others == 5
    assert guard.refused == MAX_SENDERS_TRACKED + 5 and guard.summary().endswith("others x5")


@pytest.mark.parametrize(("name", "silence"), [("flexjoint_controller", 1.0), ("/a/", 1.0), (CONTROLLER, 0.0),
                                               (CONTROLLER, math.nan)])
def test_bad_guard_settings_refused(name, silence):
    with pytest.raises(ConfigError, match=r"^(pairing\.controller_node|rebind_silence_s): got"):
        CommandGuard(name, rebind_silence_s=silence)


def test_actuator_limit_clips_like_a_drive_and_leaves_good_commands_untouched():
    limit = ActuatorLimit([600.0], 3)
    good = np.array([115.8, -292.9, 71.4])
    assert limit.apply(good) is good and limit.limited == 0  # bitwise unchanged, no copy
    rogue = np.array([900.0, -900.0, 10.0])
    clipped = limit.apply(rogue)
    np.testing.assert_array_equal(clipped, [600.0, -600.0, 10.0])
    assert rogue[0] == 900.0  # the input is not modified
    assert limit.limited == 1 and limit.peak_request_nm == 900.0
    per_joint = ActuatorLimit([100.0, 200.0, math.inf], 3)
    np.testing.assert_array_equal(per_joint.apply(np.array([-150.0, 150.0, 1e9])), [-100.0, 150.0, 1e9])


@pytest.mark.parametrize("values", [[600.0, 600.0], [0.0], [-1.0], [math.nan]])
def test_bad_actuator_limit_refused(values):
    with pytest.raises(ConfigError, match=r"^actuator\.torque_limit_nm: got"):
        ActuatorLimit(values, 3)


def test_torque_path_delay_releases_the_latest_due_answer():
    fault = TorquePathFault(2, 0.0, 0, lockstep=False)
    assert fault.active and not fault.drop()
    fault.delay(10, 10, np.array([1.0]))
    fault.delay(11, 11, np.array([2.0]))
    assert fault.due(11) is None
    step, torque = fault.due(12)
    assert step == 10 and torque[0] == 1.0
    fault.delay(12, 12, np.array([3.0]))
    step, torque = fault.due(20)  # 11 and 12 both due: the latest wins
    assert step == 12 and torque[0] == 3.0 and fault.due(21) is None


def test_torque_path_drop_is_seeded_and_near_its_probability():
    runs = []
    for _ in range(2):
        fault = TorquePathFault(0, 0.1, (7, 1), lockstep=True)
        runs.append([fault.drop() for _ in range(10_000)])
    assert runs[0] == runs[1]  # same seed, same losses
    assert 800 < sum(runs[0]) < 1200 and fault.dropped == sum(runs[1])
    assert not TorquePathFault(0, 0.0, 0, lockstep=True).active


@pytest.mark.parametrize(("delay", "p", "lockstep", "field"), [
    (1, 0.0, True, "fault.torque_delay_samples"), (-1, 0.0, False, "fault.torque_delay_samples"),
    (0, 1.5, False, "fault.drop_torque_probability"),
])
def test_bad_torque_path_settings_refused(delay, p, lockstep, field):
    with pytest.raises(ConfigError, match=rf"^{field}: got"):
        TorquePathFault(delay, p, 0, lockstep=lockstep)


def test_loop_latency_summary():
    latency = LoopLatency(5)
    for k in range(4):
        latency.published(k, 10.0 + k)
        latency.applied(k, 10.0 + k + 0.001 * (k + 1))  # 1, 2, 3, 4 ms
    latency.applied(99, 0.0)  # beyond the run: ignored
    s = latency.summary()
    assert s["answered"] == 4
    assert s["median_ms"] == pytest.approx(2.5) and s["max_ms"] == pytest.approx(4.0)
    assert "median 2.500 ms" in latency.line()
    assert LoopLatency(3).summary()["answered"] == 0


def test_guard_modules_are_ros_free():
    code = ("import sys, flexjoint_core.command_guard, flexjoint_core.torque_path; "
            "sys.exit('rclpy' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
