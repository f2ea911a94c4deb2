"""Wait until a running graph's sim time reaches a given time, from its /clock (not from the wall clock).

    python sim_clock.py T_S [CLOCK_TOPIC]
Subscribes to CLOCK_TOPIC (default /clock; best effort, so it matches any publisher), prints
"sim time S" (the first clock value >= T_S, in seconds) and exits 0 once it has seen it. Started by
graph_harness.wait_for_sim_time, which bounds the wait and kills it on timeout."""

import sys

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock


def main(target_s, topic="/clock"):
    rclpy.init()
    node = rclpy.create_node("sim_clock_waiter")
    seen = []

    def on_clock(msg):
        t = msg.clock.sec + 1e-9 * msg.clock.nanosec
        if t >= target_s and not seen:
            seen.append(t)

    node.create_subscription(
        Clock, topic, on_clock, QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    )
    try:
        while not seen:
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        return 1
    print(f"sim time {seen[0]:.9f}", flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(float(sys.argv[1]), *sys.argv[2:]))
