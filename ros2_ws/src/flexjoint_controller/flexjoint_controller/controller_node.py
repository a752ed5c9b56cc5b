"""Node `flexjoint_controller`: the implicit inverse-dynamics hybrid force/motion controller (section 3).

Subscribes /flexjoint/state (FlexJointState), /flexjoint/contact_wrench (WrenchStamped: the force sensor,
lambda = n . force) and /flexjoint/trajectory (HybridTrajectory, latched). For each state sample k it
publishes /flexjoint/torque (TorqueCommand: T_{k+1}, step = k, the state's stamp), /flexjoint/controller_state
(ControllerState) and, once per 100 samples, whenever the level changes and on every fault, /diagnostics.

The time of sample k is t_k = k h_s (the stamp must agree within h/2, or the state is refused: a plant with
another h_s). With force_source = measured, sample k is answered once both its state and its contact wrench
(equal stamps) have arrived; a (re)start is always paired with its wrench, since `reset` starts the force
command at the measured force. Other force sources step on the state alone.

The controller is built when the trajectory message arrives (a new, different trajectory rebuilds it and
restarts it bumplessly at the next state). Until then every state at rest is answered with the holding torque
T = -K (theta - psi) of the controller's model (the rotors stay still) and the level is WARN; a moving state
(a controller restarted mid-run) is not answered, so that the plant holds its torque. A
ConvergenceError or a non-finite torque is never published: the holding torque is, the level is ERROR, and
the node keeps running. Parameters: flexjoint_core.parameters.CONTROLLER plus node_parameters.CONTROLLER_NODE,
read-only, validated at start (also by building a controller for a placeholder trajectory and resetting it at
the initial pose), so a bad one exits 2 before any message.

Faults (docs/reliability.md), each counted per reason in /diagnostics:
- refused messages (WARN, nothing published for them): a state with NaN/Inf, wrong array lengths, a stamp that
  is not k h_s, or a duplicate of the last answered sample; a wrench with NaN/Inf (the state of its stamp is
  then stepped with the force extrapolated linearly from the last two valid wrenches); a trajectory with
  overlapping, unordered or otherwise invalid segments or the wrong channel count (the previous one stays).
- (re)starts, bumpless (`reset` with z from the measured motion and Gamma from the measured force, both with
  the rates of the model under the held torque the state reports: `flexjoint_core.bumpless.restart_point`; at
  k = 0 from rest, as simulate()): the first state after a trajectory (`start`), a new trajectory, a sample
  index that goes back (a new plant run), a gap in the sample index (lost states: the plant held the last
  torque over them), the first state after the watchdog tripped, and a state whose reported held torque is not
  our last answer (`torque not applied`: the answer came after the plant moved on).
- mid-run (k > 0) with no torque subscription matched (a restarted controller the plant has not discovered
  yet), or before the trajectory with the robot moving: the state is not answered (counted), so that the
  plant holds its torque and the first step, a bumpless start, is one whose torque the plant receives.
- watchdog: no valid state for watchdog_timeout_s once one has arrived: ERROR, and one holding command
  (TorqueCommand with header.frame_id "holding", T = -K (theta - psi) of the last state) if a state publisher
  is still matched (else WARN: the plant is gone, e.g. the run ended). The next state restarts the loop.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from flexjoint_controller import conversions, node_parameters, spinning, topics
from flexjoint_controller.node_parameters import declare_and_validate, exit_on_config_error
from flexjoint_controller.publishing import BackPressurePublisher
from flexjoint_core import assembly, bumpless, parameters
from flexjoint_core.exceptions import ConfigError, ConvergenceError
from flexjoint_core.trajectory import HybridTrajectory, Profile, Segment, SegmentKind, trajectory_to_dict
from flexjoint_msgs.msg import ControllerState, FlexJointState, TorqueCommand
from flexjoint_msgs.msg import HybridTrajectory as HybridTrajectoryMsg

NODE_NAME = "flexjoint_controller"
DIAGNOSTICS_EVERY = 100  # samples between two periodic /diagnostics
PAIRING_BUFFER = 8  # states / wrenches kept while waiting for their partner
REJECT_DIAGNOSTICS_PERIOD_S = 0.1  # a flood of refused messages publishes /diagnostics at most this often

# reasons a message is refused, as counted in /diagnostics ("rejected: <reason>")
REJECT_STATE_NON_FINITE = "state non-finite"
REJECT_STATE_LENGTH = "state wrong length"
REJECT_STATE_STAMP = "state stamp not k h"
REJECT_STATE_DUPLICATE = "state duplicate"
REJECT_WRENCH_NON_FINITE = "wrench non-finite"
REJECT_TRAJECTORY = "trajectory invalid"
REJECT_REASONS = (
    REJECT_STATE_NON_FINITE,
    REJECT_STATE_LENGTH,
    REJECT_STATE_STAMP,
    REJECT_STATE_DUPLICATE,
    REJECT_WRENCH_NON_FINITE,
    REJECT_TRAJECTORY,
)
# why the controller was (re)started, as counted in /diagnostics ("restarts: <reason>")
RESTART_START = "start"
RESTART_TRAJECTORY = "new trajectory"
RESTART_STEP_BACK = "step went back"
RESTART_GAP = "sample gap"
RESTART_WATCHDOG = "after watchdog"
RESTART_NOT_APPLIED = "torque not applied"  # the state reports another held torque than our last answer
RESTART_REASONS = (
    RESTART_START, RESTART_TRAJECTORY, RESTART_STEP_BACK, RESTART_GAP, RESTART_WATCHDOG, RESTART_NOT_APPLIED
)
NOT_APPLIED_TOLERANCE = 1e-9  # relative difference of the reported held torque from our last answer

_STATE_ARRAYS = ("theta", "theta_dot", "psi", "psi_dot")
_MISSING = object()  # no wrench of this stamp yet (None: its wrench was refused)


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
        p = declare_and_validate(self, parameters.CONTROLLER + node_parameters.CONTROLLER_NODE)
        self.params = p
        self._h = p["h_s"]
        self._force_source = p["force_source"]
        self._measured = self._force_source == "measured"
        self._watchdog_s = p["watchdog_timeout_s"]
        # the controller's model (with its model error), its surface; a trial build validates everything
        model = node_parameters.build_robot(
            p,
            mass_scale=p["model_error.mass_scale"],
            stiffness_scale=p["model_error.stiffness_scale"],
            rotor_inertia_scale=p["model_error.rotor_inertia_scale"],
        )
        try:
            theta0 = assembly.initial_pose(p, model)
            constraint, task = assembly.build_surface(p, model, theta0)
            trial = assembly.build_controller(p, holding_trajectory(task.dim, constraint.m))
        except ConfigError as exc:
            raise node_parameters.node_config_error(exc, p) from None
        try:  # [E; P] must be regular at the initial pose, or the first reset would fail
            trial.reset(0.0, theta0, np.zeros(model.n), np.zeros(constraint.m))
        except ConfigError as exc:
            pose_deg = np.degrees(theta0).round(6).tolist()
            raise ConfigError("initial_pose_deg", pose_deg, f"a regular pose ({exc.accepted})") from None
        self._n, self._m = model.n, constraint.m
        self._K = np.array(model.K)
        self._normal = np.array(constraint.normal, dtype=float)

        self.controller = None  # built when the trajectory arrives
        self._trajectory_dict = None
        self._reset_reason: str | None = RESTART_START  # why the next answered state (re)starts, or None
        self._last_step = -1  # sample index last answered
        self._last_state: FlexJointState | None = None  # the last answered state
        self._last_sent: np.ndarray | None = None  # the torque of our last answer
        self._lambdas: list[tuple[int, np.ndarray]] = []  # the last two valid (step, measured force [N])
        self._states: OrderedDict[int, FlexJointState] = OrderedDict()  # stamp [ns] -> state
        self._wrenches: OrderedDict[int, WrenchStamped | None] = OrderedDict()  # None: refused
        self._last_input_s: float | None = None  # steady time of the last valid state
        self.watchdog_tripped = False

        # statistics for /diagnostics
        self.samples = 0
        self.holding = 0  # samples answered with the holding torque
        self.errors = 0  # of which after a failed step
        self.rejections = dict.fromkeys(REJECT_REASONS, 0)  # refused messages per reason
        self.restarts = dict.fromkeys(RESTART_REASONS, 0)  # (re)starts per reason
        self.lost_samples = 0  # sample indices skipped between two answered states (lost states)
        self.unheard = 0  # states not answered: no torque subscription matched yet
        self.unanswered_moving = 0  # states not answered: no trajectory yet and the robot moving
        self.watchdog_trips = 0
        self.holding_commands = 0  # published by the watchdog
        self.iterations_max = 0
        self.last_error = ""
        self._level = None
        self._last_reject_diag_s = -math.inf

        self._torque_msg = TorqueCommand()
        self._cs_msg = ControllerState()
        qos = topics.LOOP_QOS
        self._torque_pub = BackPressurePublisher(self, TorqueCommand, topics.TORQUE)
        self._cs_pub = BackPressurePublisher(self, ControllerState, topics.CONTROLLER_STATE)
        self._diag_pub = BackPressurePublisher(self, DiagnosticArray, topics.DIAGNOSTICS)
        self.create_subscription(
            HybridTrajectoryMsg, topics.TRAJECTORY, self._on_trajectory, topics.TRAJECTORY_QOS
        )
        self.create_subscription(WrenchStamped, topics.CONTACT_WRENCH, self._on_wrench, qos)
        self._state_sub = self.create_subscription(FlexJointState, topics.STATE, self._on_state, qos)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._watchdog_timer = self.create_timer(
            min(self._watchdog_s / 4.0, 0.1), self._check_watchdog, clock=steady
        )
        self.get_logger().info(
            f"configured: force_source {self._force_source}, h {self._h:g} s, model error "
            f"{ {k.split('.')[1]: p[k] for k in p if k.startswith('model_error.')} }, "
            f"watchdog {self._watchdog_s:g} s; waiting for the trajectory"
        )

    @property
    def rejected(self) -> int:
        """Refused messages, all reasons."""
        return sum(self.rejections.values())

    # ------------------------------------------------------------------------------------ trajectory
    def _on_trajectory(self, msg: HybridTrajectoryMsg) -> None:
        try:
            trajectory = conversions.trajectory_from_msg(msg)
            as_dict = trajectory_to_dict(trajectory)
            if as_dict == self._trajectory_dict:
                return
            controller = assembly.build_controller(self.params, trajectory)
        except ConfigError as exc:
            kept = "keeping the previous one" if self.controller is not None else "none yet"
            self._reject(REJECT_TRAJECTORY, f"trajectory refused ({kept}): {exc}")
            return
        first = self.controller is None
        self.controller = controller
        self._trajectory_dict = as_dict
        self._reset_reason = RESTART_START if first else RESTART_TRAJECTORY
        self.get_logger().info(
            f"trajectory received: motion {list(trajectory.motion_names)}, "
            f"force {list(trajectory.force_names)}, "
            f"end {trajectory.end_time_s:g} s; controller ready"
        )

    # ------------------------------------------------------------------------------------ samples
    def _on_wrench(self, msg: WrenchStamped) -> None:
        t_ns = conversions.stamp_ns(msg.header.stamp)
        try:
            conversions.check_wrench(msg)
        except ValueError as exc:
            detail = f"{exc} (stamp {t_ns * 1e-9:.6f} s): stepping with the extrapolated force"
            self._reject(REJECT_WRENCH_NON_FINITE, detail)
            self._wrenches[t_ns] = None
        else:
            self._wrenches[t_ns] = msg
        _trim(self._wrenches)
        if t_ns in self._states:
            self._answer(t_ns)

    def _on_state(self, msg: FlexJointState) -> None:
        t_ns = conversions.stamp_ns(msg.header.stamp)
        try:
            conversions.check_flexjoint_state(msg, self._n, self._m)
        except conversions.MessageRejected as exc:
            length = exc.reason == conversions.REASON_LENGTH
            reason = REJECT_STATE_LENGTH if length else REJECT_STATE_NON_FINITE
            self._reject(reason, f"{exc} (step {msg.step})")
            return
        if abs(t_ns - msg.step * self._h * 1e9) > 0.5 * self._h * 1e9:
            self._reject(
                REJECT_STATE_STAMP,
                f"FlexJointState step {msg.step} at {t_ns * 1e-9:.6f} s: not k h_s with h_s = {self._h:g} s",
            )
            return
        if self._is_duplicate(msg):
            self._reject(REJECT_STATE_DUPLICATE, f"FlexJointState step {msg.step}: the last one again")
            return
        self._last_input_s = time.monotonic()
        if self.watchdog_tripped:
            self.watchdog_tripped = False
            self.get_logger().info(f"states are back (step {msg.step}): restarting bumplessly")
        self._states[t_ns] = msg
        _trim(self._states)
        self._answer(t_ns)

    def _is_duplicate(self, msg: FlexJointState) -> bool:
        last = self._last_state
        return (
            last is not None
            and msg.step == last.step
            and msg.header.stamp == last.header.stamp
            and all(list(getattr(msg, f)) == list(getattr(last, f)) for f in _STATE_ARRAYS)
        )

    def _answer(self, t_ns: int) -> None:
        """Step on the state of stamp t_ns if everything it needs is there; publish the torque."""
        state = self._states.get(t_ns)
        if state is None:
            return
        if state.step > 0 and self._torque_pub.get_subscription_count() == 0:
            # nobody would get the torque (a controller restarted mid-run the plant has not matched yet): step
            # later, from a state whose answer arrives, so that the (re)start is bumpless where it counts.
            # Not at k = 0: the plant starts only once it has matched a torque publisher, and the count here
            # can lag the match by a moment
            del self._states[t_ns]
            self.unheard += 1
            return
        if self.controller is None and not _at_rest(state):
            # a controller (re)started mid-run, its trajectory not there yet: not answered, so that the plant
            # holds its torque (lockstep: one sample per timeout_s) instead of advancing on holding torques
            # (with them the rotors coast: T = -K (theta - psi) holds only a robot at rest)
            del self._states[t_ns]
            self.unanswered_moving += 1
            return
        k = state.step
        reason = self._reset_reason
        if self.controller is not None and reason is None and self._last_step >= 0:
            if k <= self._last_step:
                reason = RESTART_STEP_BACK  # a new plant run
            elif k > self._last_step + 1:
                reason = RESTART_GAP  # lost states: the plant held the last torque over them
            elif self._not_applied(state):
                reason = RESTART_NOT_APPLIED  # our answer came too late: the plant held another torque
        need_wrench = self.controller is not None and (self._measured or reason is not None)
        wrench = self._wrenches.get(t_ns, _MISSING)
        if need_wrench and wrench is _MISSING:
            return
        if self.controller is not None:
            self._reset_reason = reason
        del self._states[t_ns]
        self._wrenches.pop(t_ns, None)
        for stale in [s for s in self._states if s < t_ns]:  # older states still waiting: superseded
            del self._states[stale]
        if self._last_step >= 0 and k > self._last_step + 1:
            self.lost_samples += k - self._last_step - 1

        self._last_step = k
        self._last_state = state
        theta, theta_dot, psi, psi_dot, _ = conversions.flexjoint_state_arrays(state)
        lam = None
        if wrench is not _MISSING and wrench is not None:
            lam = conversions.normal_force(wrench, self._normal)
            self._lambdas = [*self._lambdas[-1:], (k, lam)]
        elif wrench is None:  # refused: extrapolated from the last valid measurements, if any
            lam = self._substitute_force(k)
        torque = None
        level, message = DiagnosticStatus.OK, "controlling"
        restarted = None
        if self.controller is None:
            level, message = DiagnosticStatus.WARN, "no trajectory yet: holding torque"
        else:
            try:
                if self._reset_reason is not None:
                    restarted = self._restart(k, state, theta, theta_dot, psi, psi_dot, lam)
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
                if restarted is not None:  # a fault recovered from: WARN for this sample, OK at the next
                    level, message = DiagnosticStatus.WARN, f"restarted bumplessly at step {k} ({restarted})"
        stepped = torque is not None
        if not stepped:
            torque = self._K * (psi - theta)  # -K (theta - psi): no spring torque change, the rotors stay
            self.holding += 1
        # the torque first: the plant waits for it
        stamp = state.header.stamp
        self._torque_pub.publish(conversions.torque_command_msg(k, stamp, torque, self._torque_msg))
        self._last_sent = torque
        if stepped:
            self._cs_pub.publish(
                conversions.controller_state_msg(k, stamp, result, self._force_source, self._cs_msg)
            )
        self.samples += 1
        self._diagnose(state.header.stamp, level, message, force=restarted is not None)

    def _not_applied(self, state: FlexJointState) -> bool:
        """The state reports a held torque other than our last answer (late: the plant did not take it)."""
        held, sent = conversions.held_torque(state), self._last_sent
        if held is None or sent is None:
            return False
        scale = max(1.0, float(np.max(np.abs(sent))))
        return bool(np.max(np.abs(held - sent)) > NOT_APPLIED_TOLERANCE * scale)

    def _substitute_force(self, k: int) -> np.ndarray | None:
        """lambda at sample k for a refused wrench: linear from the last two valid ones (the last one if only
        one; None if none). Measured (ideal scenario, one wrench refused): torque deviation from the
        fault-free loop 3.9 N m at k = 5 and 3.1 N m at k = 30 in the force rise, against 8.0 and 92 N m
        when holding the last force."""
        if not self._lambdas:
            return None
        k1, lam1 = self._lambdas[-1]
        if len(self._lambdas) < 2:
            return lam1
        k0, lam0 = self._lambdas[0]
        return lam1 + (lam1 - lam0) * ((k - k1) / (k1 - k0)) if k1 != k0 else lam1

    def _restart(self, k, state, theta, theta_dot, psi, psi_dot, lam) -> str | None:
        """Bumpless (re)start at sample k: z from the measured motion, Gamma from the measured force.

        Returns the reason, or None for the plain start from rest at k = 0."""
        reason = self._reset_reason
        if lam is None:
            raise ValueError(f"no valid contact force to (re)start from at step {k}")
        t_s = k * self._h
        if k == 0:  # from rest (the plant's static start): z_0 = 0, exactly as simulate()
            self.controller.reset(t_s, theta, theta_dot, lam)
        else:  # from the measured state and, with the held torque the state reports, its rates
            point = bumpless.restart_point(
                self.controller, t_s, theta, theta_dot, psi, psi_dot, lam, conversions.held_torque(state)
            )
            self.controller.reset(t_s, theta, theta_dot, lam, point.y_ddot, point.y_dddot, point.lambda_dot)
        self._reset_reason = None
        self.restarts[reason] += 1
        if reason == RESTART_START and k == 0:
            return None
        self.get_logger().warning(f"controller (re)started bumplessly at step {k} ({reason})")
        return reason

    # ------------------------------------------------------------------------------------ watchdog
    def _check_watchdog(self) -> None:
        if self._last_input_s is None or self.watchdog_tripped:
            return
        silent_s = time.monotonic() - self._last_input_s
        if silent_s < self._watchdog_s:
            return
        self.watchdog_trips += 1
        self.watchdog_tripped = True
        if self.controller is not None and self._reset_reason is None:
            self._reset_reason = RESTART_WATCHDOG
        last = self._last_state
        if last is not None and self._state_sub.get_publisher_count() > 0:
            theta, _, psi, _, _ = conversions.flexjoint_state_arrays(last)
            hold = self._K * (psi - theta)
            command = conversions.torque_command_msg(last.step, last.header.stamp, hold, holding=True)
            self._torque_pub.publish(command)
            self.holding_commands += 1
            level = DiagnosticStatus.ERROR
            message = (
                f"watchdog: no state for {silent_s:.3g} s after step {last.step}: "
                "holding command T = -K (theta - psi) sent"
            )
            self.get_logger().error(message)
        else:
            level = DiagnosticStatus.WARN
            message = f"watchdog: no state for {silent_s:.3g} s and no state publisher: idle"
            self.get_logger().warning(message)
        self.last_error = message
        self._diagnose(self._last_stamp(), level, message, force=True)

    # ------------------------------------------------------------------------------------ diagnostics
    def _reject(self, reason: str, detail: str) -> None:
        first = self.rejections[reason] == 0
        self.rejections[reason] += 1
        self.last_error = detail
        self.get_logger().error(f"rejected ({reason}): {detail}", throttle_duration_sec=1.0)
        now = time.monotonic()
        if first or now - self._last_reject_diag_s >= REJECT_DIAGNOSTICS_PERIOD_S:
            self._last_reject_diag_s = now
            message = f"rejected a message ({reason})"
            self._diagnose(self._last_stamp(), DiagnosticStatus.WARN, message, force=True)

    def _last_stamp(self):
        """The stamp of the last answered state (time 0 before the first)."""
        last = self._last_state
        return last.header.stamp if last is not None else conversions.clock_msg(0).clock

    def diagnostic_values(self) -> dict[str, object]:
        """The key-values of /diagnostics: counts per fault reason, the last error."""
        values: dict[str, object] = {
            "samples": self.samples,
            "iterations max": self.iterations_max,
            "rejected messages": self.rejected,
        }
        values.update({f"rejected: {r}": n for r, n in self.rejections.items()})
        values.update({
            "holding torques": self.holding,
            "failed steps": self.errors,
        })
        values.update({f"restarts: {r}": n for r, n in self.restarts.items()})
        values.update({
            "lost samples": self.lost_samples,
            "unanswered: no torque subscriber": self.unheard,
            "unanswered: moving, no trajectory": self.unanswered_moving,
            "watchdog trips": self.watchdog_trips,
            "watchdog holding commands": self.holding_commands,
            "force source": self._force_source,
            "trajectory": "received" if self.controller is not None else "none",
            "last error": self.last_error,
        })
        return values

    def _diagnose(self, stamp, level: bytes, message: str, *, force: bool = False) -> None:
        if not force and level == self._level and self.samples % DIAGNOSTICS_EVERY != 0:
            return
        self._level = level
        values = self.diagnostic_values()
        msg = conversions.diagnostics_msg(stamp, NODE_NAME, "flexjoint", level, message, values)
        self._diag_pub.publish(msg)


REST_RATE_RAD_S = 1e-6  # a state with all |theta'|, |psi'| below this is at rest


def _at_rest(state: FlexJointState) -> bool:
    return all(abs(v) <= REST_RATE_RAD_S for v in (*state.theta_dot, *state.psi_dot))


def _trim(buffer: OrderedDict) -> None:
    while len(buffer) > PAIRING_BUFFER:
        buffer.popitem(last=False)


def main(args=None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        node = ControllerNode()
        spinning.spin(node)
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
