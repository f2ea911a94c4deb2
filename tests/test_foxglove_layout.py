"""docs/foxglove/uvms.json, the Foxglove layout of the README: valid JSON, and every topic and field it
plots exists (the topic table, the message definitions), so a renamed field fails here, not in the app."""

import json
import re

from testenv import REPO_ROOT
from topic_names import project_topics

from uvms_ros_common import topics
from uvms_scenario.scenario import load_scenario

LAYOUT = REPO_ROOT / "docs" / "foxglove" / "uvms.json"
SCRIPT_PREFIX = "/studio_script/"


def layout():
    return json.loads(LAYOUT.read_text())


def plotted_paths(d):
    for panel in d["configById"].values():
        for p in panel.get("paths", []):
            yield p["value"]
        if "topicPath" in panel:
            yield panel["topicPath"]


def field_exists(type_name, fields):
    cls = topics.message_class(type_name)
    for name in fields:
        name = re.sub(r"\[\d+\]$", "", name)
        declared = cls.get_fields_and_field_types()
        if name not in declared:
            return False
        inner = declared[name].split("<")[-1].rstrip(">").split("[")[0]
        if "/" in inner:
            pkg, short = inner.split("/")
            cls = topics.message_class(f"{pkg}/msg/{short}")
    return True


def test_panels_and_layout_tree():
    d = layout()
    kinds = {panel_id.split("!")[0] for panel_id in d["configById"]}
    assert {"3D", "Plot", "StateTransitions"} <= kinds

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(d["layout"])) == sorted(d["configById"])


def test_the_3d_view_shows_the_scene_and_the_robot():
    view = layout()["configById"]["3D!uvms"]
    assert {"/uvms/scene_markers", "/tf"} <= set(view["topics"])
    urdf = [layer for layer in view["layers"].values() if layer["layerId"] == "foxglove.Urdf"]
    assert urdf and urdf[0]["sourceType"] == "topic" and urdf[0]["topic"] == "/robot_description"
    assert view["followTf"] == "world_ned"  # {I}, docs/core-api.md


def test_every_plotted_project_field_exists():
    d = layout()
    scripts = {}
    for node in d["userNodes"].values():
        src = node["sourceCode"]
        out = re.search(r'output = "([^"]+)"', src).group(1)
        (inp,) = re.findall(r'inputs = \["([^"]+)"\]', src)
        assert inp in project_topics(), inp
        assert field_exists(project_topics()[inp], set(re.findall(r"\bm\.(\w+)", src))), src
        scripts[out] = set(re.findall(r"^type Output = \{(.*)\};$", src, re.M)[0].replace(" ", "").split(";"))
    checked = 0
    for path in plotted_paths(d):
        topic, _, fields = path.partition(".")
        if topic.startswith(SCRIPT_PREFIX):
            assert topic in scripts, path
            assert any(s.startswith(re.sub(r"\[\d+\]$", "", fields) + ":") for s in scripts[topic]), path
        else:
            assert topic in project_topics(), path
            assert not fields or field_exists(project_topics()[topic], fields.split(".")), path
        checked += 1
    assert checked >= 20


def test_the_force_limits_are_paper_yamls():
    src = next(n["sourceCode"] for n in layout()["userNodes"].values() if "F_MIN" in n["sourceCode"])
    force = load_scenario("paper").force
    assert float(re.search(r"const F_MIN = ([\d.]+);", src).group(1)) == force.f_min
    assert float(re.search(r"const F_MAX = ([\d.]+);", src).group(1)) == force.f_max
