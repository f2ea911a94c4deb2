"""LeanExecutor (uvms_ros_common.lean_executor) runs what the project's nodes need as rclpy's
SingleThreadedExecutor does: subscriptions with and without message info, timers on the steady clock
and on sim time (/clock), parameter services answered to another process's client, a stop future set
from a callback, exceptions out of a callback; and it hands a wake-up with a client to rclpy's path."""

import threading
import time

import pytest
import rclpy
from rcl_interfaces.srv import GetParameters
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_service import ParameterService
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import String

from uvms_ros_common.graph_node import GraphNode
from uvms_ros_common.lean_executor import LeanExecutor
from uvms_ros_common.subscription_calls import takes_message_info


@pytest.fixture
def context(ros_domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    yield ctx
    rclpy.shutdown(context=ctx)


def test_callback_kinds_are_told_apart_as_rclpy_does():
    assert not takes_message_info(lambda m: None)
    assert takes_message_info(lambda m, info: None)
    assert not takes_message_info(lambda m, info=None: None)  # callable with the message alone


def test_lean_executor_runs_subscriptions_timers_sim_time_and_stops_on_the_future(context):
    node = GraphNode(
        "lean",
        context=context,
        start_parameter_services=False,
        parameter_overrides=[Parameter("use_sim_time", value=True)],
    )
    got = {"plain": 0, "info": [], "steady": 0, "sim": []}
    pub = node.create_publisher(String, "x", 10)
    clock_pub = node.create_publisher(ClockMsg, "/clock", 10)
    node.create_subscription(String, "x", lambda m: got.__setitem__("plain", got["plain"] + 1), 10)
    node.create_subscription(String, "x", lambda m, info: got["info"].append(info), 10)
    node.create_timer(
        0.01,
        lambda: got.__setitem__("steady", got["steady"] + 1),
        clock=Clock(clock_type=ClockType.STEADY_TIME),
    )
    node.create_timer(0.1, lambda: got["sim"].append(node.get_clock().now().nanoseconds))  # sim time
    stop = Future()
    sim_ns = [0]

    drives = [0]

    def drive():  # 20 ms of wall per 100 ms of sim time; stop after 1 s of sim time
        drives[0] += 1
        pub.publish(String(data="a"))
        sim_ns[0] += 100_000_000
        clock_pub.publish(ClockMsg(clock=rclpy.time.Time(nanoseconds=sim_ns[0]).to_msg()))
        if sim_ns[0] > 1_050_000_000:
            stop.set_result(True)

    node.create_timer(0.02, drive, clock=Clock(clock_type=ClockType.STEADY_TIME))
    executor = LeanExecutor(context=context)
    executor.add_node(node)
    executor.spin_until_future_complete(stop, timeout_sec=120.0)  # a bound for a hang, not a speed check
    assert stop.done()
    assert got["plain"] >= 8 and len(got["info"]) == got["plain"]  # every message, to both callbacks
    assert all(i["source_timestamp"] > 0 for i in got["info"])
    # the 10 ms steady timer ran beside the 20 ms one (twice as often when nothing is late; a late executor
    # skips missed periods of both alike): a ratio within the run, whatever the machine's load
    assert got["steady"] >= 0.5 * drives[0], (got["steady"], drives[0])
    # the sim-time timer fired on /clock: its ticks are sim times, 100 ms apart
    assert len(got["sim"]) >= 8 and all(t % 100_000_000 == 0 for t in got["sim"])
    assert executor.fallbacks == 0
    node.destroy_node()


def test_lean_executor_answers_parameter_services_and_propagates_exceptions(context):
    server = GraphNode("lean_server", context=context, start_parameter_services=False)
    server.declare_parameter("answer", 42)
    ParameterService(server)
    executor = LeanExecutor(context=context)
    executor.add_node(server)

    client_ctx = rclpy.Context()
    rclpy.init(context=client_ctx, domain_id=context.get_domain_id())
    try:
        client_node = rclpy.create_node("lean_client", context=client_ctx)
        cli = client_node.create_client(GetParameters, "/lean_server/get_parameters")
        client_exec = SingleThreadedExecutor(context=client_ctx)
        client_exec.add_node(client_node)
        result = {}

        def ask():
            # bounds for a hang, not speed checks: discovery takes 0.05-3 s here, more on a busy machine
            assert cli.wait_for_service(timeout_sec=60.0)
            future = cli.call_async(GetParameters.Request(names=["answer"]))
            client_exec.spin_until_future_complete(future, timeout_sec=60.0)
            result["value"] = future.result().values[0].integer_value if future.done() else None

        asker = threading.Thread(target=ask)
        asker.start()
        deadline = time.monotonic() + 150.0
        while asker.is_alive() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        asker.join(timeout=1.0)
        assert result.get("value") == 42
        client_node.destroy_node()
    finally:
        rclpy.shutdown(context=client_ctx)

    def fail():
        raise RuntimeError("from a callback")

    server.create_timer(0.01, fail, clock=Clock(clock_type=ClockType.STEADY_TIME))
    with pytest.raises(RuntimeError, match="from a callback"):
        for _ in range(100):
            executor.spin_once(timeout_sec=0.1)
    server.destroy_node()


def test_a_node_with_a_client_is_handed_to_rclpys_path(context):
    node = GraphNode("lean_with_client", context=context, start_parameter_services=False)
    node.create_client(GetParameters, "/nobody/get_parameters")
    ticks = []
    node.create_timer(0.01, lambda: ticks.append(1), clock=Clock(clock_type=ClockType.STEADY_TIME))
    executor = LeanExecutor(context=context)
    executor.add_node(node)
    for _ in range(5):
        executor.spin_once(timeout_sec=0.1)
    assert executor.fallbacks == 5 and len(ticks) >= 1
    node.destroy_node()


def test_polled_subscriptions_are_not_waited_on_and_poll_takes_every_message_in_order(context):
    """A polled subscription's messages wait in its queue through the executor's wake-ups (a timer's here)
    until GraphNode.poll takes them: each one, oldest first, with its info when the callback takes it; a
    plain subscription of the same topic beside it gets them on arrival."""
    node = GraphNode("lean_polled", context=context, start_parameter_services=False)
    qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(String, "p", qos)
    polled, infos, plain = [], [], []
    node.create_polled_subscription(String, "p", lambda m: polled.append(m.data), qos)
    node.create_polled_subscription(String, "p", lambda m, info: infos.append(info), qos)
    node.create_subscription(String, "p", lambda m: plain.append(m.data), qos)
    ticks = []
    node.create_timer(0.01, lambda: ticks.append(1), clock=Clock(clock_type=ClockType.STEADY_TIME))
    executor = LeanExecutor(context=context)
    executor.add_node(node)
    sent = [str(i) for i in range(20)]
    for data in sent:
        pub.publish(String(data=data))
    deadline = time.monotonic() + 60.0  # a bound for a hang, not a speed check
    while len(plain) < len(sent) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    for _ in range(5):
        executor.spin_once(timeout_sec=0.05)
    assert plain == sent and len(ticks) >= 1  # the executor woke, for the timer and the plain subscription
    assert polled == [] and infos == []  # ... and never took the polled ones
    assert node.poll() == 2 * len(sent)
    assert polled == sent
    assert len(infos) == len(sent) and all(i["received_timestamp"] > 0 for i in infos)
    assert node.poll() == 0  # nothing left
    pub.publish(String(data="late"))
    deadline = time.monotonic() + 60.0
    while "late" not in polled and time.monotonic() < deadline:
        node.poll()
        time.sleep(0.01)
    assert polled[-1] == "late"
    node.destroy_node()
