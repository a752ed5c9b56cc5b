"""Node `flexjoint_plant`: the simulated constrained flexible-joint robot, torque held over h.

The robot is the SampledPlant the parameter `engine` names (flexjoint_core.plant_engine): eq30 (eq 30, RK4,
the default) or mujoco (MuJoCo, unilateral compliant contact, the `mujoco.*` settings; docs/mujoco.md),
the same object simulate() advances for the scenario; the node publishes the same topics for both.

Per sample k = 0 .. N-1 (N = round(duration_s / h_s) + 1, as flexjoint_core.simulation.simulate) it publishes,
in this order (the state first: it is the one message on the critical path, the controller steps on it alone;
the others go out while the controller computes):

  /flexjoint/state           flexjoint_msgs/FlexJointState theta, theta_dot, psi, psi_dot, lambda
                                                          (contact_force: the force sensor, what the
                                                          controller uses)
  /clock                     rosgraph_msgs/Clock          simulation time t_k = k h
  /joint_states              sensor_msgs/JointState       link side theta, theta_dot; URDF joint names
  /flexjoint/contact_wrench  geometry_msgs/WrenchStamped  lambda n in `world`: the force the end effector
                                                          applies to the surface (n the surface's unit
                                                          normal at the end point; sum_j lambda_j n_j);
                                                          for the bag and viewers

and holds the torque of /flexjoint/torque (flexjoint_msgs/TorqueCommand) over [t_k, t_{k+1}]. QoS of all of
them: RELIABLE, KEEP_LAST 100 (flexjoint_ros.topics).

mode=lockstep: after sample k it waits for the TorqueCommand with step == k (others are ignored and counted),
then advances (with lockstep_pace > 0 not before k h / pace of wall time: a paced run for a live view);
after timeout_s without it, it holds the last torque, counts a miss and advances. After the
last sample it waits for its answer too, so every sample has a torque. Sample 0 is published after
start_delay_s, once `wait_for_subscribers` torque publishers and state subscribers are matched, and once
every subscriber and torque publisher the ROS graph already shows is matched (for at most
SETTLE_TIMEOUT_S). Discovery note: with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, Fast DDS connects a new
participant to an older one only at the older one's next announcement (up to ~3 s later); a recorder that
must see sample 0 is only guaranteed to by a start_delay_s of about 3 s.
mode=realtime: a steady-clock timer of period h advances every tick, holding the latest torque (late ones
too, never an older one); a tick whose latest torque does not answer the current sample counts as a miss.
rclpy's executor does not sustain h = 1 ms on a small machine (ticks come late: the run is slower than
real time); lockstep is the mode that reproduces simulate().

The initial held torque is the static one, K (psi_0 - theta_0). At the end it logs a summary and the
process exits 0; if the simulation diverges (non-finite state, singular constraint, MuJoCo's bad
accelerations) it stops there, logs `FAILED: ...` and exits 1. Timers run on the steady clock; the
node's own ROS clock is not used.

Faults (docs/reliability.md):
- A TorqueCommand with the wrong length or NaN/Inf is ignored and counted (the plant holds the last torque).
- A holding command (TorqueCommand mode MODE_HOLD: the controller's watchdog or its deactivation) replaces
  the held torque without answering a sample: lockstep holds it at the next timeout, realtime from the next
  tick.
- Watchdog: no torque answering a sample for watchdog_timeout_s: ERROR on /diagnostics (name flexjoint_plant)
  and a count; the plant keeps holding the last torque (lockstep: one miss per timeout_s, realtime: one per
  tick) and returns to OK at the next answer.
- Fault injection (a test/demo aid, off by default): fault.drop_state_probability drops that share of the
  /flexjoint/state messages (seeded by fault.seed; the sample's other topics are published); `dropped_steps`
  lists them. In lockstep a dropped state costs one timeout_s miss.
- Fault injection on the torque path (off by default; the kernel here has no netem):
  fault.drop_torque_probability loses that share of the accepted answers (seeded by fault.seed), and in
  realtime fault.torque_delay_samples applies each answer that many ticks after it arrived
  (flexjoint_core.torque_path). The done line reports the loop latency: state k published -> its answer
  applied (median, p99, max).
Pairing (docs/reliability.md, "Only the paired controller drives the plant"; flexjoint_core.command_guard):
torque commands are taken with the sending publisher's GID (gid_subscription: rclpy 7.1 does not expose it)
and applied only from the one publisher the plant bound to: the first it accepts whose node the ROS graph
names `pairing.controller_node`. Any other publisher's commands (answers and holding commands) are refused,
counted per sender, logged and reported as ERROR on /diagnostics (at a sender's first refusal, then at most
every 0.5 s) and in the done line. Re-binding, to another publisher of that node only: once the bound one has
left the graph or has been silent for watchdog_timeout_s (a controller restart). Sample 0 is published only
once the graph names a publisher of pairing.controller_node (when wait_for_subscribers >= 1), and a
subscription of that node on /flexjoint/state, which the settle step then sees matched
(pairing.wait_for_state_subscription false: not that subscription, for a controller fed through a relay).
Actuator limit: actuator.torque_limit_nm (one value or one per joint, default 600 N m; the paper's example
peaks at 293 N m): a command beyond it is clipped to it, as a drive's current limit does, and counted.
/diagnostics (name flexjoint_plant): at the first sample, on every level change, and at the end, with the
counts (misses, ignored and refused commands, holding commands, dropped states and torques, watchdog trips,
torque-limited commands, the paired publisher; at the end the latency).
"""

