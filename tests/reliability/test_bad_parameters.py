"""Bad parameters, table-driven: each case starts an installed executable as `ros2 run` would
(`<install>/<pkg>/lib/<pkg>/<exe> --ros-args --params-file config/ideal.yaml -p ...`, or a temporary params
file), which must exit 2 at start with ONE stderr line `<node>: <parameter>: got <value>; accepted: <what>`,
print nothing on stdout, exit within a few seconds, and publish nothing (a probe on the same domain listens
to every flexjoint topic, the latched trajectory included, while the cases run).

The cases run a few at a time in one module fixture (each process takes ~0.7 s of CPU to import and refuse).
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path
from types import SimpleNamespace

import pytest
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor

from flexjoint_core.assembly import DEFAULT_FLEXIBILITY
from flexjoint_core.simulation import scenario_path
from flexjoint_msgs.msg import FlexJointState, HybridReference, TorqueCommand
from flexjoint_msgs.msg import HybridTrajectory as HybridTrajectoryMsg
from flexjoint_ros import topics

ROOT = Path(__file__).resolve().parents[2]
INSTALL = ROOT / "ros2_ws" / "install"
PARALLEL = 4
EXIT_WITHIN_S = 120.0  # a node still running then is killed (the case fails); measured ~0.7 s alone,
#                        10+ s on a 2-core machine at load 17 (the imports)
NODES = {"plant_node": "flexjoint_plant", "controller_node": "flexjoint_controller",
         "trajectory_node": "flexjoint_trajectory"}
PKG = {"plant_node": "flexjoint_plant", "controller_node": "flexjoint_controller",
       "trajectory_node": "flexjoint_controller"}


def _files(tmp: Path) -> dict[str, Path]:
    """Temporary robot, segments and params files of the cases."""
    flex = yaml.safe_load(DEFAULT_FLEXIBILITY.read_text())
    out = {}

    def flexibility(name, edit):
        doc = yaml.safe_load(yaml.safe_dump(flex))
        edit(doc)
        out[name] = tmp / f"{name}.yaml"
        out[name].write_text(yaml.safe_dump(doc))

    flexibility("zero_stiffness", lambda d: d["joints"]["joint1"].update(stiffness_n_m_per_rad=0.0))
    flexibility("negative_rotor_inertia", lambda d: d["joints"]["joint2"].update(rotor_inertia_kg_m2=-4e-5))
    flexibility("missing_joint3", lambda d: d["joints"].pop("joint3"))
    out["malformed_urdf"] = tmp / "malformed.urdf"
    out["malformed_urdf"].write_text("<robot name='x'><link name='a'>")  # unterminated
    segments = {
        "motion": [
            {"name": "y1", "segments": [{"kind": "constant", "start_time_s": 0.0, "duration_s": float("inf"),
                                         "start_value": 0.66, "end_value": 0.66}]},
            {"name": "y2", "segments": [
                {"kind": "constant", "start_time_s": 0.0, "duration_s": 0.05, "start_value": 0.22,
                 "end_value": 0.22},
                {"kind": "cycloidal", "start_time_s": 0.04, "duration_s": 0.5, "start_value": 0.22,
                 "end_value": -0.28},  # starts 10 ms before segments[0] ends
            ]},
        ],
        "force": [{"name": "lambda", "segments": [{"kind": "constant", "start_time_s": 0.0,
                                                   "duration_s": float("inf"), "start_value": 0.0,
                                                   "end_value": 0.0}]}],
    }
    out["overlapping_segments"] = tmp / "overlapping_segments.yaml"
    out["overlapping_segments"].write_text(yaml.safe_dump(segments))
    params = yaml.safe_load(scenario_path("ideal").read_text())
    params["flexjoint_controller"]["ros__parameters"]["max_iterations"] = 0
    out["params_max_iterations_0"] = tmp / "ideal_max_iterations_0.yaml"
    out["params_max_iterations_0"].write_text(yaml.safe_dump(params))
    return out


# id: (executable, -p assignment or a params file key, the parameter the line names, a fragment of `accepted`)
CASES = {
    # plant
    "plant_h_zero": ("plant_node", "h_s:=0.0", "h_s", "> 0"),
    "plant_h_absurd": ("plant_node", "h_s:=1.0", "h_s", "<= 0.1"),
    "plant_duration_negative": ("plant_node", "duration_s:=-1.0", "duration_s", "> 0"),
    "plant_timeout_zero": ("plant_node", "flexjoint_plant:timeout_s:=0.0", "timeout_s", "> 0"),
    "plant_watchdog_negative": ("plant_node", "flexjoint_plant:watchdog_timeout_s:=-1.0",
                                "watchdog_timeout_s", "> 0"),
    "plant_drop_probability_above_1": ("plant_node", "flexjoint_plant:fault.drop_state_probability:=1.5",
                                       "fault.drop_state_probability", "<= 1"),
    "plant_mode_unknown": ("plant_node", "flexjoint_plant:mode:=fast", "mode", "lockstep | realtime"),
    "plant_zero_stiffness": ("plant_node", "robot.flexibility_path:={zero_stiffness}",
                             "robot.flexibility_path[joints.joint1.stiffness_n_m_per_rad]", "> 0"),
    "plant_flexibility_missing_joint": ("plant_node", "robot.flexibility_path:={missing_joint3}",
                                        "robot.flexibility_path[joints.joint3]", "for every URDF joint"),
    "plant_urdf_missing": ("plant_node", "robot.urdf_path:=/nonexistent/robot.urdf", "robot.urdf_path",
                           "an existing file (looked for /nonexistent/robot.urdf)"),  # robot_files.resolve
    "plant_pose_length_mismatch": ("plant_node", "initial_pose_deg:=[-30.0,120.0]", "initial_pose_deg",
                                   "3 finite angles"),
    "plant_pose_off_surface": ("plant_node", "constraint.offset_m:=0.5", "initial_pose_deg",
                               "on the constraint surface"),
    "plant_pose_singular": ("plant_node", "initial_pose_deg:=[0.0,0.0,0.0]", "initial_pose_deg",
                            "a regular pose"),
    # controller
    "controller_negative_rotor_inertia": ("controller_node",
                                          "robot.flexibility_path:={negative_rotor_inertia}",
                                          "robot.flexibility_path[joints.joint2.rotor_inertia_kg_m2]", "> 0"),
    "controller_urdf_malformed": ("controller_node", "robot.urdf_path:={malformed_urdf}", "robot.urdf_path",
                                  "a well-formed URDF"),
    "controller_nan_gain": ("controller_node", "flexjoint_controller:gains.alpha_rad_s:=[.nan]",
                            "gains.alpha_rad_s[0]", "> 0"),
    "controller_negative_gain": ("controller_node", "flexjoint_controller:gains.beta_rad_s:=[-600.0]",
                                 "gains.beta_rad_s[0]", "> 0"),
    "controller_gains_length_mismatch": ("controller_node",
                                         "flexjoint_controller:gains.alpha_rad_s:=[50.0,60.0,70.0]",
                                         "gains.alpha_rad_s", "1 or 2 values"),
    "controller_torque_limit_length_mismatch": ("controller_node",
                                                "flexjoint_controller:torque_limit_nm:=[10.0,20.0]",
                                                "torque_limit_nm", "1 or 3 values"),
    "controller_unknown_force_source": ("controller_node", "flexjoint_controller:force_source:=magic",
                                        "force_source", "measured | rotor_encoder | consistent"),
    "controller_watchdog_zero": ("controller_node", "flexjoint_controller:watchdog_timeout_s:=0.0",
                                 "watchdog_timeout_s", "> 0"),
    "controller_pose_singular": ("controller_node", "initial_pose_deg:=[0.0,0.0,0.0]", "initial_pose_deg",
                                 "a regular pose"),
    "controller_params_file_max_iterations_0": ("controller_node", "file:params_max_iterations_0",
                                                "max_iterations", ">= 1"),
    # trajectory
    "trajectory_zero_period": ("trajectory_node", "flexjoint_trajectory:trajectory.t_s:=0.0",
                               "trajectory.t_s", "> 0"),
    "trajectory_h_absurd": ("trajectory_node", "h_s:=0.5", "h_s", "<= 0.1"),
    "trajectory_nan_force": ("trajectory_node", "flexjoint_trajectory:trajectory.force_n:=.nan",
                             "trajectory.force_n", "float"),
    "trajectory_start_travel_mismatch": ("trajectory_node",
                                         "flexjoint_trajectory:trajectory.y_start_m:=[0.66,0.22,0.1]",
                                         "trajectory.travel_m", "one value per y_start"),
    "trajectory_overlapping_segments": ("trajectory_node",
                                        "flexjoint_trajectory:trajectory.segments_path:={overlapping_segments}",
                                        "trajectory.segments_path[motion[1].segments[1].start_time_s]",
                                        "overlap of 0.01 s"),
    "trajectory_segments_missing": ("trajectory_node",
                                    "flexjoint_trajectory:trajectory.segments_path:=/nonexistent/seg.yaml",
                                    "trajectory.segments_path", "an existing YAML file"),
}


def _command(exe: str, assignment: str, files: dict[str, Path]) -> list[str]:
    cmd = [str(INSTALL / PKG[exe] / "lib" / PKG[exe] / exe), "--ros-args"]
    if assignment.startswith("file:"):
        return cmd + ["--params-file", str(files[assignment[5:]])]
    return cmd + ["--params-file", str(scenario_path("ideal")), "-p", assignment.format(**files)]


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Run every case (PARALLEL at a time) while a probe listens; {id: (returncode, stdout, stderr, s)}."""
    files = _files(tmp_path_factory.mktemp("bad_params"))
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    probe = rclpy.create_node("fj_rel_bad_params_probe", context=context)
    executor.add_node(probe)
    heard: list[str] = []
    listened = (
        (FlexJointState, topics.STATE, topics.LOOP_QOS),
        (TorqueCommand, topics.TORQUE, topics.LOOP_QOS),
        (HybridReference, topics.REFERENCE, topics.LOOP_QOS),
        (HybridTrajectoryMsg, topics.TRAJECTORY, topics.TRAJECTORY_QOS),
        (DiagnosticArray, topics.DIAGNOSTICS, topics.DIAGNOSTICS_QOS),
    )
    for msg_type, topic, qos in listened:
        probe.create_subscription(msg_type, topic, lambda _m, t=topic: heard.append(t), qos)
    control = _positive_control(probe, executor, heard, files)
    heard.clear()
    seen_publishers: set[tuple[str, str]] = set()  # (node, topic) of any publisher in the graph meanwhile

    def watch_graph() -> None:
        for _, topic, _ in listened:
            for info in probe.get_publishers_info_by_topic(topic):
                if info.node_name != probe.get_name():
                    seen_publishers.add((info.node_name, topic))

    pending = list(CASES)
    running: dict[str, tuple[subprocess.Popen, float]] = {}
    out: dict[str, tuple[int, str, str, float]] = {}
    env = dict(os.environ)
    try:
        while pending or running:
            while pending and len(running) < PARALLEL:
                case = pending.pop(0)
                exe, assignment, _, _ = CASES[case]
                proc = subprocess.Popen(_command(exe, assignment, files), stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True, env=env)
                running[case] = (proc, time.monotonic())
            executor.spin_once(timeout_sec=0.02)
            watch_graph()
            for case, (proc, t0) in list(running.items()):
                if proc.poll() is None and time.monotonic() - t0 < EXIT_WITHIN_S:
                    continue
                if proc.poll() is None:
                    proc.kill()  # still running: half-configured, the case fails
                stdout, stderr = proc.communicate()
                out[case] = (proc.returncode, stdout, stderr, time.monotonic() - t0)
                del running[case]
        deadline = time.monotonic() + 0.3  # anything still in flight
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
            watch_graph()
    finally:
        for proc, _ in running.values():
            proc.kill()
            proc.wait()
        executor.shutdown()
        probe.destroy_node()
        rclpy.try_shutdown(context=context)
    return SimpleNamespace(out=out, heard=heard, seen_publishers=seen_publishers, control=control)


