"""Topic names and QoS of the flexjoint nodes, in one place.

Every per-sample topic and /diagnostics is PUBLISHED with RECORDED_QOS: RELIABLE, KEEP_ALL, VOLATILE. DDS
keeps each message until every reliable reader acknowledged it, so none is lost to a slow reader: a
KEEP_LAST reader acknowledges on receipt, and the KEEP_ALL recorder holds the publishers up when it falls
behind (back-pressure, publishing.BackPressurePublisher). The nodes SUBSCRIBE to the loop with LOOP_QOS:
RELIABLE, KEEP_LAST depth 100 (in lockstep no sample may be lost: a lost state or torque costs a `timeout_s`
miss; they take each message at once). VOLATILE: a late joiner does not get old samples (the plant waits for
its subscribers before sample 0).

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

RECORDED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Publishers of every recorded per-sample topic and /diagnostics (publishing.BackPressurePublisher)."""

LOOP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=LOOP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Subscriptions to the per-sample topics: /clock, /flexjoint/state, /joint_states, /flexjoint/contact_wrench,
/flexjoint/torque, /flexjoint/controller_state, /flexjoint/reference."""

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
"""Subscriptions to /diagnostics, as diagnostic_updater publishes it (ours publish with RECORDED_QOS)."""
