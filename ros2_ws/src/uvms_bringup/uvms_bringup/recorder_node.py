"""recorder: write every project topic, raw (serialized CDR, never deserialized), to a rosbag2
directory with MCAP storage, and close it cleanly on Ctrl-C / SIGTERM.

Log times are wall-clock receive times (ns since the epoch); header stamps inside the messages keep
the sim time. The scenario file of the run is copied into the bag directory as scenario.yaml so a bag
explains itself.
"""

import datetime
import os
import pathlib
import shutil
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import StoragePlugin, Writer

from uvms_bringup.bagio import make_typestore
from uvms_ros_common.node_runtime import NODE_OPTIONS, announce_ready_when_matched, run_node
from uvms_ros_common.params import Param, ParameterValueError, declare_all, render_help
from uvms_ros_common.topics import PROJECT_TOPICS, message_class


def default_output_dir():
    repo = os.environ.get("UVMS_REPO_ROOT")
    return str(pathlib.Path(repo) / "bags") if repo else str(pathlib.Path.cwd() / "bags")


PARAMETERS = (
    Param("output_dir", default_output_dir(), "parent directory of the bag ($UVMS_REPO_ROOT/bags or ./bags)"),
    Param("bag_name", "", 'bag directory name; "" -> <YYYYmmdd-HHMMSS>_<scenario_name>'),
    Param("scenario_name", "paper", "scenario name used in the automatic bag name"),
    Param("scenario_file", "", "scenario file copied into the bag as scenario.yaml when set"),
    Param("topics", list(PROJECT_TOPICS), "topics to record (each must be a project topic)"),
    Param("queue_depth", 1000, "subscription history depth (reliable QoS)", low=1, high=100000),
)

HELP = render_help(
    "recorder",
    "Record the UVMS graph's topics to bags/<YYYYmmdd-HHMMSS>_<scenario>/ (rosbag2, MCAP storage).",
    PARAMETERS,
    notes="On Ctrl-C or SIGTERM the bag is closed (metadata.yaml written) and the count per topic is logged.",
)


class Recorder(Node):
    """Raw subscriptions -> rosbags MCAP writer, one connection per topic."""

    def __init__(self):
        super().__init__("recorder", **NODE_OPTIONS)
        p = declare_all(self, PARAMETERS)
        output_dir, bag_name, scenario_name = p["output_dir"], p["bag_name"], p["scenario_name"]
        scenario_file, topics, depth = p["scenario_file"], p["topics"], p["queue_depth"]
        unknown = [t for t in topics if t not in PROJECT_TOPICS]
        if unknown:
            raise ParameterValueError(f"topics not in the project table: {unknown}")
        if scenario_file and not pathlib.Path(scenario_file).is_file():
            raise ParameterValueError(f"scenario_file {scenario_file!r} does not exist")
        name = bag_name or (datetime.datetime.now().strftime("%Y%m%d-%H%M%S") + f"_{scenario_name}")
        self.bag_path = pathlib.Path(output_dir) / name
        if self.bag_path.exists():
            raise ParameterValueError(f"bag directory {self.bag_path} already exists")
        self.bag_path.parent.mkdir(parents=True, exist_ok=True)

        store = make_typestore()
        self.writer = Writer(self.bag_path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        if scenario_file:
            shutil.copyfile(scenario_file, self.bag_path / "scenario.yaml")
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self.received = {t: 0 for t in topics}
        self.written = {t: 0 for t in topics}
        self._subs = []
        for topic in topics:
            type_name = PROJECT_TOPICS[topic]
            connection = self.writer.add_connection(topic, type_name, typestore=store)
            self._subs.append(
                self.create_subscription(
                    message_class(type_name), topic, self._make_callback(topic, connection), qos, raw=True
                )
            )
        self._closed = False
        announce_ready_when_matched(self, self._subs)  # the simulator starts sim time after this
        self.get_logger().info(f"recording {len(topics)} topics to {self.bag_path}")

    def _make_callback(self, topic, connection):
        def callback(data):
            self.received[topic] += 1
            self.writer.write(connection, time.time_ns(), data)
            self.written[topic] += 1

        return callback

    def close(self):
        """Flush and close the bag; log per-topic counts (received == written, or say so)."""
        if self._closed:
            return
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
            f"({counts})" + (f"; NOT WRITTEN: {lost}" if lost else ""),
            flush=True,
        )


def main(args=None):
    return run_node(Recorder, HELP, args)


if __name__ == "__main__":
    raise SystemExit(main())
