"""Message <-> array conversions shared by the nodes, replay and offline regression.

No rclpy import: the functions only read and write attributes, so they work on rclpy message objects
and on the objects rosbags deserialises from a recording alike. Every function validates what it
reads (finite, right size) and raises InputError with a message naming the field; callers in the
nodes turn that into a throttled log and a flag in their status, never into a crash.

Conventions (docs/core-api.md): q = [p_I (3); quat_IB x,y,z,w (4); q_m (4)],
zeta = [nu_B (6); qdot_m (4)], tau = [F_B (3); M_B (3); tau_m (4)].
"""

import math
import struct

import numpy as np

from uvms_model import frames

# frame and joint names: defined once in uvms_model.frames (the URDF uses the same)
FRAME_WORLD = frames.FRAME_WORLD  # inertial frame {I}, z down (Fossen / NED)
FRAME_BODY = frames.FRAME_BODY  # vehicle body frame {B}: x forward, y right, z down
FRAME_SENSOR = frames.FRAME_SENSOR  # force/torque sensor frame {S}
FRAME_TOOL = frames.FRAME_TOOL  # end-effector frame {E}
JOINT_NAMES = frames.JOINT_NAMES
VEHICLE_DOF_NAMES = ("surge", "sway", "heave", "roll_rate", "pitch_rate", "yaw_rate")
ZETA_NAMES = VEHICLE_DOF_NAMES + JOINT_NAMES
TAU_NAMES = ("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z") + JOINT_NAMES
N_DOF = 10


class InputError(ValueError):
    """An incoming message cannot be used (non-finite, wrong size, unknown names)."""


def checked_vector(values, size, name):
    """Return ``values`` as a float64 array of shape (size,), or raise InputError."""
    try:
        arr = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: not a numeric array ({exc})") from None
    if arr.shape != (size,):
        raise InputError(f"{name}: expected {size} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: contains NaN or Inf")
    return arr


def stamp_to_ns(stamp):
    """builtin_interfaces/Time -> int nanoseconds (exact)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def set_stamp(stamp, ns):
    """Write int nanoseconds into a builtin_interfaces/Time field in place."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


# uvms_msgs/AppliedCommand source values (the message's SOURCE_* constants; a test checks them)
APPLIED_SOURCE_COMMAND, APPLIED_SOURCE_SAFE, APPLIED_SOURCE_HELD = 0, 1, 2


def applied_command_from_msg(msg):
    """uvms_msgs/AppliedCommand -> (report_ns, command_ns or None, since_ns, held); raises InputError on an
    unknown source or an acting_since after the report."""
    source = int(msg.source)
    if source not in (APPLIED_SOURCE_COMMAND, APPLIED_SOURCE_SAFE, APPLIED_SOURCE_HELD):
        raise InputError(f"source {source} is not one of SOURCE_COMMAND, SOURCE_SAFE, SOURCE_HELD")
    report_ns, since_ns = stamp_to_ns(msg.header.stamp), stamp_to_ns(msg.acting_since)
    if since_ns > report_ns:
        raise InputError(f"acting_since {since_ns} ns is after the report's stamp {report_ns} ns")
    command_ns = stamp_to_ns(msg.command_stamp) if source == APPLIED_SOURCE_COMMAND else None
    return report_ns, command_ns, since_ns, source == APPLIED_SOURCE_HELD


def age_s(now_ns, stamp_ns):
    """Age in s of a sample stamped stamp_ns at time now_ns, both int ns: computed from the integer
    difference, so a node and an offline replay of its recording get the same float."""
    return (int(now_ns) - int(stamp_ns)) * 1e-9


def e2e_latency_s(sent_ns, published_ns):
    """Wall s from the publication of an input sample (sent_ns: its DDS source timestamp, taken by the
    publisher's middleware on the system clock) to the publication of the output computed from it
    (published_ns, the same system clock, read just before publishing): causal, so never negative while the
    system clock is not stepped. NaN if the middleware gave no source timestamp (sent_ns 0)."""
    if not sent_ns:
        return math.nan
    return (int(published_ns) - int(sent_ns)) * 1e-9


