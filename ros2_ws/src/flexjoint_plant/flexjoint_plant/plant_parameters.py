"""Parameters of the plant node beyond flexjoint_core.parameters.PLANT (ROS-shell concerns the in-process
simulation does not read, so they are not in the scenario files)."""

from __future__ import annotations

from flexjoint_core.parameters import ParamSpec

PLANT_NODE = (
    ParamSpec(
        "watchdog_timeout_s",
        1.0,
        "no torque answering a sample for this long [s]: ERROR on /diagnostics until one arrives (the plant "
        "holds the last torque meanwhile, as on every miss)",
        lo=0.0,
        lo_open=True,
        hi=3600.0,
    ),
    ParamSpec(
        "fault.drop_state_probability",
        0.0,
        "test/demo aid (fault injection): probability that a sample's /flexjoint/state is not published "
        "(the sample's other topics are); seeded by fault.seed",
        lo=0.0,
        hi=1.0,
    ),
    ParamSpec("fault.seed", 0, "test/demo aid: seed of the fault injection's generator", lo=0, hi=2**31 - 1),
    ParamSpec(
        "fault.drop_torque_probability",
        0.0,
        "test/demo aid (fault injection): probability that an accepted torque answer is lost on arrival "
        "(the plant holds the last torque: a miss); seeded by fault.seed",
        lo=0.0,
        hi=1.0,
    ),
    ParamSpec(
        "fault.torque_delay_samples",
        0,
        "test/demo aid (fault injection, mode realtime only): torque answers take effect this many sample "
        "periods after they arrive",
        lo=0,
        hi=10_000,
    ),
    ParamSpec(
        "pairing.controller_node",
        "/flexjoint_controller",
        "fully qualified name of the node whose torque publisher may drive the plant; the plant binds to the "
        "first of its publishers it accepts a command from (commands of any other publisher are refused)",
    ),
    ParamSpec(
        "pairing.wait_for_state_subscription",
        True,
        "with wait_for_subscribers >= 1, sample 0 also waits until the graph names a subscription of "
        "pairing.controller_node on /flexjoint/state (false: the controller gets the states through a relay "
        "or a remapped topic)",
    ),
    ParamSpec(
        "actuator.torque_limit_nm",
        [600.0],
        "the drive's torque limit, one value or one per joint [N m]: a command beyond it is clipped to it "
        "and counted (the paper's example peaks at 293 N m)",
        lo=0.0,
        lo_open=True,
    ),
    ParamSpec(
        "end_ack_timeout_s",
        0.1,
        "at the end, wait at most this long [s] for every subscriber to acknowledge the last samples (a "
        "recorder behind by more loses the run's last samples; acknowledgements come with the writers' "
        "heartbeat: every 3 s by default in Fast DDS, 0.1 s in scripts/two_hosts.sh's profile; it sets 5 s)",
        lo=0.0,
        hi=60.0,
    ),
    ParamSpec(
        "wait_for_recorder",
        "",
        "name of a recorder node (e.g. flexjoint_recorder) that must subscribe to, and have matched, "
        "every topic the plant publishes before sample 0, so that its bag starts at sample 0; empty: none",
    ),
    ParamSpec(
        "start_timeout_s",
        60.0,
        "give up (FAILED, exit status 1) if the start conditions do not hold within this time [s]",
        lo=0.0,
        lo_open=True,
        hi=3600.0,
    ),
    ParamSpec(
        "lockstep_pace",
        0.0,
        "lockstep: simulated seconds per second of wall time, e.g. 1 real time, 0.1 ten times slower "
        "(sample k is published no earlier than k h / pace after sample 0, for a live view); 0: as fast as "
        "the loop runs",
        lo=0.0,
        hi=1000.0,
    ),
)
"""Parameters of the plant node beyond flexjoint_core.parameters.PLANT."""
