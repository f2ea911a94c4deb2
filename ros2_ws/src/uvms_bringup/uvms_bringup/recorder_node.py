"""recorder: write every project topic, raw (serialized CDR, never deserialized), to a rosbag2
directory with MCAP storage, and close it cleanly on Ctrl-C / SIGTERM.

Log times are wall-clock receive times (ns since the epoch: the middleware's reception time of each
message); header stamps inside the messages keep the sim time. The subscriptions are polled
(GraphNode.poll): every POLL_PERIOD_S of wall time the recorder takes what has arrived on every topic and
writes it in order of reception, instead of waking for each of the graph's ~1,300 messages a second
(docs/performance.md, "The recorder polls"); the queues (queue_depth per topic) hold what arrives in between,
and closing the bag takes what is left. The scenario file of the run is copied into the bag directory
as scenario.yaml so a bag explains itself.

The scene topics (topics.SCENE_TOPICS: /tf, /tf_static, /robot_description, the scene markers of
uvms_viz scene_publisher) are recorded by default too, so that a bag replays in Foxglove's 3D panel; the
latched ones (topics.LATCHED_TOPICS) with a transient-local subscription, and marked transient local in
the bag's offered QoS (ros2 bag play republishes them latched). They are not awaited by the start-up
handshake: a graph without the scene publisher records without them.

Any other topic (the `topics` parameter, or `--topics TOPIC ...` for extra ones, e.g. /rosout) is
recorded too: its type is discovered from the graph (checked every 0.2 s until it appears), its QoS
follows its publishers (best effort if any publisher is, transient local if all are), and its
definition comes from the typestore or the installed .msg files.

The project's topics are relative names, resolved in the recorder's namespace (/uvms by default, as
every node); the bag holds the absolute names (/uvms/tau, ..., /clock, /diagnostics). Its diagnosis
(uvms_bringup.recorder_diagnostics) goes to /diagnostics once per wall second.
"""

import datetime
import os
import pathlib
import shutil
import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer

from uvms_analysis.bagio import make_typestore, message_definition
from uvms_bringup.graph_qos import publisher_matching_qos
from uvms_bringup.recorder_diagnostics import RecorderWindow, diagnose_recorder
from uvms_ros_common.cli import ArgumentParser, UsageError, usage_error
from uvms_ros_common.graph_node import GraphNode
from uvms_ros_common.node_runtime import (
    NODE_OPTIONS,
    PARAMETER_SERVICES,
    announce_ready_when_matched,
    publish_diagnostics,
    run_node,
    serve_parameters,
    wants_help,
)
from uvms_ros_common.parameter_schema import Param, ParameterValueError, declare_all, render_help
from uvms_ros_common.topics import DIAGNOSTICS, LATCHED_TOPICS, PROJECT_TOPICS, SCENE_TOPICS, message_class

DISCOVERY_PERIOD_S = 0.2
POLL_PERIOD_S = 0.05  # wall s between two takes of every queue (200 Hz topics: 10 messages of 1000)
KNOWN_TOPICS = {**PROJECT_TOPICS, **SCENE_TOPICS}  # topic -> type, no discovery needed
_ZERO = QosTime(0, 0)  # rmw's "unspecified" (default) duration
# offered QoS written into the bag for the latched topics
LATCHED_BAG_QOS = Qos(
    QosHistory.KEEP_LAST,
    1,
    QosReliability.RELIABLE,
    QosDurability.TRANSIENT_LOCAL,
    _ZERO,
    _ZERO,
    QosLiveliness.AUTOMATIC,
    _ZERO,
    False,
)


def default_output_dir():
    repo = os.environ.get("UVMS_REPO_ROOT")
    return str(pathlib.Path(repo) / "bags") if repo else str(pathlib.Path.cwd() / "bags")


PARAMETERS = (
    Param(
        "output_dir",
        default_output_dir(),
        "parent directory of the bag ($UVMS_REPO_ROOT/bags or ./bags)",
        default_from="$UVMS_REPO_ROOT/bags, else ./bags",
    ),
    Param("bag_name", "", 'bag directory name; "" -> <YYYYmmdd-HHMMSS>_<scenario_name>'),
    Param("scenario_name", "paper", "scenario name used in the automatic bag name"),
    Param("scenario_file", "", "scenario file copied into the bag as scenario.yaml when set"),
    Param(
        "topics",
        list(KNOWN_TOPICS),
        "topics to record: the project's and the scene's (relative names in the recorder's namespace; "
        "types from the topic tables) and any other (type discovered)",
    ),
    Param("queue_depth", 1000, "subscription history depth (reliable QoS)", low=1, high=100000),
    PARAMETER_SERVICES,
)