def leading_stamp_ns(cdr: bytes) -> int:
    """The time (ns) a serialized message starts with: rosgraph_msgs/Clock's clock, or the header stamp of a
    message whose first field is a std_msgs/Header (nav_msgs/Odometry, sensor_msgs/JointState, ...). CDR: a
    4-byte encapsulation header, then builtin_interfaces/Time {int32 sec, uint32 nanosec} in the byte order
    the header names. Lets a raw subscription decide from the stamp whether to deserialize at all."""
    if len(cdr) < 12:
        raise InputError(f"serialized message of {len(cdr)} bytes holds no stamp")
    order = "<" if cdr[1] & 1 else ">"
    sec, nanosec = struct.unpack_from(order + "iI", cdr, 4)
    return sec * 1_000_000_000 + nanosec


def stamp_to_sec(stamp):
    """builtin_interfaces/Time -> float seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def sec_to_stamp_fields(t):
    """float seconds (>= 0) -> (sec, nanosec) for builtin_interfaces/Time."""
    if not math.isfinite(t) or t < 0.0:
        raise InputError(f"time {t} is not a finite non-negative number")
    sec = int(math.floor(t))
    nanosec = int(round((t - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return sec, nanosec


def vehicle_from_odometry(odom):
    """nav_msgs/Odometry -> (p_I (3,), quat_IB xyzw (4,), nu_B (6,)); validates frames and values."""
    p = odom.pose.pose.position
    o = odom.pose.pose.orientation
    lin = odom.twist.twist.linear
    ang = odom.twist.twist.angular
    p_I = checked_vector([p.x, p.y, p.z], 3, "odometry.pose.position")
    quat_IB = checked_vector([o.x, o.y, o.z, o.w], 4, "odometry.pose.orientation")
    norm = float(np.linalg.norm(quat_IB))
    if abs(norm - 1.0) > 1e-3:
        raise InputError(f"odometry.pose.orientation: not a unit quaternion (norm {norm:.6f})")
    nu_B = checked_vector([lin.x, lin.y, lin.z, ang.x, ang.y, ang.z], 6, "odometry.twist")
    return p_I, quat_IB / norm, nu_B


def arm_from_joint_state(joint_state, joint_names=JOINT_NAMES):
    """sensor_msgs/JointState -> (q_m (4,), qdot_m (4,)) in the order of joint_names."""
    names = list(joint_state.name)
    missing = [n for n in joint_names if n not in names]
    if missing:
        raise InputError(f"joint_states: missing joints {missing} (got {names})")
    position = list(joint_state.position)
    velocity = list(joint_state.velocity)
    if len(position) != len(names) or len(velocity) != len(names):
        raise InputError(
            f"joint_states: {len(names)} names but {len(position)} positions and {len(velocity)} velocities"
        )
    idx = [names.index(n) for n in joint_names]
    q_m = checked_vector([position[i] for i in idx], len(joint_names), "joint_states.position")
    qdot_m = checked_vector([velocity[i] for i in idx], len(joint_names), "joint_states.velocity")
    return q_m, qdot_m


def state_from_messages(odom, joint_state, joint_names=JOINT_NAMES):
    """Odometry + JointState -> (q (11,), zeta (10,))."""
    p_I, quat_IB, nu_B = vehicle_from_odometry(odom)
    q_m, qdot_m = arm_from_joint_state(joint_state, joint_names)
    return np.concatenate([p_I, quat_IB, q_m]), np.concatenate([nu_B, qdot_m])


def wrench_from_msg(wrench_stamped):
    """geometry_msgs/WrenchStamped -> wrench (6,) = [force N; torque N m] in the message's frame."""
    f = wrench_stamped.wrench.force
    m = wrench_stamped.wrench.torque
    return checked_vector([f.x, f.y, f.z, m.x, m.y, m.z], 6, "wrench")


def fill_wrench(wrench_stamped, wrench):
    """Write a (6,) array into a geometry_msgs/WrenchStamped's wrench field."""
    f, m = wrench_stamped.wrench.force, wrench_stamped.wrench.torque
    f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in wrench)


def vector_field(values, size, name):
    """A variable-length float64[] message field -> validated (size,) array."""
    return checked_vector(list(values), size, name)
