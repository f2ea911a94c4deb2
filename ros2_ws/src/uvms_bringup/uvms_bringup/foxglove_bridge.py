"""foxglove_bridge: serve the graph's topics live to the Foxglove app over a WebSocket (the Foxglove
SDK's server, protocol foxglove.sdk.v1, the v1 WebSocket protocol under its current name).

Every topic is advertised as a Foxglove channel once a publisher of it appears; while a client
subscribes to it, it is subscribed raw (serialized CDR, never deserialized) and forwarded as it is on
that channel, with message encoding ``cdr`` and a ``ros2msg`` schema: the full message definition with its
dependencies, the same text the recorder writes into the MCAP bags (``bagio.message_definition``).
The project's topics (the topic table) and, with ``discover``, every other topic of the graph are
served once a publisher of them appears (checked every 0.5 s; QoS matched to the publishers, so a
latched topic such as /robot_description arrives too). With ``use_sim_time`` the server also
announces the time of /clock (the app's clock then follows sim time) and stamps the forwarded
messages with it.
"""

import sys
import time

import foxglove
from foxglove.websocket import Capability
from rclpy.clock import Clock, ClockType

from uvms_analysis.bagio import make_typestore, message_definition
from uvms_bringup.graph_qos import publisher_matching_qos
from uvms_ros_common import msg_conversions as mc
from uvms_ros_common import topics
from uvms_ros_common.graph_node import GraphNode
from uvms_ros_common.node_runtime import NODE_OPTIONS, run_node
from uvms_ros_common.parameter_schema import Param, ParameterValueError, declare_all, render_help
from uvms_ros_common.topics import message_class

DISCOVERY_PERIOD_S = 0.5  # new topics of the graph
SUBSCRIBE_PERIOD_S = 0.2  # client subscriptions followed
DEFAULT_PORT = 8765

PARAMETERS = (
    Param("port", DEFAULT_PORT, "WebSocket port (0: any free port, logged at start)", low=0, high=65535),
    Param("address", "127.0.0.1", "address to listen on (0.0.0.0: every interface, e.g. for another host)"),
    Param("topics", list(topics.PROJECT_TOPICS), "topics served (once a publisher of each appears)"),
    Param("discover", True, "also serve every other topic of the graph (e.g. /tf, /robot_description)"),
    Param("queue_depth", 10, "subscription history depth", low=1, high=10000),
)

HELP = render_help(
    "foxglove_bridge",
    "Serve the graph's topics live to the Foxglove app: ws://localhost:8765 (Open connection ->\n"
    "Foxglove WebSocket), raw CDR with ros2msg schemas; layout docs/foxglove/uvms.json.",
    PARAMETERS,
    notes="A port that cannot be served (in use, bad address) is exit code 2 as well.\n\n"
    "On a full ROS 2 install the C++ foxglove_bridge (apt: ros-jazzy-foxglove-bridge) serves the\n"
    "same topics the same way; this node needs only the foxglove-sdk wheel.",
)


def topics_to_serve(graph_topics, wanted, discover, served, failed):
    """[(topic, type)] of the graph's topics to subscribe now: wanted (or any, with discover), not yet
    served or refused, with exactly one type (pure: the decision of each discovery tick)."""
    return [
        (name, types[0])
        for name, types in graph_topics
        if (discover or name in wanted) and name not in served and name not in failed and len(types) == 1
    ]


def subscriptions_needed(has_sinks, clock_topic=None):
    """Topics to hold a ROS subscription for: those a client watches, and /clock (when given and
    advertised: it carries the server's time). ``has_sinks``: {topic: a client subscribes}."""
    needed = {t for t, watched in has_sinks.items() if watched}
    if clock_topic is not None and clock_topic in has_sinks:
        needed.add(clock_topic)
    return needed