def _positive_control(probe, executor, heard, files, timeout_s: float = 60.0) -> float:
    """A valid trajectory node started the way the cases are: the probe must see its publishers in the graph
    and hear its latched trajectory (so the probe's silence during the cases means something); it is then
    stopped and its publishers awaited gone. Returns the seconds from its start to the first message."""
    proc = subprocess.Popen(_command("trajectory_node", "h_s:=0.001", files), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()

    def spin_until(predicate) -> bool:
        deadline = time.monotonic() + timeout_s
        while not predicate() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        return predicate()

    try:
        matched = spin_until(lambda: probe.count_publishers(topics.TRAJECTORY) > 0
                             and topics.TRAJECTORY in heard)
        assert matched, f"positive control: awaited a valid trajectory node's trajectory for {timeout_s} s"
        first_message_s = time.monotonic() - t0
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
    assert spin_until(lambda: probe.count_publishers(topics.TRAJECTORY) == 0), (
        "positive control: awaited the stopped trajectory node's publisher gone from the graph")
    return first_message_s


@pytest.mark.parametrize("case", list(CASES))
def test_bad_parameter_exits_at_start_with_one_line(results, case):
    out, heard = results.out, results.heard
    returncode, stdout, stderr, elapsed = out[case]
    exe, assignment, name, accepted = CASES[case]
    lines = stderr.strip().splitlines()
    assert returncode == 2, (case, returncode, stderr)
    assert len(lines) == 1, (case, stderr)
    line = lines[0]
    assert line.startswith(f"{NODES[exe]}: {name}: got "), line
    accepted_part = line.split("; accepted: ", 1)[1]
    assert accepted in accepted_part, line
    assert "Traceback" not in stderr and stdout == ""
    assert elapsed < EXIT_WITHIN_S, (case, elapsed)  # it exited by itself, before the kill
    # a valid node started this way was heard after results.control s; refused ones created no publisher
    # (none in the graph) and sent nothing
    assert heard == [], f"a refused node published: {heard}"
    assert results.seen_publishers == set(), f"a refused node created publishers: {results.seen_publishers}"
    print(f"\n{case} ({elapsed:.2f} s): {line} (a valid node heard after {results.control:.2f} s)")
