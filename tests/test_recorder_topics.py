"""The recorder records extra topics (`--topics TOPIC ...`) whose types it discovers from the graph:
/rosout (rcl_interfaces/Log, transient local), a topic that appears only after the recorder started,
and a best-effort one, next to the project topics; and a message type the rosbags typestore lacks is
read from the installed .msg files. Log times are the messages' reception times."""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from graph_harness import read_bag

from uvms_analysis.bagio import BagError, register_installed_type
from uvms_bringup.run_graph import executable
from uvms_ros_common.topics import PROJECT_TOPICS, SCENE_TOPICS

# the project's and the scene's topics (recorded by default) and the four of --topics
RECORDING = f"recording {len(PROJECT_TOPICS) + len(SCENE_TOPICS) + 4} topics"

TALKER = """
import time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("extra_talker")
chatter = node.create_publisher(String, "/extra/chatter", 10)
lossy = node.create_publisher(String, "/extra/best_effort", QoSProfile(depth=10,
    reliability=ReliabilityPolicy.BEST_EFFORT))
print("talker up", flush=True)
i = matched = 0
try:
    while rclpy.ok():
        chatter.publish(String(data=f"chatter {i}"))
        lossy.publish(String(data=f"lossy {i}"))
        node.get_logger().info(f"extra talker says {i}")
        i += 1
        matched += chatter.get_subscription_count() > 0 and lossy.get_subscription_count() > 0
        if matched == MATCHED:
            print(f"published {MATCHED} to the recorder", flush=True)
        time.sleep(0.1)
except KeyboardInterrupt:
    pass
"""
MATCHED = 20  # the talker is stopped once it has published this many messages to a matched recorder


def _wait_for(proc_log, needle, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if needle in proc_log.read_text():
            return True
        time.sleep(0.2)
    return False


def test_recorder_records_rosout_and_discovered_topics(tmp_path, ros_env):
    rec_log = tmp_path / "recorder.log"
    with open(rec_log, "w") as log:
        recorder = subprocess.Popen(
            [
                executable("uvms_bringup", "recorder"),
                "--topics",
                "/rosout",
                "/extra/chatter",
                "/extra/best_effort",
                "/extra/never",
                "--ros-args",
                "-p",
                f"output_dir:={tmp_path}",
                "-p",
                "bag_name:=bag",
            ],
            env=ros_env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        talker = None
        talker_log = tmp_path / "talker.log"
        try:
            assert _wait_for(rec_log, RECORDING, 60), rec_log.read_text()
            with open(talker_log, "w") as out:
                talker = subprocess.Popen(
                    [sys.executable, "-c", TALKER.replace("MATCHED", str(MATCHED))],
                    env=ros_env,
                    stdout=out,
                    stderr=subprocess.STDOUT,
                )
            for topic in ("/extra/chatter", "/extra/best_effort"):
                assert _wait_for(rec_log, f"recording {topic} (std_msgs/msg/String)", 60), rec_log.read_text()
            # stopped after MATCHED messages to the matched recorder, not after a wall-clock interval
            assert _wait_for(talker_log, f"published {MATCHED} to the recorder", 120), talker_log.read_text()
        finally:
            if talker is not None:
                talker.send_signal(signal.SIGINT)
                talker.wait(timeout=20)
            recorder.send_signal(signal.SIGINT)
            code = recorder.wait(timeout=30)
    text = rec_log.read_text()
    assert code == 0, text
    assert "never published: /extra/never" in text, text
    data = read_bag(tmp_path / "bag")
    chatter = [m.data for _, m in data["/extra/chatter"]]
    lossy = [m.data for _, m in data["/extra/best_effort"]]
    first = int(chatter[0].split()[1])  # what was published before the subscription matched is not in
    assert len(chatter) >= 10 and chatter == [f"chatter {first + i}" for i in range(len(chatter))], chatter
    assert len(lossy) >= 10 and all(x.startswith("lossy ") for x in lossy), lossy
    said = [m.msg for _, m in data["/rosout"] if m.name == "extra_talker"]
    assert len(said) >= 10 and all(x.startswith("extra talker says ") for x in said), said
    # log time = the reception time of each message (the recorder takes its queues every 50 ms): after the
    # talker's log call (its stamp, the same system clock) by far less than the 50 ms between two takes
    # (measured: p90 0.3 ms; with the take time as log time, 46 ms). /rosout is transient local: what the
    # talker logged before the recorder's subscription matched arrives at once when it does (seen in CI: 25
    # messages 0.2-2.5 s late, received together), so only the messages received after that burst count.
    talker = [
        (t, m.stamp.sec * 10**9 + m.stamp.nanosec) for t, m in data["/rosout"] if m.name == "extra_talker"
    ]
    live = [(t, stamp) for t, stamp in talker if t > talker[0][0] + 200_000_000]
    after_ms = np.array([(t - stamp) * 1e-6 for t, stamp in live])
    assert len(live) >= 5 and after_ms.min() > -1.0, (len(live), after_ms)
    assert np.percentile(after_ms, 90) < 30.0, np.percentile(after_ms, [0, 50, 90, 100])
    assert any(m.name == "uvms.recorder" and RECORDING in m.msg for _, m in data["/rosout"])


def test_recorder_refuses_a_bad_option(ros_env):
    r = subprocess.run(
        [
            executable("uvms_bringup", "recorder"),
            "--topic",
            "/rosout",
            "--ros-args",
            "-p",
            "output_dir:=/nonexistent",
        ],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "recorder: error:" in r.stderr, r.stderr


def test_type_definitions_from_installed_msg_files(tmp_path, monkeypatch):
    """A type the typestore lacks, with a nested type of its own package and a standard one."""
    from rosbags.typesys import Stores, get_typestore

    prefix = tmp_path / "prefix"
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / "fake_msgs").write_text("")
    msg = prefix / "share" / "fake_msgs" / "msg"
    msg.mkdir(parents=True)
    (msg / "Thing.msg").write_text("std_msgs/Header header\nPart[] parts\nfloat64 x\n")
    (msg / "Part.msg").write_text("string name\nint32[3] ids\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    ts = get_typestore(Stores.ROS2_JAZZY)
    register_installed_type(ts, "fake_msgs/msg/Thing")
    assert {"fake_msgs/msg/Thing", "fake_msgs/msg/Part"} <= set(ts.fielddefs)
    assert "Part[] parts" in ts.generate_msgdef("fake_msgs/msg/Thing")[0]
    with pytest.raises(BagError, match="no message definition for fake_msgs/msg/Missing"):
        register_installed_type(ts, "fake_msgs/msg/Missing")
