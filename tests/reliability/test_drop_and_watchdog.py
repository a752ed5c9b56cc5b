"""Lost states and watchdogs, launch-free (the nodes in this process, one executor).

Lost states: the plant's fault injection (fault.drop_state_probability = 0.01, fault.seed) drops 1 % of the
/flexjoint/state messages. Lockstep: the plant's timeout holds the last torque over the lost sample and counts
a miss; the controller sees the sample index jump k -> k + 2 and restarts bumplessly from the state it has
(`bumpless.restart_point`, with the held torque the state reports). The run is reproduced exactly by
`emulate` (the same operations in the core), and its tracking is compared with the loss-free simulate().
Realtime: the plant's timer holds the last torque; the same restart; the loop goes on.

Watchdogs: the controller (no state for watchdog_timeout_s: ERROR, one holding command T = -K (theta - psi),
then a bumpless restart when states return) and the plant (no torque answer for watchdog_timeout_s: ERROR,
holds the last torque, OK again at the next answer), each alone and together with the state flow paused by a
relay between plant and controller.
"""

from __future__ import annotations

import gc

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from flexjoint_controller.controller_node import ControllerNode
from flexjoint_controller.trajectory_node import TrajectoryNode
from flexjoint_core.assembly import build_controller, build_plant, build_trajectory
from flexjoint_core.bumpless import restart_point
from flexjoint_core.plant import PlantState
from flexjoint_core.simulation import load_params, simulate
from flexjoint_msgs.msg import FlexJointState, TorqueCommand
from flexjoint_plant.plant_node import PlantNode
from flexjoint_ros import conversions, topics

DURATION_S = 0.3
AFTER_S = 0.15  # tracking is compared from here on (the initial 44 mm step has settled)
DROP_P = 0.01
LOCKSTEP_SEED = 0  # drops samples 11, 150, 196, 269 of 301
REALTIME_SEED = 17  # drops samples 18, 60 of 76 (h = 4 ms)
# Bounds for 1 % lost states, from the emulation over 40 seeds (0.3 s, ideal scenario): max |y - y_nodrop|
# after 0.15 s 7.1 mm (median 0.7 mm), max |lambda - lambda_nodrop| 0.082 N (median 0.03 N); the loss-free
# run's own errors there are 0.55 mm and 0.0016 N.
POSITION_BOUND_M = 0.010
FORCE_BOUND_N = 0.2
RT_H = 0.004
# realtime at h = 4 ms (what rclpy sustains here) with alpha, beta scaled: the loss-free run's own errors
# after 0.15 s are 52 mm and 0.41 N (the low bandwidth); with samples 18 and 60 lost, measured 70 mm and 2.0 N
# (ticks besides the lost ones that come late, on a loaded machine, delay the torque by a sample: 7.5 N with 6
# such misses, 1600 N with 11; the bound is asserted when the lost states are the only misses)
RT_POSITION_BOUND_M = 0.1
RT_FORCE_BOUND_N = 15.0
RT_GAINS = {"gains.alpha_rad_s": [12.5], "gains.beta_rad_s": [150.0]}  # alpha h, beta h as at 1 ms


