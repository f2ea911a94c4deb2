"""tf2_msgs/msg/TFMessage as built here (the vendored copy, vendor/tf2_msgs, where the environment has no
tf2_msgs) is the real one: its definition is upstream's as the rosbags ROS 2 Jazzy typestore knows it,
and the RIHS01 type hash rosidl generated for it equals the hash of that definition, so RViz, Foxglove,
tf2 and ros2 bag on a full install see the same type."""

import json
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from rosbags.typesys import Stores, get_typestore
from testenv import REPO_ROOT

TYPE = "tf2_msgs/msg/TFMessage"


def test_vendored_definition_is_upstreams():
    vendored = (REPO_ROOT / "vendor" / "tf2_msgs" / "msg" / "TFMessage.msg").read_text()
    upstream = get_typestore(Stores.ROS2_JAZZY).generate_msgdef(TYPE)[0].split("\n=====")[0]
    assert vendored.strip() == upstream.strip() == "geometry_msgs/TransformStamped[] transforms"


def test_built_type_hash_equals_the_jazzy_one():
    share = Path(get_package_share_directory("tf2_msgs"))
    description = json.loads((share / "msg" / "TFMessage.json").read_text())
    built = {h["type_name"]: h["hash_string"] for h in description["type_hashes"]}
    assert built[TYPE] == get_typestore(Stores.ROS2_JAZZY).hash_rihs01(TYPE)


def test_rclpy_uses_it():
    from tf2_msgs.msg import TFMessage

    assert type(TFMessage()).__module__.startswith("tf2_msgs.msg")
    assert TFMessage.get_fields_and_field_types() == {
        "transforms": "sequence<geometry_msgs/TransformStamped>"
    }
