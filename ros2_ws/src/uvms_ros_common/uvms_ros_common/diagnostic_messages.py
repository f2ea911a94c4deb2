"""A node's diagnosis (uvms_ros_common.diagnostic_levels) as diagnostic_msgs messages."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from .diagnostic_levels import Diagnosis, format_value


def to_status(diagnosis: Diagnosis, name: str, hardware_id: str = "") -> DiagnosticStatus:
    return DiagnosticStatus(
        level=bytes([int(diagnosis.level)]),
        name=name,
        message=diagnosis.message,
        hardware_id=hardware_id,
        values=[KeyValue(key=k, value=format_value(v)) for k, v in diagnosis.values],
    )


def to_array(stamp, statuses) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = list(statuses)
    return msg
