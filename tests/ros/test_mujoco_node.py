"""The plant node on MuJoCo (`engine: mujoco`, config/mujoco_ideal.yaml): the plant, controller and trajectory
nodes in one process (one executor, real DDS, lockstep) against the in-process reference
simulate('mujoco_ideal'), bit for bit; refused MuJoCo parameters (as subprocesses).

Agreement: MuJoCo is deterministic for the same model and inputs (single-threaded, the same MJCF text, the
same initial state, the same held torques): the node and simulate() build the plant with the same
plant_engine.build_sampled_plant and the messages carry float64 exactly, so the runs are bitwise equal.
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from flexjoint_controller.controller_node import ControllerNode
from flexjoint_controller.trajectory_node import TrajectoryNode
from flexjoint_core.simulation import scenario_path, simulate
from flexjoint_msgs.msg import ControllerState, FlexJointState, TorqueCommand
from flexjoint_plant.plant_node import PlantNode
from flexjoint_ros import conversions, topics

SCENARIO = "mujoco_ideal"
DURATION_S = 0.2  # the force rise (0-0.05 s) and the start of the motion along the plane
WAIT_S = 20.0
ROOT = Path(__file__).resolve().parents[2]
INSTALL = ROOT / "ros2_ws" / "install"


def _spin_until(executor, predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    return predicate()


@pytest.fixture(scope="module")
def mujoco_run():
    context = rclpy.Context()
    rclpy.init(context=context)
    nodes = []
    executor = SingleThreadedExecutor(context=context)
    try:
        params_file = ["--ros-args", "--params-file", str(scenario_path(SCENARIO))]
        duration = [Parameter("duration_s", value=DURATION_S)]
        got: dict[str, dict[int, object]] = {name: {} for name in ("state", "torque", "cs", "wrench")}
        collector = rclpy.create_node("fj_test_collector", context=context)
        for msg_type, topic, key in (
            (FlexJointState, topics.STATE, "state"),
            (TorqueCommand, topics.TORQUE, "torque"),
            (ControllerState, topics.CONTROLLER_STATE, "cs"),
        ):
            collector.create_subscription(
                msg_type, topic, lambda m, key=key: got[key].__setitem__(m.step, m), topics.LOOP_QOS
            )
        collector.create_subscription(
            WrenchStamped,
            topics.CONTACT_WRENCH,
            lambda m: got["wrench"].__setitem__(conversions.stamp_ns(m.header.stamp), m),
            topics.LOOP_QOS,
        )
        nodes.append(collector)
        trajectory = TrajectoryNode(cli_args=params_file, parameter_overrides=duration, context=context)
        controller = ControllerNode(cli_args=params_file, context=context)
        nodes += [trajectory, controller]
        for node in nodes:
            executor.add_node(node)
        assert _spin_until(executor, lambda: controller.controller is not None, WAIT_S), "no trajectory"
        plant = PlantNode(
            cli_args=params_file,
            parameter_overrides=duration + [Parameter("wait_for_subscribers", value=1)],
            context=context,
        )
        nodes.append(plant)
        executor.add_node(plant)
        executor.spin_until_future_complete(plant.finished, timeout_sec=30.0)
        assert plant.finished.done(), f"plant did not finish: sample {plant.k}, misses {plant.misses}"
        steps = plant.steps
        _spin_until(executor, lambda: all(len(got[k]) >= steps for k in ("state", "torque", "cs")), WAIT_S)
        yield {"got": got, "plant": plant, "controller": controller, "steps": steps}
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_the_node_runs_the_mujoco_plant_to_the_end(mujoco_run):
    plant, steps = mujoco_run["plant"], mujoco_run["steps"]
    assert type(plant._plant).__name__ == "MujocoPlant"
    assert steps == int(round(DURATION_S / 0.001)) + 1
    assert not plant.failure and plant.misses == 0 and plant.ignored == 0
    for key in ("state", "torque", "cs"):
        assert sorted(mujoco_run["got"][key]) == list(range(steps)), key
    sup = mujoco_run["controller"].supervisor
    assert sup.holding == 0 and sup.errors == 0 and sup.rejected == 0


def test_the_node_on_mujoco_equals_simulate_bit_for_bit(mujoco_run):
    got, steps = mujoco_run["got"], mujoco_run["steps"]
    ref = simulate(SCENARIO, {"flexjoint_plant": {"duration_s": DURATION_S}})
    assert ref.meta["engine"] == "mujoco" and len(ref.t) == steps
    states = [got["state"][k] for k in range(steps)]
    ros = {
        "theta": np.array([s.theta for s in states]),
        "theta_dot": np.array([s.theta_dot for s in states]),
        "psi": np.array([s.psi for s in states]),
        "psi_dot": np.array([s.psi_dot for s in states]),
        "contact_force": np.array([s.contact_force for s in states]),
        "torque": np.array([got["torque"][k].torque for k in range(steps)]),
        "lambda_used": np.array([got["cs"][k].lambda_used for k in range(steps)]),
    }
    for name, values in ros.items():
        np.testing.assert_array_equal(values, getattr(ref, name), err_msg=name)
    # the state carries the torque held over the previous period: T_k answered sample k - 1
    held = np.array([s.torque for s in states[1:]])
    np.testing.assert_array_equal(held, ref.torque[:-1])
    # MuJoCo's contact force, pressing (> 0) once the desired force is up, on the wrench along n = e_x
    assert np.all(ref.contact_force[ref.lambda_desired[:, 0] > 0.0, 0] > 0.0)
    n = np.array([1.0, 0.0, 0.0])
    for k, state in enumerate(states):
        wrench = got["wrench"][conversions.stamp_ns(state.header.stamp)]
        assert conversions.normal_force(wrench, n)[0] == ref.contact_force[k, 0]


def test_realtime_mode_runs_the_mujoco_plant_on_the_wall_clock():
    """mode = realtime, h = 4 ms (gains scaled with h as in test_nodes_lockstep's realtime test; MuJoCo's
    0.25 ms timestep divides it): every tick is a sample, answered in time or counted as a miss."""
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    params_file = ["--ros-args", "--params-file", str(scenario_path(SCENARIO))]
    h = [Parameter("h_s", value=0.004), Parameter("duration_s", value=0.1)]
    nodes = []
    states: dict[int, FlexJointState] = {}
    try:
        collector = rclpy.create_node("fj_test_collector", context=context)
        collector.create_subscription(
            FlexJointState, topics.STATE, lambda m: states.__setitem__(m.step, m), topics.LOOP_QOS
        )
        trajectory = TrajectoryNode(cli_args=params_file, parameter_overrides=h, context=context)
        gains = [Parameter("gains.alpha_rad_s", value=[12.5]), Parameter("gains.beta_rad_s", value=[150.0])]
        controller = ControllerNode(cli_args=params_file, parameter_overrides=h[:1] + gains, context=context)
        nodes += [collector, trajectory, controller]
        for node in nodes:
            executor.add_node(node)
        assert _spin_until(executor, lambda: controller.controller is not None, WAIT_S)
        plant = PlantNode(
            cli_args=params_file,
            parameter_overrides=h
            + [Parameter("mode", value="realtime"), Parameter("wait_for_subscribers", value=1)],
            context=context,
        )
        nodes.append(plant)
        executor.add_node(plant)
        assert type(plant._plant).__name__ == "MujocoPlant" and plant._plant.substeps == 16
        executor.spin_until_future_complete(plant.finished, timeout_sec=30.0)
        assert plant.finished.done(), f"awaited the end of the realtime run (sample {plant.k})"
        assert not plant.failure
        assert (plant.steps, plant.k) == (26, 25)
        missed = list(plant.missed_steps)
        assert len(missed) == plant.misses and missed == sorted(set(missed))
        assert _spin_until(executor, lambda: len(states) == plant.steps, WAIT_S)
        assert sorted(states) == list(range(plant.steps))
        # finite states to the end: the MuJoCo run did not diverge
        assert all(np.isfinite(states[k].theta).all() for k in states)
        print(f"\nrealtime on MuJoCo, h 4 ms: {plant.misses} misses {missed}")
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


# (-p assignment, parameter named in the error)
BAD_PARAMETERS = [
    ("flexjoint_plant:engine:=bullet", "engine"),
    ("flexjoint_plant:mujoco.solref:=[0.0001,1.0]", "mujoco.solref"),  # below 2 timesteps
    ("flexjoint_plant:mujoco.condim:=2", "mujoco.condim"),
    ("flexjoint_plant:mujoco.friction:=[0.3,0.0,0.0]", "mujoco.friction"),  # with condim 1
    ("flexjoint_plant:mujoco.integrator:=Verlet", "mujoco.integrator"),
]


def test_a_refused_mujoco_parameter_exits_2_with_one_line_naming_it():
    """The installed plant executable, started like `ros2 run`, on the MuJoCo scenario (all at once)."""
    exe = INSTALL / "flexjoint_plant" / "lib" / "flexjoint_plant" / "plant_node"
    procs = []
    for assignment, name in BAD_PARAMETERS:
        cmd = [str(exe), "--ros-args", "--params-file", str(scenario_path(SCENARIO)), "-p", assignment]
        procs.append((assignment, name, subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))))
    try:
        for assignment, name, proc in procs:
            out, err = proc.communicate(timeout=30)
            lines = err.strip().splitlines()
            assert proc.returncode == 2, (assignment, proc.returncode, err)
            assert len(lines) == 1, (assignment, err)
            assert lines[0].startswith(f"flexjoint_plant: {name}: got "), lines[0]
            assert "accepted: " in lines[0] and out == ""
    finally:
        for *_, proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