from __future__ import annotations

import math
import time
from collections import deque
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from flexjoint_core import parameters
from flexjoint_core.assembly import build_plant
from flexjoint_core.command_guard import Verdict
from flexjoint_core.contact_wrench import ContactWrench
from flexjoint_core.exceptions import ConfigError
from flexjoint_core.plant_engine import build_sampled_plant
from flexjoint_core.torque_path import LoopLatency, TorquePathFault
from flexjoint_msgs.msg import FlexJointState, TorqueCommand
from flexjoint_plant.pairing import TorqueInput
from flexjoint_ros import conversions, diagnostics, node_main, topics
from flexjoint_ros.node_parameters import PLANT_NODE
from flexjoint_ros.parameters import (
    build_robot,
    declare_and_validate,
    node_config_error,
    warn_ignored_overrides,
)
from flexjoint_ros.publishing import BackPressurePublisher, BackPressureTimeout

NODE_NAME = "flexjoint_plant"
START_POLL_S = 0.01  # how often the start condition is checked
SETTLE_TIMEOUT_S = 1.0  # longest wait for graph-visible endpoints to match, once the start condition holds
PROGRESS_PARTS = 10  # progress lines per run
MISSED_KEPT = 10_000  # missed_steps keeps the latest this many
PENDING_TAKE_LIMIT = 100  # torque commands a timer callback takes at most from the subscription's queue


