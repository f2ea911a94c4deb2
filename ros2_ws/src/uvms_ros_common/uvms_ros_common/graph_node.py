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

Polled subscriptions (``create_polled_subscription``, taken by ``poll``): the executor does not wait on
them, so a message arriving does not wake the node; the node takes what has arrived when it needs it. The
recorder does (every 50 ms): it woke for each of the graph's ~1,300 messages a second, with ~20
subscriptions in its wait set; polled, it takes half the CPU (docs/performance.md). LeanExecutor honours
``polled_subscriptions``; rclpy's own executors (and LeanExecutor's fallback path) call the callbacks on
arrival instead, which changes when they run, not what they receive.
"""

from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node

from uvms_ros_common.subscription_calls import call_with_taken


class GraphNode(Node):
    """rclpy Node whose publishers and subscriptions carry no default QoS event handlers, and which may hold
    polled subscriptions (module docstring)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.polled_subscriptions = []  # subscriptions no executor of the project waits on (poll takes them)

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

    def create_polled_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        """A subscription the LeanExecutor does not wait on: its messages queue (up to the QoS depth) until
        ``poll`` takes them and calls ``callback`` with each, in arrival order."""
        sub = self.create_subscription(msg_type, topic, callback, qos_profile, **kwargs)
        self.polled_subscriptions.append(sub)
        return sub

    def destroy_subscription(self, subscription):
        if subscription in self.polled_subscriptions:
            self.polled_subscriptions.remove(subscription)
        return super().destroy_subscription(subscription)

    def poll(self, subscriptions=None) -> int:
        """Take every message waiting in the polled subscriptions (or the given ones) and call each one's
        callback with it, subscription by subscription, oldest first; the number of messages taken."""
        taken_total = 0
        for sub in self.polled_subscriptions if subscriptions is None else subscriptions:
            while True:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is None:
                    break
                taken_total += 1
                call_with_taken(sub, taken)
        return taken_total
