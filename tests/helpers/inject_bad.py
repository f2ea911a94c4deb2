"""Publish malformed messages into a running graph (NaN, Inf, wrong sizes, wrong frames, bad
quaternions) on every input topic of every node, for the robustness test.

    python inject_bad.py SECONDS
It prints "ready" once its imports are done and its endpoints exist (the test starts the graph then, so
the injector's start-up costs no CPU while the graph runs), waits until it has seen
100 tau messages from the controller (1 s of control), then injects for SECONDS.
Every injected message carries header.frame_id 'injected' where it has a header, except where the
frame itself is the defect, so the test can tell injected samples from the graph's own in the bag.
"""

import math
import sys
import time

import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from uvms_msgs.msg import GeneralizedForce, ReferenceVelocity

NAN, INF = float("nan"), float("inf")


def bad_messages():
    out = []
    for tau in ([NAN] * 10, [1.0] * 9, [0.0] * 5 + [INF] + [0.0] * 4, []):
        m = GeneralizedForce()
        m.header.frame_id = "injected"
        m.tau = tau
        out.append(("/uvms/tau", m))
    for pos, quat in (
        ((NAN, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 2.0)),
        ((0.0, INF, 0.0), (0.0, 0.0, 0.0, 1.0)),
    ):
        m = Odometry()
        m.header.frame_id = "injected"
        m.child_frame_id = "base_link_frd"
        p, o = m.pose.pose.position, m.pose.pose.orientation
        p.x, p.y, p.z = pos
        o.x, o.y, o.z, o.w = quat
        out.append(("/uvms/odom", m))
    for names, pos in (
        (["joint_1", "joint_2", "joint_3"], [0.0, 0.0, 0.0]),
        (["joint_1", "joint_2", "joint_3", "joint_4"], [0.0, NAN, 0.0, 0.0]),
        (["joint_1", "joint_2", "joint_3", "joint_4"], [0.0, 0.0]),
    ):
        m = JointState()
        m.header.frame_id = "injected"
        m.name = names
        m.position = pos
        m.velocity = [0.0] * len(pos)
        out.append(("/uvms/joint_states", m))
    for frame, force in (
        ("ft_sensor", (NAN, 0.0, 0.0)),
        ("injected", (1.0, 0.0, 0.0)),
        ("ft_sensor", (0.0, -INF, 0.0)),
    ):
        m = WrenchStamped()
        m.header.frame_id = frame
        m.wrench.force.x, m.wrench.force.y, m.wrench.force.z = force
        out.append(("/uvms/wrench", m))
    for zr, zrd in (([0.0] * 7, [0.0] * 10), ([NAN] * 10, [0.0] * 10), ([0.0] * 10, [INF] * 10)):
        m = ReferenceVelocity()
        m.header.frame_id = "injected"
        m.zeta_r = zr
        m.zeta_r_dot = zrd
        out.append(("/uvms/zeta_r", m))
    return out


def main(seconds):
    rclpy.init()
    node = rclpy.create_node("bad_input_injector")
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    msgs = bad_messages()
    pubs = {}
    for topic, msg in msgs:
        pubs.setdefault(topic, node.create_publisher(type(msg), topic, qos))
    seen = [0]
    trigger = node.create_subscription(
        GeneralizedForce,
        "/uvms/tau",
        lambda m: seen.__setitem__(0, seen[0] + (m.header.frame_id != "injected")),
        qos,
    )
    print("ready", flush=True)  # imports done, endpoints created: the test starts the graph now
    wait_until = time.monotonic() + 120.0
    while seen[0] < 100 and time.monotonic() < wait_until:
        rclpy.spin_once(node, timeout_sec=0.1)
    if seen[0] < 100:
        print("no controller output seen; nothing injected", file=sys.stderr)
        return 1
    node.destroy_subscription(trigger)
    sent = 0
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        for topic, msg in msgs:
            pubs[topic].publish(msg)
            sent += 1
        time.sleep(0.1)  # each bad message at about 10 Hz
    print(f"sent {sent} bad messages", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if not math.isnan(sent) else 1


if __name__ == "__main__":
    sys.exit(main(float(sys.argv[1])))