def emulate(drops, duration_s=DURATION_S, overrides=None):
    """The lockstep loop with the states of `drops` lost, in the core: the plant holds the last torque over a
    lost sample; the controller restarts at the next state as the node does. Returns theta, lambda, torque
    held, y per sample."""
    ov = {"flexjoint_plant": {"duration_s": duration_s}}
    for node, values in (overrides or {}).items():
        ov.setdefault(node, {}).update(values)
    params = load_params("ideal", ov)
    pp, cp, tp = params["flexjoint_plant"], params["flexjoint_controller"], params["flexjoint_trajectory"]
    setup = build_plant(pp)
    ctl = build_controller(cp, build_trajectory(tp))
    plant, s, h = setup.plant, setup.state0, pp["h_s"]
    n_samples = int(round(duration_s / h)) + 1
    held = setup.robot.K * (s.psi - s.theta)
    out = {"theta": [], "lam": [], "torque": [], "y": []}
    last = -1
    for k in range(n_samples):
        lam = plant.contact_force(s)
        out["theta"].append(s.theta)
        out["lam"].append(lam)
        out["y"].append(ctl.motion_coordinates(s.theta, s.theta_dot, k * h)[0])
        if k not in drops:
            if last < 0 or k > last + 1:
                if k == 0:
                    ctl.reset(0.0, s.theta, s.theta_dot, lam)
                else:  # from the state and the held torque it reports, as the node does
                    point = restart_point(ctl, k * h, s.theta, s.theta_dot, s.psi, s.psi_dot, lam, held)
                    ctl.reset(k * h, s.theta, s.theta_dot, lam, point.y_ddot, point.y_dddot, point.lambda_dot)
            held = ctl.step(k, k * h, s.theta, s.theta_dot, s.psi, s.psi_dot, lam).torque
            last = k
        out["torque"].append(held)
        if k + 1 < n_samples:
            s = plant.step(s, held)
    return {key: np.array(v) for key, v in out.items()}


def _y_of(theta, theta_dot, h, overrides=None):
    """y (the motion coordinates) of link angles, by the core controller's maps."""
    params = load_params("ideal", overrides)
    ctl = build_controller(params["flexjoint_controller"], build_trajectory(params["flexjoint_trajectory"]))
    return np.array([ctl.motion_coordinates(t, v, k * h)[0] for k, (t, v) in enumerate(zip(theta, theta_dot,
                                                                                          strict=True))])


class Collector:
    """Every sample's link state (/joint_states, never dropped), contact force and torque; /diagnostics."""

    def __init__(self, node, h):
        self.h = h
        self.joints: dict[int, JointState] = {}
        self.lam: dict[int, float] = {}
        self.torques: dict[int, TorqueCommand] = {}
        self.diag: dict[str, list] = {"flexjoint_plant": [], "flexjoint_controller": []}
        node.create_subscription(JointState, topics.JOINT_STATES, self._on_joints, topics.LOOP_QOS)
        node.create_subscription(WrenchStamped, topics.CONTACT_WRENCH, self._on_wrench, topics.LOOP_QOS)
        node.create_subscription(TorqueCommand, topics.TORQUE, self._on_torque, topics.LOOP_QOS)
        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag, topics.DIAGNOSTICS_QOS)

    def _k(self, stamp) -> int:
        return int(round(conversions.stamp_ns(stamp) * 1e-9 / self.h))

    def _on_joints(self, msg):
        self.joints[self._k(msg.header.stamp)] = msg

    def _on_wrench(self, msg):
        self.lam[self._k(msg.header.stamp)] = msg.wrench.force.x  # the plane's normal is e_x

    def _on_torque(self, msg):
        if not conversions.is_holding_command(msg):
            self.torques[msg.step] = msg

    def _on_diag(self, msg):
        for status in msg.status:
            self.diag.setdefault(status.name, []).append(status)

    def levels(self, name):
        return [s.level for s in self.diag[name]]

    def arrays(self, n_samples):
        theta = np.array([self.joints[k].position for k in range(n_samples)])
        theta_dot = np.array([self.joints[k].velocity for k in range(n_samples)])
        lam = np.array([self.lam[k] for k in range(n_samples)])
        return theta, theta_dot, lam


