"""The recorder's diagnosis (uvms_bringup.recorder_diagnostics): each condition gives its level."""

import dataclasses

from uvms_bringup.recorder_diagnostics import Condition, RecorderWindow, diagnose_recorder
from uvms_ros_common.diagnostic_levels import Level

RECORDING = RecorderWindow(
    window_s=2.0,
    received_in_window=3000,
    written_total=9000,
    not_written_total=0,
    topics_recorded=11,
    topics_pending=0,
)


def diagnose(**changes):
    return diagnose_recorder(dataclasses.replace(RECORDING, **changes))


def test_recording_is_ok_with_the_message_rate():
    d = diagnose()
    assert d.level is Level.OK and dict(d.values)["message_rate_hz"] == 1500.0


def test_messages_not_written_are_an_error():
    d = diagnose(not_written_total=2)
    assert d.level is Level.ERROR and d.conditions == (Condition.NOT_WRITTEN,)


def test_pending_topics_and_silence_are_warnings():
    assert diagnose(topics_pending=1).conditions == (Condition.TOPICS_PENDING,)
    d = diagnose(received_in_window=0)
    assert d.level is Level.WARN and d.conditions == (Condition.NOTHING_RECEIVED,)
