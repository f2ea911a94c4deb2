"""Feed a controller node its plant inputs from outside the graph, the wrench on a BEST-EFFORT publisher
(as a sensor driver would), and count the controller's statuses computed from those wrench samples.

    python sensor_publisher.py SECONDS
Once the controller's status publisher is discovered, publishes odometry and joint states (reliable) and
the F/T wrench (best effort) of the paper scenario's initial state at 50 Hz for SECONDS, stamped with the
wall clock, in the /uvms namespace. Prints JSON:
{"published": n, "statuses": kinematic statuses received, "matched": statuses whose wrench_stamp is one
of ours, "wrench_subscriptions": subscriptions matched to the best-effort wrench publisher}.
"""

import json
import sys
import time

import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from uvms_msgs.msg import KinematicStatus
from uvms_ros_common import msg_conversions as mc
from uvms_scenario.assembly import assemble
from uvms_scenario.scenario import load_scenario


def main(seconds):
    q0 = assemble(load_scenario("paper")).q0
    rclpy.init()
    node = rclpy.create_node("sensor_driver", namespace="/uvms")
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    odom_pub = node.create_publisher(Odometry, "odom", reliable)
    joints_pub = node.create_publisher(JointState, "joint_states", reliable)
    wrench_pub = node.create_publisher(WrenchStamped, "wrench", best_effort)
    sent, seen = set(), {"statuses": 0, "matched": 0}

    def on_status(msg):
        seen["statuses"] += 1
        seen["matched"] += mc.stamp_to_ns(msg.wrench_stamp) in sent

    node.create_subscription(KinematicStatus, "kinematic_status", on_status, reliable)
    # the SECONDS of feeding start once the controller is up (its status publisher is discovered), however
    # long its start-up took on a busy machine
    up_by = time.monotonic() + 120.0
    while node.count_publishers("kinematic_status") == 0 and time.monotonic() < up_by:
        rclpy.spin_once(node, timeout_sec=0.1)
    if node.count_publishers("kinematic_status") == 0:
        print("the controller never came up", file=sys.stderr)
        return 1
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        stamp = node.get_clock().now().to_msg()
        odom = Odometry()
        odom.header.stamp, odom.header.frame_id, odom.child_frame_id = stamp, mc.FRAME_WORLD, mc.FRAME_BODY
        p, o = odom.pose.pose.position, odom.pose.pose.orientation
        p.x, p.y, p.z = (float(v) for v in q0[0:3])
        o.x, o.y, o.z, o.w = (float(v) for v in q0[3:7])
        joints = JointState()
        joints.header.stamp, joints.header.frame_id = stamp, mc.FRAME_BODY
        joints.name = list(mc.JOINT_NAMES)
        joints.position = [float(v) for v in q0[7:11]]
        joints.velocity = [0.0] * 4
        joints.effort = [0.0] * 4
        wrench = WrenchStamped()
        wrench.header.stamp, wrench.header.frame_id = stamp, mc.FRAME_SENSOR
        odom_pub.publish(odom)
        joints_pub.publish(joints)
        wrench_pub.publish(wrench)
        sent.add(mc.stamp_to_ns(stamp))
        end = time.monotonic() + 0.02
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=max(0.0, end - time.monotonic()))
    seen.update(published=len(sent), wrench_subscriptions=wrench_pub.get_subscription_count())
    print(json.dumps(seen), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(float(sys.argv[1])))
