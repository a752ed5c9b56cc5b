"""A parameter set for a node that no flexjoint node declares (a typing error in a params file or a `-p`)
is not used; rclpy would ignore it without a word. Each node logs one WARN naming it and the closest
declared name (`flexjoint_ros.parameters.warn_ignored_overrides`) and keeps them in `ignored_parameters`.
A parameter of another node's table (a core table or a node-only one of flexjoint_ros.node_parameters) is not
counted: a `/**` section holds every node's parameters."""

from __future__ import annotations

import signal
import subprocess

from rclpy.parameter import Parameter

from flexjoint_controller.controller_node import ControllerNode
from flexjoint_controller.trajectory_node import TrajectoryNode
from flexjoint_core.simulation import scenario_path
from flexjoint_plant.plant_node import PlantNode
from flexjoint_ros import topics
from flexjoint_ros.parameters import ignored_overrides
from harness.ros_run import WAIT_S, executable, ros_session, spin_until

ARGS = ["--ros-args", "--params-file", str(scenario_path("ideal"))]
OVERRIDES = [
    Parameter("gains.alpa_rad_s", value=[50.0]),  # a typing error
    Parameter("trajectory.force_n", value=40.0),  # the trajectory node's
    Parameter("substeps", value=4),  # the plant's
    Parameter("fault.seed", value=3),  # the plant node's own (flexjoint_ros.node_parameters.PLANT_NODE)
    Parameter("trajectory.segments_path", value=""),  # the trajectory node's own
    Parameter("autostart", value=True),  # the controller node's own
    Parameter("port", value=8765),  # the live view node's own
    Parameter("use_sim_time", value=False),  # rclpy's
]


def test_each_node_names_the_parameters_no_node_declares():
    with ros_session() as ros:
        for node_class in (TrajectoryNode, ControllerNode, PlantNode):
            node = ros.add(node_class(cli_args=ARGS, parameter_overrides=OVERRIDES, context=ros.context))
            assert node.ignored_parameters == ("gains.alpa_rad_s",), node_class.__name__
            assert ignored_overrides(node) == node.ignored_parameters


def test_none_is_ignored_on_the_scenario_files():
    """Every node on every scenario file: nothing of the files is a typing error."""
    with ros_session() as ros:
        for scenario in ("ideal", "model_error_integral_consistent", "mujoco_ideal", "panda_table",
                         "ur5_table"):
            args = ["--ros-args", "--params-file", str(scenario_path(scenario))]
            for node_class in (TrajectoryNode, ControllerNode, PlantNode):
                node = ros.add(node_class(cli_args=args, context=ros.context))
                assert node.ignored_parameters == (), (scenario, node_class.__name__)


def test_the_node_process_logs_a_warning_with_the_closest_name():
    exe = executable("flexjoint_controller", "trajectory_node")
    proc = subprocess.Popen([exe, *ARGS, "-p", "flexjoint_trajectory:trajectory.forse_n:=40.0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with ros_session() as ros:
            probe = ros.probe()
            assert spin_until(ros.executor, lambda: probe.count_publishers(topics.TRAJECTORY) > 0
                              or proc.poll() is not None, 3 * WAIT_S), "awaited its publisher"
        assert proc.poll() is None, proc.communicate()
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    warnings = [line for line in (out + err).splitlines() if "trajectory.forse_n" in line]
    assert len(warnings) == 1, out + err
    assert "[WARN]" in warnings[0] and "flexjoint_trajectory has no such parameter: ignored; did you mean " \
        "trajectory.force_n?" in warnings[0], warnings[0]