def _loop_nodes(ros, helpers, plant_params, controller_params=(), duration_s=DURATION_S, common=()):
    args = helpers.params_file_args()
    common = list(common)
    h = {p.name: p.value for p in common}.get("h_s", 0.001)
    collector = Collector(ros.probe("fj_rel_collector"), h)
    duration = [Parameter("duration_s", value=duration_s)]
    ros.add(TrajectoryNode(cli_args=args, parameter_overrides=duration + common, context=ros.context))
    controller = ros.add(ControllerNode(cli_args=args, parameter_overrides=common + list(controller_params),
                                        context=ros.context))
    assert helpers.spin_until(ros.executor, lambda: controller.controller is not None, 10.0)
    plant = ros.add(PlantNode(
        cli_args=args,
        parameter_overrides=[*duration, *common, Parameter("wait_for_subscribers", value=1), *plant_params],
        context=ros.context,
    ))
    return plant, controller, collector


def test_drop_1pct_states_lockstep_tracking_within_bounds(ros, helpers):
    plant, controller, collector = _loop_nodes(ros, helpers, [
        Parameter("timeout_s", value=0.3),  # one per lost state; beyond the pauses this VM shows (~0.1 s)
        Parameter("fault.drop_state_probability", value=DROP_P),
        Parameter("fault.seed", value=LOCKSTEP_SEED),
    ])
    gc.disable()  # no collection pause of this process in the run
    try:
        ros.executor.spin_until_future_complete(plant.finished, timeout_sec=30.0)
    finally:
        gc.enable()
    assert plant.finished.done() and not plant.failure
    n = plant.steps
    assert helpers.spin_until(ros.executor, lambda: len(collector.joints) == len(collector.lam) == n, 5.0)
    drops = plant.dropped_steps
    assert drops == [11, 150, 196, 269]
    # the plant held the last torque over each lost sample (one timeout each); the controller restarted
    assert plant.misses == len(drops) and plant.ignored == 0, (list(plant.missed_steps), plant.ignored)
    sup = controller.supervisor
    assert sup.restarts["sample gap"] == len(drops) and sup.lost_samples == len(drops)
    assert controller.supervisor.errors == 0 and controller.supervisor.holding == 0
    answered = [k for k in range(n) if k not in drops]
    assert helpers.spin_until(ros.executor, lambda: sorted(collector.torques) == answered, 5.0)

    theta, theta_dot, lam = collector.arrays(n)
    expected = emulate(set(drops))
    np.testing.assert_allclose(theta, expected["theta"], rtol=1e-12, atol=1e-12)  # measured: equal
    np.testing.assert_allclose(lam, expected["lam"][:, 0], rtol=1e-12, atol=1e-9)

    ref = simulate("ideal", {"flexjoint_plant": {"duration_s": DURATION_S}})
    y = _y_of(theta, theta_dot, 0.001)
    after = ref.t >= AFTER_S
    dy = np.abs(y - ref.y)[after].max()
    dlam = np.abs(lam - ref.contact_force[:, 0])[after].max()
    ey = np.abs(y - ref.y_desired)[after].max()
    elam = np.abs(lam - ref.lambda_desired[:, 0])[after].max()
    print(f"\nlockstep, states {drops} lost: after {AFTER_S} s max |y - y_nodrop| {dy * 1e3:.3f} mm, "
          f"|lambda - lambda_nodrop| {dlam:.4f} N; tracking |y - y_d| {ey * 1e3:.3f} mm "
          f"(no drop {np.abs(ref.y - ref.y_desired)[after].max() * 1e3:.3f}), "
          f"|lambda - lambda_d| {elam:.4f} N")
    assert dy < POSITION_BOUND_M and dlam < FORCE_BOUND_N
    assert ey < POSITION_BOUND_M and elam < FORCE_BOUND_N
    values = helpers.diag_values(collector.diag["flexjoint_controller"][-1])
    assert values["restarts: sample gap"] == "4" and values["lost samples"] == "4"
    plant_diag = collector.diag["flexjoint_plant"]
    assert helpers.spin_until(ros.executor, lambda: plant_diag[-1].message == "done", 5.0)
    assert helpers.diag_values(plant_diag[-1])["dropped states (fault injection)"] == "4"