class PlantNode(Node):
    """The plant as a node; `finished` completes when the run is over.

    Raises ConfigError (and leaves no node behind) when a parameter is refused.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        try:
            self._configure()
        except BaseException:
            self.destroy_node()
            raise

    # ------------------------------------------------------------------------------------ configure
    def _configure(self) -> None:
        p = declare_and_validate(self, parameters.PLANT + PLANT_NODE)
        self.ignored_parameters = warn_ignored_overrides(self)  # typing errors: WARN
        self.params = p
        robot = build_robot(p)  # once; refuses bad robot files, naming the node's parameters
        try:
            setup = build_plant(p, robot)
            self._plant = build_sampled_plant(p, setup)  # the `engine`: eq30 or mujoco
        except ConfigError as exc:
            raise node_config_error(exc, p) from None
        self._state = setup.state0
        self._robot = setup.robot
        self._wrench = ContactWrench(setup.constraint)  # sum_j lambda_j n_j at the end point
        self._n, self._m = setup.robot.n, setup.constraint.m
        self._h = p["h_s"]
        self.steps = int(round(p["duration_s"] / self._h)) + 1
        self._lockstep = p["mode"] == "lockstep"
        self._timeout_s = p["timeout_s"]
        self._start_delay_s = p["start_delay_s"]
        self._wait_for = p["wait_for_subscribers"]
        self._wait_for_state_sub = p["pairing.wait_for_state_subscription"]
        self._wait_for_recorder = p["wait_for_recorder"]
        self._end_ack_timeout_s = p["end_ack_timeout_s"]
        self._start_timeout_s = p["start_timeout_s"]
        self._watchdog_s = p["watchdog_timeout_s"]
        self._pace = p["lockstep_pace"]
        self._drop_p = p["fault.drop_state_probability"]
        self._drop_rng = np.random.default_rng(p["fault.seed"]) if self._drop_p > 0.0 else None
        # the static torque of the initial equilibrium: K (psi_0 - theta_0)
        self._held_torque = self._robot.K * (self._state.psi - self._state.theta)
        try:
            self._lam = self._plant.contact_force()
        except np.linalg.LinAlgError as exc:  # e.g. a stretched arm: the constraint Jacobian vanishes
            raise ConfigError(
                "initial_pose_deg", np.degrees(self._state.theta).round(6).tolist(), f"a regular pose ({exc})"
            ) from None

        # messages, allocated once
        self._clock_msg = ClockMsg()
        self._wrench_msg = WrenchStamped()
        self._joint_msg = conversions.joint_state_msg(0, self._state.theta, self._state.theta_dot,
                                                      names=self._robot.joint_names)
        self._state_msg = FlexJointState()

        recorded = BackPressurePublisher  # KEEP_ALL: a slow recorder slows the loop, never loses a message
        self._clock_pub = recorded(self, ClockMsg, topics.CLOCK)
        self._wrench_pub = recorded(self, WrenchStamped, topics.CONTACT_WRENCH)
        self._joint_pub = recorded(self, JointState, topics.JOINT_STATES)
        self._state_pub = recorded(self, FlexJointState, topics.STATE)
        # torque commands with the sending publisher's GID; applied only from the paired controller (pairing)
        self._torque_fault = TorquePathFault(
            p["fault.torque_delay_samples"], p["fault.drop_torque_probability"], (p["fault.seed"], 1),
            lockstep=self._lockstep,
        )
        self._latency = LoopLatency(self.steps)
        self._torque_in = TorqueInput(
            self, TorqueCommand, topics.TORQUE, topics.LOOP_QOS, on_command=self._on_torque,
            controller_node=p["pairing.controller_node"], rebind_silence_s=self._watchdog_s,
            limit_nm=p["actuator.torque_limit_nm"], n=self._n, report=self._diagnose,
        )
        self._guard, self._limit = self._torque_in.guard, self._torque_in.limit
        self._torque_sub = self._torque_in.subscription
        self._diag_pub = recorded(self, DiagnosticArray, topics.DIAGNOSTICS)
        self._sample_pubs = (self._clock_pub, self._wrench_pub, self._joint_pub, self._state_pub)

        # run bookkeeping
        self.k = 0  # index of the last published sample
        self.misses = 0  # lockstep: timeouts; realtime: ticks without the answer to the current sample
        self.ignored = 0  # torque commands not answering the current sample, or malformed
        self.holding_commands = 0  # holding commands (the controller's watchdog) applied
        self.dropped_steps: list[int] = []  # samples whose state the fault injection dropped
        self.missed_steps: deque[int] = deque(maxlen=MISSED_KEPT)  # the latest samples held without answer
        self.watchdog_trips = 0
        self.watchdog_tripped = False
        self._last_answer_s = math.nan  # steady time of the last torque answering a sample
        self._level: bytes | None = None  # of the last /diagnostics
        self._diag_msg_stamp = conversions.clock_msg(0).clock
        self.wall_time_s = math.nan
        self.failure = ""  # why the run stopped early (the simulation diverged), "" if it did not
        self._running = False
        self.started = False  # sample 0 was published
        self._answered_step = -1  # step of the latest accepted torque
        self._progress_every = max(1, math.ceil((self.steps - 1) / PROGRESS_PARTS))
        self.finished = Future()

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._configured_at = time.monotonic()
        self._settle_since: float | None = None
        self._start_timer = self.create_timer(START_POLL_S, self._maybe_start, clock=steady)
        self._timeout_timer = self.create_timer(
            self._timeout_s, self._on_timeout, clock=steady, autostart=False
        )
        self._tick_timer = self.create_timer(self._h, self._on_tick, clock=steady, autostart=False)
        self._watchdog_timer = self.create_timer(
            min(self._watchdog_s / 4.0, 0.1), self._check_watchdog, clock=steady, autostart=False
        )
        self.get_logger().info(
            f"configured: {self._n} joints {list(self._robot.joint_names)}, mode {p['mode']}, "
            f"h {self._h:g} s, {self.steps} samples ({p['duration_s']:g} s), "
            f"theta_0 {np.degrees(self._state.theta).round(3).tolist()} deg; "
            f"waiting for {self._wait_for} torque publisher(s)"
            + (f" and the recorder {self._wait_for_recorder}" if self._wait_for_recorder else "")
            + (f"; FAULT INJECTION: dropping {self._drop_p:g} of the states" if self._drop_rng else "")
        )

    # ------------------------------------------------------------------------------------ start
    def _maybe_start(self) -> None:
        waited_s = time.monotonic() - self._configured_at
        if waited_s < self._start_delay_s:
            return
        missing = self._missing_start_conditions()
        if missing:
            if waited_s >= self._start_timeout_s:
                limit = self._start_timeout_s
                self._fail_start(f"not started within start_timeout_s = {limit:g} s: {missing}")
            return
        # then let discovery settle: every endpoint the graph shows on our topics should be matched
        # (a late-joining participant's endpoints appear in the graph some ms before they match)
        unmatched = self._unmatched_endpoints()
        if unmatched:
            if self._settle_since is None:
                self._settle_since = time.monotonic()
            if time.monotonic() - self._settle_since < SETTLE_TIMEOUT_S:
                return
            self.get_logger().warning(f"starting with unmatched endpoints (incompatible QoS?): {unmatched}")
        self._start_timer.cancel()
        self._running = True
        self.started = True
        self._wall0 = time.perf_counter()
        self._last_answer_s = time.monotonic()
        self._publish_sample()
        if not self._running:  # publishing sample 0 failed
            return
        self._diagnose(DiagnosticStatus.OK, "running")
        self._watchdog_timer.reset()
        if self._lockstep:
            self._timeout_timer.reset()
        else:
            self._tick_timer.reset()

    def _missing_start_conditions(self) -> str:
        """What sample 0 still waits for ("" when nothing): the torque publishers and state subscribers of
        `wait_for_subscribers`, and the recorder of `wait_for_recorder` subscribed to, and matched on, every
        topic the plant publishes (so that its bag starts at sample 0)."""
        if self._torque_sub.get_publisher_count() < self._wait_for:
            return f"{self._torque_sub.get_publisher_count()} of {self._wait_for} torque publishers matched"
        if self._state_pub.get_subscription_count() < self._wait_for:
            return f"{self._state_pub.get_subscription_count()} of {self._wait_for} state subscribers matched"
        if self._wait_for and not self._torque_in.controller_in_graph():  # so that its first answer counts
            return f"no torque publisher of {self._guard.controller_node} (pairing.controller_node) in graph"
        if self._wait_for and self._wait_for_state_sub and not self._controller_subscribes(topics.STATE):
            # the controller's torque publisher can be discovered before its state subscription (endpoints
            # are announced one by one): a state 0 published then never reached it (a soak run, a 2 s miss)
            return f"no subscription of {self._guard.controller_node} on {topics.STATE} in the graph"
        recorder = self._wait_for_recorder
        if recorder:
            for pub in (*self._sample_pubs, self._diag_pub):
                topic = pub.topic_name
                nodes = [info.node_name for info in self.get_subscriptions_info_by_topic(topic)]
                if recorder not in nodes:
                    return f"no subscription of {recorder} on {topic} in the graph"
                if pub.get_subscription_count() < len(nodes):
                    return f"{topic}: {pub.get_subscription_count()} of {len(nodes)} subscriptions matched"
        return ""

    def _controller_subscribes(self, topic: str) -> bool:
        """Whether the graph names a subscription of pairing.controller_node on `topic` (the settle step
        then waits until the publisher has matched it)."""
        want = self._guard.controller_node
        infos = self.get_subscriptions_info_by_topic(topic)
        return any(f"{i.node_namespace.rstrip('/')}/{i.node_name}" == want for i in infos)

    def _fail_start(self, reason: str) -> None:
        """Give up before sample 0: log, publish ERROR and finish the run as FAILED (exit status 1)."""
        self._start_timer.cancel()
        self.failure = reason
        self.get_logger().error(reason)
        self._wall0 = time.perf_counter()
        self._finish()

    def _unmatched_endpoints(self) -> list[str]:
        out = [
            pub.topic_name
            for pub in self._sample_pubs
            if pub.get_subscription_count() < self.count_subscribers(pub.topic_name)
        ]
        if self._torque_sub.get_publisher_count() < self.count_publishers(topics.TORQUE):
            out.append(topics.TORQUE)
        return out

    # ------------------------------------------------------------------------------------ per sample
    def _publish_sample(self) -> None:
        try:
            self._publish_sample_messages()
        except BackPressureTimeout as exc:
            self.failure = f"sample {self.k}: {exc}"
            self.get_logger().error(self.failure)
            self._finish()

    def _publish_sample_messages(self) -> None:
        s, k, lam = self._state, self.k, self._lam
        t_ns = conversions.sample_time_ns(k, self._h)
        state_msg = conversions.flexjoint_state_msg(
            k, t_ns, s.theta, s.theta_dot, s.psi, s.psi_dot, lam, self._state_msg, torque=self._held_torque
        )
        self._diag_msg_stamp = state_msg.header.stamp
        self._latency.published(k, time.monotonic())
        if self._drop_rng is not None and self._drop_rng.random() < self._drop_p:
            self.dropped_steps.append(k)  # fault injection: this state is lost
        else:
            self._state_pub.publish(state_msg)  # first: the controller steps on it alone
        self._clock_pub.publish(conversions.clock_msg(t_ns, self._clock_msg))
        self._joint_pub.publish(conversions.joint_state_msg(t_ns, s.theta, s.theta_dot, out=self._joint_msg))
        x = self._robot.end_point(s.theta) if self._wrench.needs_end_point else None  # planes: constant n
        force = self._wrench.force_n(x, s.t_s, lam)
        self._wrench_pub.publish(conversions.force_wrench_msg(t_ns, force, self._wrench_msg))
        if k > 0 and (k % self._progress_every == 0 or k == self.steps - 1):
            wall = time.perf_counter() - self._wall0
            self.get_logger().info(
                f"{100 * k // (self.steps - 1):3d}% sample {k}/{self.steps - 1} t {k * self._h:.3f} s, "
                f"misses {self.misses}, {k / wall:.0f} steps/s"
            )

    def _advance(self, torque: np.ndarray) -> None:
        """Hold `torque` over [t_k, t_{k+1}] and publish sample k+1, or finish after the last sample."""
        self._held_torque = torque
        if self.k >= self.steps - 1:
            self._finish()
            return
        try:
            state = self._plant.hold(torque)
            values = (state.theta, state.theta_dot, state.psi, state.psi_dot)
            if not all(np.all(np.isfinite(v)) for v in values):
                raise FloatingPointError("non-finite state")
            lam = self._plant.contact_force()
        # RuntimeError: MuJoCo reported bad accelerations (MujocoPlant.hold)
        except (np.linalg.LinAlgError, FloatingPointError, ValueError, RuntimeError) as exc:
            t_s = self.k * self._h
            self.failure = f"the simulation diverged after sample {self.k} (t {t_s:.4f} s): {exc}"
            self.get_logger().error(self.failure)
            self._finish()
            return
        self._state, self._lam = state, lam
        self.k += 1
        self._wait_for_pace()
        self._publish_sample()

    def _wait_for_pace(self) -> None:
        """lockstep_pace > 0 (lockstep): hold sample k until k h / pace of wall time after sample 0."""
        if self._pace > 0.0 and self._lockstep:
            delay_s = self._wall0 + self.k * self._h / self._pace - time.perf_counter()
            if delay_s > 0.0:
                time.sleep(delay_s)  # at most h / pace: the executor's other callbacks wait that long

    def _on_torque(self, msg: TorqueCommand, publisher_id: bytes, verdict: Verdict) -> None:
        """A command the pairing admits (TorqueInput: anyone else's are refused, counted, reported)."""
        if conversions.is_holding_command(msg):
            self._on_holding_command(msg, publisher_id, verdict)
            return
        # lockstep: only the answer to the current sample; realtime: the latest answer, late or not
        wanted = msg.step == self.k if self._lockstep else self._answered_step < msg.step <= self.k
        if not self._running or not wanted:
            self.ignored += 1
            return
        try:
            torque = conversions.torque_array(msg, self._n)
        except ValueError as exc:
            self.ignored += 1
            self.get_logger().warning(f"ignored torque command: {exc}", throttle_duration_sec=1.0)
            return
        if self._torque_fault.drop():  # fault injection: lost on the way
            return
        torque = self._torque_in.accept(publisher_id, verdict, torque)
        self._last_answer_s = time.monotonic()
        if self.watchdog_tripped:
            self.watchdog_tripped = False
            self.get_logger().info(f"torques are back (answer to sample {msg.step})")
            self._diagnose(DiagnosticStatus.OK, "running: torques are back")
        if self._lockstep:
            self._latency.applied(msg.step, self._last_answer_s)
            self._advance(torque)
            if self._running:
                self._timeout_timer.reset()
        elif self._torque_fault.delay_samples:
            self._torque_fault.delay(self.k, msg.step, torque)  # fault injection: applied at a later tick
        else:
            self._held_torque = torque
            self._answered_step = msg.step
            self._latency.applied(msg.step, self._last_answer_s)

    def _on_holding_command(self, msg: TorqueCommand, publisher_id: bytes, verdict: Verdict) -> None:
        """The controller's watchdog: hold this torque until the next answer (no sample is answered)."""
        try:
            torque = conversions.torque_array(msg, self._n)
        except ValueError as exc:
            self.ignored += 1
            self.get_logger().warning(f"ignored holding command: {exc}", throttle_duration_sec=1.0)
            return
        if not self._running:
            self.ignored += 1
            return
        self._held_torque = self._torque_in.accept(publisher_id, verdict, torque)
        self.holding_commands += 1
        self.get_logger().warning(
            f"holding command from the controller (its last sample {msg.step}) while at sample {self.k}: "
            "holding it", throttle_duration_sec=1.0,
        )

    def _check_watchdog(self) -> None:
        if not self._running or self.watchdog_tripped:
            return
        silent_s = time.monotonic() - self._last_answer_s
        if silent_s < self._watchdog_s:
            return
        self.watchdog_tripped = True
        self.watchdog_trips += 1
        message = (
            f"watchdog: no torque answer for {silent_s:.3g} s (at sample {self.k}): holding the last torque"
        )
        self.get_logger().error(message)
        self._diagnose(DiagnosticStatus.ERROR, message)

    def _take_pending_torques(self) -> None:
        """Handle the torque commands already received but not yet delivered: after a pause of the process the
        executor runs a ready timer before ready subscriptions, and an answer that did arrive in time would
        count as a miss. Takes them like the executor does (TorqueInput: with the publisher's GID, paired)."""
        try:
            self._torque_in.take_pending(PENDING_TAKE_LIMIT)
        except (InvalidHandle, RuntimeError):  # the node is going away
            return

    def _on_timeout(self) -> None:
        if not self._running:
            return
        k = self.k
        self._take_pending_torques()
        if not self._running or self.k != k:  # the answer was there: no miss
            return
        self.misses += 1
        self.missed_steps.append(self.k)
        self.get_logger().warning(
            f"no torque for sample {self.k} within {self._timeout_s:g} s: holding the last one "
            f"({self.misses} misses)", throttle_duration_sec=1.0,
        )
        self._advance(self._held_torque)

    def _on_tick(self) -> None:
        if not self._running:
            return
        self._take_pending_torques()
        due = self._torque_fault.due(self.k)  # fault injection: delayed answers due now
        if due is not None and due[0] > self._answered_step:
            self._answered_step, self._held_torque = due
            self._latency.applied(due[0], time.monotonic())
        if self._answered_step != self.k:
            self.misses += 1
            self.missed_steps.append(self.k)
        self._advance(self._held_torque)

    # ------------------------------------------------------------------------------------ end
    def _finish(self) -> None:
        self._running = False
        self._timeout_timer.cancel()
        self._tick_timer.cancel()
        self._watchdog_timer.cancel()
        self.wall_time_s = time.perf_counter() - self._wall0
        samples = self.k + 1 if self.started else 0
        faults = ""
        if self.dropped_steps or self.holding_commands or self.watchdog_trips or self._torque_fault.active:
            faults = (
                f", {len(self.dropped_steps)} dropped states, {self._torque_fault.dropped} dropped torques "
                f"(fault injection), {self.holding_commands} holding commands, "
                f"{self.watchdog_trips} watchdog trips"
            )
        guard = self._guard
        pairing = f"; {self._torque_in.done_text()}; {self._latency.line()}"
        level = DiagnosticStatus.ERROR if self.failure or guard.refused else DiagnosticStatus.OK
        message = "FAILED: " + self.failure if self.failure else "done"
        if guard.refused:
            message += f"; refused {guard.refused} torque commands: {guard.summary()}"
        try:
            self._diagnose(level, message)
        except BackPressureTimeout as exc:  # the recorder is stuck: the run's end is in the log only
            self.get_logger().error(str(exc))
        for pub in (*self._sample_pubs, self._diag_pub):
            pub.wait_for_all_acked(Duration(seconds=self._end_ack_timeout_s))
        self.get_logger().info(
            f"{'FAILED' if self.failure else 'done'}: {samples} samples, {self.misses} misses, "
            f"{self.ignored} ignored commands, {self._guard.refused} refused commands (not the paired "
            f"controller), wall time {self.wall_time_s:.3f} s, "
            f"{samples / self.wall_time_s:.0f} steps/s (mode {self.params['mode']}){faults}{pairing}"
        )
        if not self.finished.done():
            self.finished.set_result(True)

    def destroy_node(self) -> None:
        super().destroy_node()
        if hasattr(self, "_torque_in"):
            self._torque_in.destroy()

    def _diagnose(self, level: bytes, message: str) -> None:
        """/diagnostics (name flexjoint_plant) with the run's fault counts."""
        self._level = level
        values = {
            "samples": self.k + 1,
            "misses": self.misses,
            "ignored commands": self.ignored,
            "holding commands": self.holding_commands,
            "dropped states (fault injection)": len(self.dropped_steps),
            "watchdog trips": self.watchdog_trips,
            "mode": self.params["mode"],
            **self._torque_in.diagnostic_values(),
            "dropped torques (fault injection)": self._torque_fault.dropped,
        }
        if not self._running and self.k > 0:
            values.update({f"latency {k}": v for k, v in self._latency.summary().items()})
        stamp = self._diag_msg_stamp
        msg = diagnostics.diagnostics_msg(stamp, NODE_NAME, level, message, values)
        self._diag_pub.publish(msg)


def main(args: list[str] | None = None) -> None:
    """Run until the last sample; exit 1 if the simulation diverged (FAILED), 2 on a refused parameter."""
    node_main.main(
        NODE_NAME, PlantNode, args,
        until=lambda node: node.finished, exit_status=lambda node: 1 if node.failure else 0,
        # not EventsExecutor: it aborts on TorqueInput's GidSubscription (a Waitable around a subscription
        # it then sees twice: "KeyError: Attempt to replace existing callback", SIGABRT; docs/performance.md)
        executor="single",
    )


if __name__ == "__main__":
    main()
