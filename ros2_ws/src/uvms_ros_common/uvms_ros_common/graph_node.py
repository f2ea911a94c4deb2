"""GraphNode: the rclpy Node every node of the project derives from (shell code, no control math).

It differs from rclpy.node.Node in one default: publishers and subscriptions are created WITHOUT rclpy's
default QoS event handlers (the "incompatible QoS" and "incompatible type" log lines), unless a caller
passes its own ``event_callbacks``. Each default handler is a waitable that rclpy's SingleThreadedExecutor
adds to, and checks in, a wait set it rebuilds in Python on every wake-up; the graph's nodes wake up
about 500 times a second, the recorder with some 20 subscriptions. Measured on the 2-core machine
(paper scenario, 20 s paced, `run_graph`'s CPU line, two runs each): 167 % and 171 % of one core with the
handlers, 143 % and 135 % without, the recorder from 37 % to 26 % (docs/performance.md).

What is given up: rclpy's one-line warning when a peer's QoS is incompatible with ours. The project's
QoS choices are made in one place (uvms_ros_common.sensor_qos, the nodes' profiles) and the recorder
reports topics it receives nothing on; `ros2 topic info -v` shows both ends' QoS.
"""

from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node


class GraphNode(Node):
    """rclpy Node whose publishers and subscriptions carry no default QoS event handlers."""

    def create_publisher(self, msg_type, topic, qos_profile, *, event_callbacks=None, **kwargs):
        if event_callbacks is None:
            event_callbacks = PublisherEventCallbacks(use_default_callbacks=False)
        return super().create_publisher(
            msg_type, topic, qos_profile, event_callbacks=event_callbacks, **kwargs
        )

    def create_subscription(self, msg_type, topic, callback, qos_profile, *, event_callbacks=None, **kwargs):
        if event_callbacks is None:
            event_callbacks = SubscriptionEventCallbacks(use_default_callbacks=False)
        return super().create_subscription(
            msg_type, topic, callback, qos_profile, event_callbacks=event_callbacks, **kwargs
        )
