"""Node `flexjoint_controller`: the implicit inverse-dynamics hybrid force/motion controller (section 3).

Subscribes /flexjoint/state (FlexJointState), /flexjoint/contact_wrench (WrenchStamped: the force sensor,
lambda = n . force) and /flexjoint/trajectory (HybridTrajectory, latched). For each state sample k it
publishes /flexjoint/torque (TorqueCommand: T_{k+1}, step = k, the state's stamp), /flexjoint/controller_state
(ControllerState) and, once per 100 samples and whenever the level changes, /diagnostics.

The time of sample k is t_k = k h_s (the stamp must agree within h/2, or the state is refused: a plant with
another h_s). With force_source = measured, sample k is answered once both its state and its contact wrench
(equal stamps) have arrived; the first sample after a trajectory arrived is always paired with its wrench,
since `reset` starts the force command at the measured force. Other force sources step on the state alone.

The controller is built when the trajectory message arrives (a new, different trajectory rebuilds it and
restarts it bumplessly at the next state). Until then every state is answered with the holding torque
T = -K (theta - psi) of the controller's model (the rotors stay still) and the level is WARN. A
ConvergenceError or a non-finite torque is never published: the holding torque is, the level is ERROR, and
the node keeps running. Parameters: flexjoint_core.parameters.CONTROLLER, read-only, validated at start
(also by building a controller for a placeholder trajectory), so a bad one exits 2 before any message.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from flexjoint_controller import conversions, topics
from flexjoint_controller.node_parameters import declare_and_validate, exit_on_config_error
from flexjoint_core import assembly, parameters
from flexjoint_core.exceptions import ConfigError, ConvergenceError
from flexjoint_core.trajectory import HybridTrajectory, Profile, Segment, SegmentKind, trajectory_to_dict
from flexjoint_msgs.msg import ControllerState, FlexJointState, TorqueCommand
from flexjoint_msgs.msg import HybridTrajectory as HybridTrajectoryMsg

NODE_NAME = "flexjoint_controller"
DIAGNOSTICS_EVERY = 100  # samples between two periodic /diagnostics
PAIRING_BUFFER = 8  # states / wrenches kept while waiting for their partner


def holding_trajectory(motion_dim: int, force_dim: int) -> HybridTrajectory:
    """A constant-zero trajectory with the given channel counts (validates the controller at configure)."""

    def hold(name: str) -> Profile:
        return Profile([Segment(SegmentKind.CONSTANT, 0.0, math.inf, 0.0, 0.0)], name=name)

    return HybridTrajectory(
        [hold(f"y{i + 1}") for i in range(motion_dim)], [hold(f"lambda{j + 1}") for j in range(force_dim)]
    )


class ControllerNode(Node):
    """The controller as a node. Raises ConfigError (and leaves no node behind) on a refused parameter."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        try:
            self._configure()
        except BaseException:
            self.destroy_node()
            raise

    # ------------------------------------------------------------------------------------ configure
    def _configure(self) -> None:
        p = declare_and_validate(self, parameters.CONTROLLER)
        self.params = p
        self._h = p["h_s"]
        self._force_source = p["force_source"]
        self._measured = self._force_source == "measured"
        # the controller's model (with its model error), its surface; a trial build validates everything
        model = assembly.build_robot(
            p,
            mass_scale=p["model_error.mass_scale"],
            stiffness_scale=p["model_error.stiffness_scale"],
            rotor_inertia_scale=p["model_error.rotor_inertia_scale"],
        )
        constraint, task = assembly.build_surface(p, model, assembly.initial_pose(p, model))
        assembly.build_controller(p, holding_trajectory(task.dim, constraint.m))
        self._n, self._m = model.n, constraint.m
        self._K = np.array(model.K)
        self._normal = np.array(constraint.normal, dtype=float)

        self.controller = None  # built when the trajectory arrives
        self._trajectory_dict = None
        self._needs_reset = True
        self._last_step = -1  # sample index last answered
        self._states: OrderedDict[int, FlexJointState] = OrderedDict()  # stamp [ns] -> state
        self._wrenches: OrderedDict[int, WrenchStamped] = OrderedDict()

        # statistics for /diagnostics
        self.samples = 0
        self.holding = 0  # samples answered with the holding torque
        self.errors = 0  # of which after a failed step
        self.rejected = 0  # refused messages
        self.iterations_max = 0
        self.last_error = ""
        self._level = None
        self._last_step_failed = False

        self._torque_msg = TorqueCommand()
        self._cs_msg = ControllerState()
        qos = topics.LOOP_QOS
        self._torque_pub = self.create_publisher(TorqueCommand, topics.TORQUE, qos)
        self._cs_pub = self.create_publisher(ControllerState, topics.CONTROLLER_STATE, qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, topics.DIAGNOSTICS_QOS)
        self.create_subscription(
            HybridTrajectoryMsg, topics.TRAJECTORY, self._on_trajectory, topics.TRAJECTORY_QOS
        )
        self.create_subscription(WrenchStamped, topics.CONTACT_WRENCH, self._on_wrench, qos)
        self.create_subscription(FlexJointState, topics.STATE, self._on_state, qos)
        self.get_logger().info(
            f"configured: force_source {self._force_source}, h {self._h:g} s, model error "
            f"{ {k.split('.')[1]: p[k] for k in p if k.startswith('model_error.')} }; "
            "waiting for the trajectory"
        )

    # ------------------------------------------------------------------------------------ trajectory
    def _on_trajectory(self, msg: HybridTrajectoryMsg) -> None:
        try:
            trajectory = conversions.trajectory_from_msg(msg)
            as_dict = trajectory_to_dict(trajectory)
            if as_dict == self._trajectory_dict:
                return
            controller = assembly.build_controller(self.params, trajectory)
        except ConfigError as exc:
            self._reject(f"trajectory refused: {exc}")
            return
        self.controller = controller
        self._trajectory_dict = as_dict
        self._needs_reset = True
        self.get_logger().info(
            f"trajectory received: motion {list(trajectory.motion_names)}, "
            f"force {list(trajectory.force_names)}, "
            f"end {trajectory.end_time_s:g} s; controller ready"
        )

    # ------------------------------------------------------------------------------------ samples
    def _on_wrench(self, msg: WrenchStamped) -> None:
        t_ns = conversions.stamp_ns(msg.header.stamp)
        self._wrenches[t_ns] = msg
        _trim(self._wrenches)
        if t_ns in self._states:
            self._answer(t_ns)

    def _on_state(self, msg: FlexJointState) -> None:
        t_ns = conversions.stamp_ns(msg.header.stamp)
        try:
            conversions.check_flexjoint_state(msg, self._n, self._m)
            if abs(t_ns - msg.step * self._h * 1e9) > 0.5 * self._h * 1e9:
                raise ValueError(
                    f"FlexJointState step {msg.step} at {t_ns * 1e-9:.6f} s: "
                    f"not k h_s with h_s = {self._h:g} s"
                )
        except ValueError as exc:
            self._reject(str(exc))
            return
        self._states[t_ns] = msg
        _trim(self._states)
        self._answer(t_ns)

    def _answer(self, t_ns: int) -> None:
        """Step on the state of stamp t_ns if everything it needs is there; publish the torque."""
        state = self._states.get(t_ns)
        if state is None:
            return
        if state.step <= self._last_step and self.controller is not None and not self._needs_reset:
            self.get_logger().info(
                f"sample index went back from {self._last_step} to {state.step}: a new run, restarting"
            )
            self._needs_reset = True
        need_wrench = self.controller is not None and (self._measured or self._needs_reset)
        wrench = self._wrenches.get(t_ns)
        if need_wrench and wrench is None:
            return
        del self._states[t_ns]
        self._wrenches.pop(t_ns, None)

        k = state.step
        self._last_step = k
        theta, theta_dot, psi, psi_dot, _ = conversions.flexjoint_state_arrays(state)
        torque = None
        level, message = DiagnosticStatus.OK, "controlling"
        if self.controller is None:
            level, message = DiagnosticStatus.WARN, "no trajectory yet: holding torque"
        else:
            lam = conversions.normal_force(wrench, self._normal) if wrench is not None else None
            try:
                if self._needs_reset:
                    self.controller.reset(k * self._h, theta, theta_dot, lam)
                    self._needs_reset = False
                result = self.controller.step(k, k * self._h, theta, theta_dot, psi, psi_dot, lam)
                if not np.all(np.isfinite(result.torque)):
                    raise ValueError(f"non-finite torque {result.torque.tolist()} at step {k}")
            except (ConvergenceError, ValueError, ConfigError) as exc:
                self.errors += 1
                self.last_error = str(exc)
                level, message = DiagnosticStatus.ERROR, f"step failed: holding torque ({exc})"
                self.get_logger().error(f"step {k} failed, holding torque: {exc}", throttle_duration_sec=1.0)
            else:
                torque = result.torque
                self.iterations_max = max(self.iterations_max, result.iterations)
        stepped = torque is not None
        if not stepped:
            torque = self._K * (psi - theta)  # -K (theta - psi): no spring torque change, the rotors stay
            self.holding += 1
        # the torque first: the plant waits for it
        stamp = state.header.stamp
        self._torque_pub.publish(conversions.torque_command_msg(k, stamp, torque, self._torque_msg))
        if stepped:
            self._cs_pub.publish(
                conversions.controller_state_msg(k, stamp, result, self._force_source, self._cs_msg)
            )
        self.samples += 1
        self._diagnose(state.header.stamp, level, message)

    # ------------------------------------------------------------------------------------ diagnostics
    def _reject(self, reason: str) -> None:
        self.rejected += 1
        self.last_error = reason
        self.get_logger().error(reason, throttle_duration_sec=1.0)

    def _diagnose(self, stamp, level: bytes, message: str) -> None:
        if level == self._level and self.samples % DIAGNOSTICS_EVERY != 0:
            return
        self._level = level
        values = {
            "samples": self.samples,
            "iterations max": self.iterations_max,
            "rejected messages": self.rejected,
            "holding torques": self.holding,
            "failed steps": self.errors,
            "force source": self._force_source,
            "trajectory": "received" if self.controller is not None else "none",
            "last error": self.last_error,
        }
        self._diag_pub.publish(
            conversions.diagnostics_msg(stamp, NODE_NAME, "flexjoint", level, message, values)
        )


def _trim(buffer: OrderedDict) -> None:
    while len(buffer) > PAIRING_BUFFER:
        buffer.popitem(last=False)


def main(args=None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        node = ControllerNode()
        rclpy.spin(node)
    except ConfigError as exc:
        exit_on_config_error(NODE_NAME, exc)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