def test_drop_1pct_states_realtime_loop_goes_on(ros, helpers):
    h = [Parameter("h_s", value=RT_H)]
    gains = [Parameter(k, value=v) for k, v in RT_GAINS.items()]
    plant, controller, collector = _loop_nodes(ros, helpers, [
        Parameter("mode", value="realtime"),
        Parameter("fault.drop_state_probability", value=DROP_P),
        Parameter("fault.seed", value=REALTIME_SEED),
    ], controller_params=gains, common=h)
    gc.disable()  # a collection pause of the test process would make ticks late (extra misses)
    try:
        ros.executor.spin_until_future_complete(plant.finished, timeout_sec=30.0)
    finally:
        gc.enable()
    assert plant.finished.done() and not plant.failure
    n = plant.steps
    assert n == 76 and plant.dropped_steps == [18, 60]
    assert helpers.spin_until(ros.executor, lambda: len(collector.joints) == n, 5.0)
    assert plant.misses >= 2  # the lost samples at least (a late tick is a miss too)
    assert controller.supervisor.restarts["sample gap"] >= 2 and controller.supervisor.lost_samples >= 2
    theta, theta_dot, lam = collector.arrays(n)
    ov = {"flexjoint_plant": {"duration_s": DURATION_S, "h_s": RT_H},
          "flexjoint_trajectory": {"h_s": RT_H}, "flexjoint_controller": {"h_s": RT_H, **RT_GAINS}}
    ref = simulate("ideal", ov)
    y = _y_of(theta, theta_dot, RT_H, {"flexjoint_controller": {"h_s": RT_H}})
    after = ref.t >= AFTER_S
    ey = np.abs(y - ref.y_desired)[after].max()
    elam = np.abs(lam - ref.lambda_desired[:, 0])[after].max()
    ey_ref = np.abs(ref.y - ref.y_desired)[after].max()
    elam_ref = np.abs(ref.contact_force - ref.lambda_desired)[after].max()
    print(f"\nrealtime h 4 ms, states {plant.dropped_steps} lost, {plant.misses} misses: after {AFTER_S} s "
          f"|y - y_d| {ey * 1e3:.3f} mm (no drop {ey_ref * 1e3:.3f}), "
          f"|lambda - lambda_d| {elam:.4f} N (no drop {elam_ref:.4f})")
    assert np.all(np.isfinite(theta))
    late = plant.misses - len(plant.dropped_steps)
    if late == 0:
        assert ey < RT_POSITION_BOUND_M and elam < RT_FORCE_BOUND_N
    else:  # ticks came late on a loaded machine: a delay the deadbeat torque (17) does not tolerate
        print(f"realtime: {late} ticks besides the lost states came late; the tracking bound holds only "
              "for the lost states alone (lockstep test)")


def _controller_with_loop(ros, helpers, watchdog_s):
    controller = ros.add(ControllerNode(
        cli_args=helpers.params_file_args(),
        parameter_overrides=[Parameter("watchdog_timeout_s", value=watchdog_s)],
        context=ros.context,
    ))
    probe = ros.probe()
    loop = helpers.CoreLoop(probe, ros.executor)
    from flexjoint_msgs.msg import HybridTrajectory as HybridTrajectoryMsg
    pub = probe.create_publisher(HybridTrajectoryMsg, topics.TRAJECTORY, topics.TRAJECTORY_QOS)
    pub.publish(conversions.trajectory_to_msg(build_trajectory(load_params("ideal")["flexjoint_trajectory"])))
    assert helpers.spin_until(ros.executor, lambda: controller.controller is not None, 5.0)
    loop.wait_matched()
    return controller, probe, loop


