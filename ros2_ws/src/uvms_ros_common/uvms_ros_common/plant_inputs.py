"""Latest plant measurements for a controller node: validated on arrival, aged on use.

Shell code (rclpy message objects in, numpy out); the checks themselves are msg_conversions'. A bad
message is rejected and counted, never stored, so a controller can only ever compute from the last
good sample. ``snapshot(now)`` gives the samples with their age; whether they are fresh enough is the
controller core's decision (uvms_cbf_control.core), not this module's.
"""

from typing import NamedTuple

import numpy as np

from uvms_ros_common import msg_conversions as mc


class Snapshot(NamedTuple):
    """Inputs for one control tick."""

    q: np.ndarray  # (11,)
    zeta: np.ndarray  # (10,)
    wrench_S: np.ndarray  # (6,) in {S}
    stamps: dict  # {'odom', 'joints', 'wrench'} -> builtin_interfaces/Time of the samples
    state_age_s: float  # age of the oldest of the three samples at the tick, s
    wrench_sent_ns: int = (
        0  # system time (ns) the wrench sample was published (DDS source timestamp; 0 unknown)
    )


class PlantInputs:
    """Holds the newest valid odometry, joint state and F/T wrench with their header stamps (s)."""

    def __init__(self):
        self.vehicle = None  # (stamp_ns, p_I, quat_IB, nu_B)
        self.arm = None  # (stamp_ns, q_m, qdot_m)
        self.wrench = None  # (stamp_ns, wrench_S)
        self.wrench_sent_ns = 0  # the stored wrench's DDS source timestamp (system time, ns; 0 unknown)
        self.stamps = {}  # 'odom' / 'joints' / 'wrench' -> header.stamp of the stored sample
        self.rejected = {"odom": 0, "joint_states": 0, "wrench": 0}
        self.last_error = ""

    def _reject(self, key, exc):
        self.rejected[key] += 1
        self.last_error = f"{key}: {exc}"
        return self.last_error

    def on_odometry(self, msg):
        """Store a valid nav_msgs/Odometry; return an error string if rejected, else ''."""
        try:
            if msg.child_frame_id and msg.child_frame_id != mc.FRAME_BODY:
                raise mc.InputError(f"child_frame_id {msg.child_frame_id!r}, expected {mc.FRAME_BODY!r}")
            self.vehicle = (mc.stamp_to_ns(msg.header.stamp),) + mc.vehicle_from_odometry(msg)
        except mc.InputError as exc:
            return self._reject("odom", exc)
        self.stamps["odom"] = msg.header.stamp
        return ""

    def on_joint_state(self, msg):
        try:
            self.arm = (mc.stamp_to_ns(msg.header.stamp),) + mc.arm_from_joint_state(msg)
        except mc.InputError as exc:
            return self._reject("joint_states", exc)
        self.stamps["joints"] = msg.header.stamp
        return ""

    def on_wrench(self, msg, sent_ns=0):
        """Store a valid geometry_msgs/WrenchStamped; sent_ns: its publication time (system clock, ns), from
        the middleware's message info (source_timestamp), for the end-to-end latency; 0 if unknown."""
        try:
            if msg.header.frame_id and msg.header.frame_id != mc.FRAME_SENSOR:
                raise mc.InputError(f"frame_id {msg.header.frame_id!r}, expected {mc.FRAME_SENSOR!r}")
            self.wrench = (mc.stamp_to_ns(msg.header.stamp), mc.wrench_from_msg(msg))
        except mc.InputError as exc:
            return self._reject("wrench", exc)
        self.stamps["wrench"] = msg.header.stamp
        self.wrench_sent_ns = int(sent_ns or 0)
        return ""

    def missing(self):
        """Names of the inputs that have not yet delivered one valid sample."""
        return [
            name
            for name, v in (("odom", self.vehicle), ("joint_states", self.arm), ("wrench", self.wrench))
            if v is None
        ]

    def common_stamp_ns(self):
        """The stamp (int ns) shared by the newest odometry, joint state and wrench, else None."""
        if self.vehicle is None or self.arm is None or self.wrench is None:
            return None
        ns = self.vehicle[0]
        return ns if self.arm[0] == ns and self.wrench[0] == ns else None

    def snapshot(self, now_ns):
        """Snapshot of the newest samples at sim time now_ns (int ns), or None while an input is missing."""
        if self.vehicle is None or self.arm is None or self.wrench is None:
            return None
        age = mc.age_s(now_ns, min(self.vehicle[0], self.arm[0], self.wrench[0]))
        q = np.concatenate([self.vehicle[1], self.vehicle[2], self.arm[1]])
        zeta = np.concatenate([self.vehicle[3], self.arm[2]])
        return Snapshot(q, zeta, self.wrench[1], dict(self.stamps), float(age), self.wrench_sent_ns)
