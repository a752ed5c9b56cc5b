"""Topic names and QoS of the flexjoint nodes, in one place.

The state/torque loop (and every per-sample topic the plant publishes) is RELIABLE with KEEP_LAST depth 100:
in lockstep no sample may be lost (a lost state or torque costs a `timeout_s` miss), and depth 100 lets a
slow subscriber such as the recorder lag up to 100 samples (0.1 s at h = 1 ms) without losing any.
VOLATILE: a late joiner does not get old samples (the plant waits for its subscribers before sample 0).

The desired trajectory is published once: RELIABLE, TRANSIENT_LOCAL, depth 1, so a controller started
later (or restarted) still receives it.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

CLOCK = "/clock"
STATE = "/flexjoint/state"
JOINT_STATES = "/joint_states"
CONTACT_WRENCH = "/flexjoint/contact_wrench"
TORQUE = "/flexjoint/torque"
CONTROLLER_STATE = "/flexjoint/controller_state"
TRAJECTORY = "/flexjoint/trajectory"
REFERENCE = "/flexjoint/reference"
DIAGNOSTICS = "/diagnostics"

LOOP_DEPTH = 100

LOOP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=LOOP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Per-sample topics: /clock, /flexjoint/state, /joint_states, /flexjoint/contact_wrench, /flexjoint/torque,
/flexjoint/controller_state, /flexjoint/reference."""

TRAJECTORY_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""/flexjoint/trajectory: latched."""

DIAGNOSTICS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""/diagnostics, as diagnostic_updater publishes it."""