HELP = render_help(
    "recorder",
    "Record the UVMS graph's topics to bags/<YYYYmmdd-HHMMSS>_<scenario>/ (rosbag2, MCAP storage).",
    PARAMETERS,
    notes="options:\n"
    "  --topics TOPIC ...  record these topics as well (any topic, e.g. /rosout; type and QoS discovered\n"
    "                      from the graph once a publisher appears; the start-up handshake waits only\n"
    "                      for the project topics)\n\n"
    "On Ctrl-C or SIGTERM the bag is closed (metadata.yaml written) and the count per topic is logged.",
    options="[--topics TOPIC ...]",
)


def parse_cli(argv) -> list:
    """The extra topics of `--topics TOPIC ...` (the arguments before --ros-args); UsageError otherwise."""
    try:
        own = remove_ros_args(list(argv))[1:]
    except Exception as exc:  # rclpy's RCLInvalidROSArgsError
        raise UsageError(f"invalid ROS arguments ({' '.join(str(exc).split(', at /')[0].split())})") from None
    parser = ArgumentParser(prog="recorder", add_help=False, allow_abbrev=False)
    parser.add_argument("--topics", nargs="+", default=[], metavar="TOPIC")
    extra = parser.parse_args(own).topics
    bad = [t for t in extra if not t or t.startswith("-") or " " in t]
    if bad:
        raise UsageError(f"--topics: not a topic name: {bad}")
    return extra