class FoxgloveBridge(GraphNode):
    """Raw subscriptions -> Foxglove channels (one per topic) of one WebSocket server."""

    def __init__(self):
        super().__init__("foxglove_bridge", **NODE_OPTIONS)
        p = declare_all(self, PARAMETERS)
        try:
            self.wanted = {self.resolve_topic_name(t) for t in p["topics"]}
        except Exception as exc:  # rclpy's InvalidTopicNameException and kin
            raise ParameterValueError(f"topics: {' '.join(str(exc).split())}") from None
        self.discover_all, self.depth = p["discover"], p["queue_depth"]
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self.clock_topic = self.resolve_topic_name(topics.CLOCK)
        self.fox_context = foxglove.Context()
        try:
            self.server = foxglove.start_server(
                name="uvms",
                host=p["address"],
                port=p["port"],
                capabilities=[Capability.Time] if self.sim_time else [],
                supported_encodings=["cdr"],
                context=self.fox_context,
            )
        except Exception as exc:  # address in use, no such address
            raise ParameterValueError(
                f"cannot serve on {p['address']}:{p['port']} ({' '.join(str(exc).split())})"
            ) from None
        self.store = make_typestore()
        self.channels = {}  # topic -> (foxglove.Channel, message class)
        self.subs = {}  # topic -> raw subscription, only while a client subscribes (or /clock, sim time)
        self.failed = set()  # topics that cannot be served (logged once)
        self.forwarded = 0
        self.sim_now = None  # ns of the newest /clock (use_sim_time)
        self._closed = False
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(DISCOVERY_PERIOD_S, self._discover, clock=steady)
        self.create_timer(SUBSCRIBE_PERIOD_S, self._follow_clients, clock=steady)
        self._discover()
        # one line that tests and users can read the port from (port 0 picks a free one)
        print(f"[foxglove_bridge] serving on ws://{p['address']}:{self.server.port}", flush=True)

    def _discover(self):
        """Advertise a channel for each new topic of the graph (no ROS subscription yet)."""
        if self._closed:
            return
        graph = [(n, t) for n, t in self.get_topic_names_and_types() if self.get_publishers_info_by_topic(n)]
        for topic, type_name in topics_to_serve(
            graph, self.wanted, self.discover_all, self.channels, self.failed
        ):
            try:
                text, encoding = message_definition(self.store, type_name)
                msg_class = message_class(type_name)
            except Exception as exc:  # no definition, no Python module of the type here
                self.failed.add(topic)
                self.get_logger().warning(f"not serving {topic} ({type_name}): {' '.join(str(exc).split())}")
                continue
            channel = foxglove.Channel(
                topic,
                schema=foxglove.Schema(name=type_name, encoding=encoding, data=text.encode()),
                message_encoding="cdr",
                context=self.fox_context,
            )
            self.channels[topic] = (channel, msg_class)
            self.get_logger().info(f"serving {topic} ({type_name})")

    def _follow_clients(self):
        """Subscribe to a topic while a client subscribes to its channel, as the C++ foxglove_bridge
        does (an unwatched topic costs nothing); /clock always with sim time (the server's time)."""
        if self._closed:
            return
        demanded = subscriptions_needed(
            {t: ch.has_sinks() for t, (ch, _) in self.channels.items()},
            self.clock_topic if self.sim_time else None,
        )
        for topic in set(self.subs) - demanded:
            self.destroy_subscription(self.subs.pop(topic))
        for topic in demanded - set(self.subs):
            channel, msg_class = self.channels[topic]
            qos = publisher_matching_qos(self.get_publishers_info_by_topic(topic), self.depth)
            self.subs[topic] = self.create_subscription(
                msg_class, topic, self._forwarder(topic, channel), qos, raw=True
            )

    def _forwarder(self, topic, channel):
        is_clock = topic == self.clock_topic

        def forward(data):
            if is_clock and self.sim_time:
                self.sim_now = mc.leading_stamp_ns(data)
                self.server.broadcast_time(self.sim_now)
            if channel.has_sinks():
                channel.log(bytes(data), log_time=self._log_time())
                self.forwarded += 1

        return forward

    def _log_time(self):
        """Sim time of the newest /clock forwarded (with use_sim_time), else wall time (ns)."""
        if not self.sim_time:
            return time.time_ns()
        return self.sim_now if self.sim_now is not None else self.get_clock().now().nanoseconds

    def close(self):
        if self._closed:
            return
        self._closed = True
        for sub in self.subs.values():
            self.destroy_subscription(sub)
        for channel, _ in self.channels.values():
            channel.close()
        self.server.stop()
        print(
            f"[foxglove_bridge] stopped: served {len(self.channels)} topics, forwarded {self.forwarded} "
            "messages",
            flush=True,
        )


def main(args=None):
    argv = sys.argv if args is None else args
    return run_node(FoxgloveBridge, HELP, argv)


if __name__ == "__main__":
    raise SystemExit(main())
