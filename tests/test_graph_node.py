"""GraphNode creates its endpoints without rclpy's default QoS event handlers (the executor's wait set
then holds no waitable per endpoint), and keeps a handler a caller asks for."""

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import String

from uvms_ros_common.graph_node import GraphNode


def endpoint_waitables(node_class, domain):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        node = node_class("graph_node_test", context=context, start_parameter_services=False)
        before = len(list(node.waitables))
        node.create_publisher(String, "a", QoSProfile(depth=1))
        node.create_subscription(String, "a", lambda _: None, QoSProfile(depth=1))
        asked = node.create_subscription(
            String, "b", lambda _: None, 1, event_callbacks=SubscriptionEventCallbacks(incompatible_qos=print)
        )
        count = len(list(node.waitables)) - before
        node.destroy_node()
        return count, len(asked.event_handlers)
    finally:
        rclpy.shutdown(context=context)


def test_graph_node_endpoints_carry_no_default_event_handlers(ros_domain):
    plain, _ = endpoint_waitables(Node, ros_domain)
    lean, asked = endpoint_waitables(GraphNode, ros_domain)
    assert plain >= 3  # rclpy's defaults: at least one handler per endpoint (the check can fail)
    assert asked >= 1  # a handler the caller asks for is kept
    assert lean == asked  # ... and it is the only one