class Recorder(GraphNode):
    """Raw subscriptions -> rosbags MCAP writer, one connection per topic."""

    def __init__(self, extra_topics=()):
        super().__init__("recorder", **NODE_OPTIONS)
        p = declare_all(self, PARAMETERS)
        serve_parameters(self, p["parameter_services"])
        output_dir, bag_name, scenario_name = p["output_dir"], p["bag_name"], p["scenario_name"]
        scenario_file, depth = p["scenario_file"], p["queue_depth"]
        try:
            topics = list(dict.fromkeys(self.resolve_topic_name(t) for t in [*p["topics"], *extra_topics]))
            # absolute name -> type, for the project's and the scene's topics as named in this namespace
            known = {self.resolve_topic_name(t): type_name for t, type_name in KNOWN_TOPICS.items()}
            project_topics = {self.resolve_topic_name(t) for t in PROJECT_TOPICS}
            latched_topics = {self.resolve_topic_name(t) for t in LATCHED_TOPICS}
        except Exception as exc:  # rclpy's InvalidTopicNameException and kin
            raise ParameterValueError(f"topics: {' '.join(str(exc).split())}") from None
        if scenario_file and not pathlib.Path(scenario_file).is_file():
            raise ParameterValueError(f"scenario_file {scenario_file!r} does not exist")
        name = bag_name or (datetime.datetime.now().strftime("%Y%m%d-%H%M%S") + f"_{scenario_name}")
        self.bag_path = pathlib.Path(output_dir) / name
        if self.bag_path.exists():
            raise ParameterValueError(f"bag directory {self.bag_path} already exists")
        self.bag_path.parent.mkdir(parents=True, exist_ok=True)

        self.store = make_typestore()
        self.writer = Writer(self.bag_path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        if scenario_file:
            shutil.copyfile(scenario_file, self.bag_path / "scenario.yaml")
        self.depth = depth
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self.received = {t: 0 for t in topics}
        self.written = {t: 0 for t in topics}
        latched = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self._subs = []
        self._taken = []  # (reception ns, connection, topic, serialized message) of the current poll
        self.diagnostics_topic = self.resolve_topic_name(DIAGNOSTICS)
        publish_diagnostics(self, self._diagnose)  # before the handshake: /diagnostics has a publisher
        self.received_mark = 0
        awaited = []  # the project topics' subscriptions (the scene's are recorded when published)
        for topic in topics:
            if topic in known:
                sub = self._subscribe(topic, known[topic], latched if topic in latched_topics else qos)
                if topic in project_topics:
                    awaited.append(sub)
        self.pending = [t for t in topics if t not in known]  # types from the graph
        self._closed = False
        announce_ready_when_matched(self, awaited)  # the simulator starts sim time after this
        self.create_timer(POLL_PERIOD_S, self._write_taken, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._discovery = None
        if self.pending:
            self._discovery = self.create_timer(
                DISCOVERY_PERIOD_S, self._discover, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
            self._discover()
        self.get_logger().info(
            f"recording {len(topics)} topics to {self.bag_path}"
            + (f" ({len(self.pending)} once they appear: {', '.join(self.pending)})" if self.pending else "")
        )

    def _subscribe(self, topic, type_name, qos):
        offered = [LATCHED_BAG_QOS] if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL else []
        text, _ = message_definition(self.store, type_name)  # the schema the Foxglove bridge serves too
        connection = self.writer.add_connection(
            topic,
            type_name,
            msgdef=text,
            rihs01=self.store.hash_rihs01(type_name),
            offered_qos_profiles=offered,
        )
        sub = self.create_polled_subscription(
            message_class(type_name), topic, self._make_callback(topic, connection), qos, raw=True
        )
        self._subs.append(sub)
        return sub

    def _publisher_qos(self, topic):
        """Subscription QoS that every current publisher of the topic matches."""
        return publisher_matching_qos(self.get_publishers_info_by_topic(topic), self.depth)

    def _discover(self):
        """Subscribe to each pending topic once the graph has a publisher of it (and so its type)."""
        if self._closed:
            return
        types = dict(self.get_topic_names_and_types())
        for topic in list(self.pending):
            found = types.get(topic)
            if not found or not self.get_publishers_info_by_topic(topic):
                continue
            self.pending.remove(topic)
            if len(found) != 1:
                self.get_logger().error(f"not recording {topic}: published with several types {found}")
                continue
            type_name = found[0]
            try:
                self._subscribe(topic, type_name, self._publisher_qos(topic))
            except Exception as exc:  # BagError (no definition), no Python module, writer error: log, go on
                self.get_logger().error(f"not recording {topic} ({type_name}): {exc}")
                continue
            self.get_logger().info(f"recording {topic} ({type_name})")
        if not self.pending:
            self._discovery.cancel()

    def _diagnose(self, window_s):
        """Counts -> uvms_bringup.recorder_diagnostics.diagnose_recorder (the decision); the graph's
        messages exclude /diagnostics, which the recorder's own report keeps non-empty."""
        received = sum(n for t, n in self.received.items() if t != self.diagnostics_topic)
        in_window, self.received_mark = received - self.received_mark, received
        return diagnose_recorder(
            RecorderWindow(
                window_s=window_s,
                received_in_window=in_window,
                written_total=sum(self.written.values()),
                not_written_total=sum(self.received.values()) - sum(self.written.values()),
                topics_recorded=len(self._subs),
                topics_pending=len(self.pending),
            )
        )

    def _make_callback(self, topic, connection):
        def callback(data, info):
            self.received[topic] += 1
            self._taken.append((info.get("received_timestamp") or time.time_ns(), connection, topic, data))

        return callback

    def _write_taken(self):
        """Take what arrived on every topic since the last poll and write it, in order of reception."""
        if self._closed:
            return
        self.poll()
        taken, self._taken = self._taken, []
        taken.sort(key=lambda t: t[0])
        for log_ns, connection, topic, data in taken:
            self.writer.write(connection, log_ns, data)
            self.written[topic] += 1

    def close(self):
        """Flush and close the bag; log per-topic counts (received == written, or say so)."""
        if self._closed:
            return
        self._write_taken()  # what is still queued (a take works after the context's shutdown too)
        self._closed = True
        for sub in self._subs:
            self.destroy_subscription(sub)
        self.writer.close()
        lost = {
            t: self.received[t] - self.written[t]
            for t in self.received
            if self.received[t] != self.written[t]
        }
        counts = ", ".join(f"{t}: {n}" for t, n in self.written.items())
        # The logger may already be shut down after SIGTERM: print as well.
        print(
            f"[recorder] closed {self.bag_path}: wrote {sum(self.written.values())} messages "
            f"({counts})"
            + (f"; NOT WRITTEN: {lost}" if lost else "")
            + (f"; never published: {', '.join(self.pending)}" if self.pending else ""),
            flush=True,
        )


def main(args=None):
    argv = sys.argv if args is None else args
    extra = []
    if not wants_help(argv):
        try:
            extra = parse_cli(argv)
        except UsageError as exc:
            return usage_error("recorder", exc)
    return run_node(lambda: Recorder(extra), HELP, argv)


if __name__ == "__main__":
    raise SystemExit(main())