def test_watchdog_controller_holds_when_states_stop_and_recovers(ros, helpers):
    controller, _, loop = _controller_with_loop(ros, helpers, 0.3)
    for _ in range(120):
        loop.step()
    last = loop.history[-1][0]
    helpers.spin_for(ros.executor, 0.5)  # the states stop
    assert controller.supervisor.watchdog_tripped and controller.supervisor.watchdog_trips == 1
    [hold] = loop.holding
    assert hold.step == 119 and hold.mode == TorqueCommand.MODE_HOLD
    stiffness = controller.supervisor.config.stiffness_n_m_per_rad
    np.testing.assert_array_equal(np.array(hold.torque), stiffness * (last.psi - last.theta))
    errors = [s for s in loop.diagnostics if s.level == DiagnosticStatus.ERROR]
    assert errors and "watchdog: no state" in errors[0].message
    assert helpers.diag_values(errors[0])["watchdog trips"] == "1"
    # meanwhile a lockstep plant held the holding command (one timeout); then states come back
    held_before = np.array(loop.torques[119].torque)
    loop.advance(np.array(hold.torque))
    torque = loop.step()
    for _ in range(10):
        loop.step()
    sup = controller.supervisor
    assert not sup.watchdog_tripped and sup.restarts["after watchdog"] == 1
    assert helpers.spin_until(ros.executor, lambda: loop.levels()[-1] == DiagnosticStatus.OK, 2.0)
    assert len(loop.holding) == 1 and all(np.all(np.isfinite(m.torque)) for m in loop.torque_log)
    jump = np.abs(torque - np.array(hold.torque)).max()
    print(f"\nwatchdog restart at step 121: torque step {jump:.3g} N m from the holding torque "
          f"(last controller torque before the stop: {np.abs(held_before).max():.3g} N m)")
    assert jump < 100.0


def test_watchdog_controller_warns_without_state_publisher(ros, helpers):
    controller, probe, loop = _controller_with_loop(ros, helpers, 0.15)
    for _ in range(5):
        loop.step()
    probe.destroy_publisher(loop.state_pub)  # the plant is gone (e.g. the run ended)
    helpers.spin_for(ros.executor, 0.3)
    assert controller.supervisor.watchdog_trips == 1 and loop.holding == []
    warn = [s for s in loop.diagnostics if "watchdog" in s.message]
    assert warn and warn[0].level == DiagnosticStatus.WARN and "no state publisher" in warn[0].message


def _plant_with_answerer(ros, helpers, params, duration_s):
    probe = ros.probe()  # the plant's controller here (pairing.controller_node)
    plant = ros.add(PlantNode(
        cli_args=helpers.params_file_args(),
        parameter_overrides=[Parameter("duration_s", value=duration_s),
                             Parameter("wait_for_subscribers", value=1),
                             Parameter("pairing.controller_node", value=probe.get_fully_qualified_name()),
                             *params],
        context=ros.context,
    ))
    pub = probe.create_publisher(TorqueCommand, topics.TORQUE, topics.LOOP_QOS)
    state = {"answer": True, "states": {}, "diag": []}

    def on_state(msg):
        state["states"][msg.step] = msg
        if state["answer"]:
            hold = plant._robot.K * (np.array(msg.psi) - np.array(msg.theta))
            pub.publish(conversions.torque_command_msg(msg.step, msg.header.stamp, hold))

    probe.create_subscription(FlexJointState, topics.STATE, on_state, topics.LOOP_QOS)

    def on_diag(msg):
        state["diag"].extend(s for s in msg.status if s.name == "flexjoint_plant")

    probe.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, on_diag, topics.DIAGNOSTICS_QOS)
    return plant, pub, state


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_watchdog_plant_trips_when_torques_stop_and_recovers(ros, helpers, mode):
    params = [Parameter("watchdog_timeout_s", value=0.15), Parameter("timeout_s", value=0.05),
              Parameter("mode", value=mode)]
    if mode == "realtime":
        params.append(Parameter("h_s", value=RT_H))
    # realtime: the run lasts its duration in wall time, longer than the pause
    duration_s = 0.2 if mode == "lockstep" else 0.8
    plant, _, state = _plant_with_answerer(ros, helpers, params, duration_s=duration_s)
    assert helpers.spin_until(ros.executor, lambda: plant.k >= 10, 10.0)
    state["answer"] = False
    misses_before, trips_before, diag_before = plant.misses, plant.watchdog_trips, len(state["diag"])
    helpers.spin_for(ros.executor, 0.4)
    assert plant.watchdog_tripped and plant.watchdog_trips == trips_before + 1
    paused_misses = plant.misses - misses_before
    state["answer"] = True
    ros.executor.spin_until_future_complete(plant.finished, timeout_sec=20.0)
    assert plant.finished.done() and not plant.failure
    assert helpers.spin_until(ros.executor, lambda: state["diag"][-1].message == "done", 5.0)
    levels = [s.level for s in state["diag"]]
    print(f"\n{mode}: paused 0.4 s: {paused_misses} misses, watchdog trips {plant.watchdog_trips}, "
          f"diagnostics levels {[int.from_bytes(lv, 'little') for lv in levels]}")
    # (trips_before is 0 unless this machine stalled the process beyond 0.15 s before the pause)
    assert levels[0] == DiagnosticStatus.OK
    paused = state["diag"][diag_before:]
    assert paused[0].level == DiagnosticStatus.ERROR and "watchdog" in paused[0].message
    assert paused[1].level == DiagnosticStatus.OK and paused[1].message == "running: torques are back"
    expected = 0.4 / (0.05 if mode == "lockstep" else RT_H)
    assert 0.5 * expected <= paused_misses <= 1.5 * expected + 2, paused_misses
    final = helpers.diag_values(state["diag"][-1])
    assert final["watchdog trips"] == str(plant.watchdog_trips) and state["diag"][-1].message == "done"


