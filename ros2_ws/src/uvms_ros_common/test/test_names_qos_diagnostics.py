"""Topic names (relative, resolved in a namespace), the sensor QoS decision and the diagnostics message
conversion of uvms_ros_common."""

import math

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.qos import ReliabilityPolicy

from uvms_ros_common import topics
from uvms_ros_common.diagnostic_levels import Diagnosis, Level
from uvms_ros_common.diagnostic_messages import to_array, to_status
from uvms_ros_common.sensor_qos import LOCKSTEP_DEPTH, SensorQoS, sensor_profile, sensor_reliability


def test_project_topics_are_relative_and_the_conventional_ones_global():
    relative = [t for t in topics.PROJECT_TOPICS if not t.startswith("/")]
    assert set(topics.PROJECT_TOPICS) - set(relative) == {topics.CLOCK, topics.DIAGNOSTICS}
    assert topics.READY == "ready" and all(not t.startswith("/") for t in topics.PLANT_TOPICS[1:])
    assert [topics.absolute(t) for t in (topics.TAU, topics.CLOCK, topics.DIAGNOSTICS)] == [
        "/uvms/tau",
        "/clock",
        "/diagnostics",
    ]
    assert topics.absolute(topics.WRENCH, "robot2") == "/robot2/wrench"
    assert topics.absolute(topics.WRENCH, "/a/b/") == "/a/b/wrench"
    assert topics.absolute(topics.WRENCH, "/") == "/wrench"


def test_namespaces_are_found_from_names_and_types():
    bag = {topics.absolute(t, ns): ty for ns in ("/a", "/b/c") for t, ty in topics.PROJECT_TOPICS.items()}
    assert topics.namespaces_of(bag) == ["/a", "/b/c"]
    only_a = {k: v for k, v in bag.items() if not k.startswith("/b/")}
    assert topics.namespaces_of(only_a) == ["/a"]
    # a topic of the right name but another type is not the project's
    assert topics.namespaces_of({"/x/tau": "std_msgs/msg/String", "/clock": "rosgraph_msgs/msg/Clock"}) == []


@pytest.mark.parametrize(
    "mode, compute_on_inputs, expected",
    [
        (SensorQoS.AUTO, True, ReliabilityPolicy.RELIABLE),  # lockstep: every message must arrive
        (SensorQoS.AUTO, False, ReliabilityPolicy.BEST_EFFORT),  # live graph: match any publisher
        (SensorQoS.RELIABLE, False, ReliabilityPolicy.RELIABLE),
        (SensorQoS.BEST_EFFORT, True, ReliabilityPolicy.BEST_EFFORT),
    ],
)
def test_sensor_reliability(mode, compute_on_inputs, expected):
    assert sensor_reliability(mode, compute_on_inputs) == expected
    profile = sensor_profile(mode, compute_on_inputs)
    # the newest sample only, except in lockstep, which needs every sample (LOCKSTEP_DEPTH)
    assert profile.reliability == expected and profile.depth == (LOCKSTEP_DEPTH if compute_on_inputs else 1)


def test_a_diagnosis_becomes_a_diagnostic_status():
    d = Diagnosis(
        Level.ERROR, "qp_failed", (("cycles", 3), ("slack", 0.125), ("age", math.inf), ("ok", False))
    )
    status = to_status(d, "/uvms/dynamic_cbf")
    assert status.level == DiagnosticStatus.ERROR and status.name == "/uvms/dynamic_cbf"
    assert status.message == "qp_failed"
    assert [(kv.key, kv.value) for kv in status.values] == [
        ("cycles", "3"),
        ("slack", "0.125"),
        ("age", "inf"),
        ("ok", "false"),
    ]
    assert [int.from_bytes(level, "little") for level in (DiagnosticStatus.OK, DiagnosticStatus.WARN)] == [
        Level.OK,
        Level.WARN,
    ]
    assert to_array(status_stamp(), [status]).status[0].name == "/uvms/dynamic_cbf"


def status_stamp():
    from builtin_interfaces.msg import Time

    return Time(sec=1, nanosec=2)


def test_the_applied_command_sources_equal_the_message_constants_and_bad_reports_are_rejected():
    from builtin_interfaces.msg import Time

    from uvms_msgs.msg import AppliedCommand
    from uvms_ros_common import msg_conversions as mc

    assert (AppliedCommand.SOURCE_COMMAND, AppliedCommand.SOURCE_SAFE, AppliedCommand.SOURCE_HELD) == (
        mc.APPLIED_SOURCE_COMMAND,
        mc.APPLIED_SOURCE_SAFE,
        mc.APPLIED_SOURCE_HELD,
    )
    msg = AppliedCommand()
    msg.header.stamp, msg.command_stamp, msg.acting_since = (
        Time(sec=2),
        Time(sec=1, nanosec=5),
        Time(sec=1, nanosec=9),
    )
    assert mc.applied_command_from_msg(msg) == (2_000_000_000, 1_000_000_005, 1_000_000_009, False)
    msg.source = AppliedCommand.SOURCE_HELD
    assert mc.applied_command_from_msg(msg) == (2_000_000_000, None, 1_000_000_009, True)
    msg.source = 7
    with pytest.raises(mc.InputError, match="source 7"):
        mc.applied_command_from_msg(msg)
    msg.source, msg.acting_since = AppliedCommand.SOURCE_SAFE, Time(sec=3)
    with pytest.raises(mc.InputError, match="after the report"):
        mc.applied_command_from_msg(msg)
