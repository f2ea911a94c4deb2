"""QoS of the controllers' sensor subscriptions (joint states, odometry, wrench), decided from the
``sensor_qos`` parameter (pure).

A best-effort subscription matches both reliable and best-effort publishers (a reliable one matches
only reliable publishers), so a live graph takes sensors from any driver. Lockstep relies on every
message arriving (the simulator waits for the tau computed from each period's state), so it keeps
reliable delivery: ``auto`` (the default) is reliable when the node computes on its inputs
(compute_on_inputs, the lockstep graph) and best effort otherwise.
"""

import enum

from rclpy.qos import QoSProfile, ReliabilityPolicy


class SensorQoS(enum.Enum):
    AUTO = "auto"
    RELIABLE = "reliable"
    BEST_EFFORT = "best_effort"


CHOICES = tuple(m.value for m in SensorQoS)


def sensor_reliability(mode: SensorQoS, compute_on_inputs: bool) -> ReliabilityPolicy:
    if mode is SensorQoS.RELIABLE or (mode is SensorQoS.AUTO and compute_on_inputs):
        return ReliabilityPolicy.RELIABLE
    return ReliabilityPolicy.BEST_EFFORT


# Lockstep (compute_on_inputs) computes once per input stamp and so needs every valid sample: with depth 1
# a malformed sample arriving after the period's valid one displaced it before the callback took it, and the
# simulator waited out lockstep_timeout (tests/test_graph_faults.py). The lockstep simulator publishes one
# state per period and waits, so there is no backlog; LOCKSTEP_DEPTH bounds one if it runs without.
LOCKSTEP_DEPTH = 10


def sensor_profile(mode: SensorQoS, compute_on_inputs: bool) -> QoSProfile:
    """Keep only the newest sample (a controller descheduled for a moment computes from the latest state
    instead of working through a backlog), with the reliability above; in lockstep every sample
    (LOCKSTEP_DEPTH)."""
    depth = LOCKSTEP_DEPTH if compute_on_inputs else 1
    return QoSProfile(depth=depth, reliability=sensor_reliability(mode, compute_on_inputs))