def test_watchdog_holding_command_is_held_by_plant(ros, helpers):
    """A holding command replaces the torque the plant holds (at its next timeout in lockstep); it answers no
    sample: the plant does not advance on it."""
    plant, pub, state = _plant_with_answerer(ros, helpers, [Parameter("timeout_s", value=0.1)],
                                             duration_s=0.03)
    assert helpers.spin_until(ros.executor, lambda: plant.k >= 5, 10.0)
    state["answer"] = False
    helpers.spin_for(ros.executor, 0.02)
    k = plant.k
    s = state["states"][k]
    hold = np.array([1.5, -2.0, 0.5]) + plant._robot.K * (np.array(s.psi) - np.array(s.theta))
    pub.publish(conversions.torque_command_msg(k, s.header.stamp, hold, holding=True))
    assert helpers.spin_until(ros.executor, lambda: plant.holding_commands == 1, 2.0)
    assert plant.k == k  # no advance on a holding command
    np.testing.assert_array_equal(plant._held_torque, hold)
    assert helpers.spin_until(ros.executor, lambda: k + 1 in state["states"], 2.0)  # the timeout: held
    state["answer"] = True
    setup = build_plant(load_params("ideal")["flexjoint_plant"])
    current = conversions.flexjoint_state_arrays(s)
    expected = setup.plant.step(PlantState(*current[:4], t_s=k * 0.001, step=k), hold)
    got = np.array(state["states"][k + 1].theta)
    np.testing.assert_allclose(got, expected.theta, rtol=1e-12, atol=1e-14)
    ros.executor.spin_until_future_complete(plant.finished, timeout_sec=10.0)
    # misses: sample k (held the holding command) and k + 1 (arrived while the answerer was off)
    assert plant.misses == 2 and plant.holding_commands == 1 and plant.ignored == 0


class _Relay:
    """Forwards /flexjoint/state to /relay/state, except while paused."""

    def __init__(self, node):
        self.paused = False
        self.forwarded = 0
        self.withheld: list[int] = []
        self._pub = node.create_publisher(FlexJointState, "/relay/state", topics.LOOP_QOS)
        node.create_subscription(FlexJointState, topics.STATE, self._on_state, topics.LOOP_QOS)

    def _on_state(self, msg):
        if self.paused:
            self.withheld.append(msg.step)
        else:
            self.forwarded += 1
            self._pub.publish(msg)


def test_watchdog_pause_state_flow_both_trip_then_restart(ros, helpers):
    """The state flow to the controller stops for 0.5 s mid-run (lockstep, timeout_s 0.05 s): the plant
    holds the last torque at each timeout and its watchdog (0.15 s) goes ERROR; the controller's watchdog
    (0.2 s) goes ERROR and sends one holding command, which the plant holds from then on; when the flow
    resumes the controller restarts bumplessly, both go back to OK, and the run completes."""
    args = helpers.params_file_args()
    duration = [Parameter("duration_s", value=DURATION_S)]
    relay = _Relay(ros.probe("fj_rel_relay"))
    collector = Collector(ros.probe("fj_rel_collector"), 0.001)
    ros.add(TrajectoryNode(cli_args=args, parameter_overrides=duration, context=ros.context))
    controller = ros.add(ControllerNode(cli_args=args + ["-r", f"{topics.STATE}:=/relay/state"],
                                        parameter_overrides=[Parameter("watchdog_timeout_s", value=0.2)],
                                        context=ros.context))
    assert helpers.spin_until(ros.executor, lambda: controller.controller is not None, 10.0)
    plant = ros.add(PlantNode(cli_args=args, parameter_overrides=duration + [
        Parameter("wait_for_subscribers", value=1), Parameter("timeout_s", value=0.05),
        Parameter("watchdog_timeout_s", value=0.15)], context=ros.context))
    assert helpers.spin_until(ros.executor, lambda: plant.k >= 120, 20.0)
    relay.paused = True
    helpers.spin_for(ros.executor, 0.5)
    relay.paused = False
    ros.executor.spin_until_future_complete(plant.finished, timeout_sec=30.0)
    assert plant.finished.done() and not plant.failure
    withheld = relay.withheld
    assert len(withheld) >= 5
    # one trip each (more only if this machine stalls the process beyond a watchdog timeout)
    sup = controller.supervisor
    assert sup.watchdog_trips >= 1 and sup.holding_commands == sup.watchdog_trips
    assert sup.restarts["after watchdog"] == sup.watchdog_trips and sup.errors == 0
    assert plant.watchdog_trips >= 1 and plant.holding_commands == controller.supervisor.holding_commands
    assert plant.misses >= len(withheld)
    assert helpers.spin_until(ros.executor, lambda: len(collector.joints) == plant.steps, 5.0)
    for name in ("flexjoint_plant", "flexjoint_controller"):
        levels = collector.levels(name)
        first_error = levels.index(DiagnosticStatus.ERROR)
        assert DiagnosticStatus.OK in levels[first_error + 1:], (name, levels)
    theta, theta_dot, lam = collector.arrays(plant.steps)
    ref = simulate("ideal", {"flexjoint_plant": {"duration_s": DURATION_S}})
    y = _y_of(theta, theta_dot, 0.001)
    resumed = withheld[-1] + 1
    restart_jump = np.abs(np.array(collector.torques[resumed].torque)
                          - np.array(collector.torques[withheld[0] - 1].torque)).max()
    end = slice(plant.steps - 20, plant.steps)
    ey_end = np.abs(y - ref.y_desired)[end].max()
    elam_after = np.abs(lam - ref.lambda_desired[:, 0])[resumed:].max()
    print(f"\nstates {withheld[0]}..{withheld[-1]} withheld: plant misses {plant.misses}, restart at "
          f"{resumed}, |y - y_d| over the last 20 samples {ey_end * 1e3:.3f} mm, "
          f"max |lambda - lambda_d| after the restart {elam_after:.3f} N, "
          f"torque step at the restart vs the last one before the pause {restart_jump:.3g} N m")
    assert np.all(np.isfinite(theta)) and ey_end < 0.02
