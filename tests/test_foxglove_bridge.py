"""The Foxglove bridge in a running graph: `run_graph --lockstep --foxglove PORT` serves every project
topic to a client speaking the Foxglove WebSocket protocol (v1 framing; the SDK's server names it
foxglove.sdk.v1), with ros2msg schemas complete enough to decode the CDR it forwards on their own.

The client here is tornado's WebSocket client (tornado is in the pinned set); it does what the
Foxglove app does: read serverInfo and the advertised channels, subscribe, and decode binary
messageData frames (opcode 0x01, uint32 subscription id, uint64 log time, CDR payload)."""

import asyncio
import json
import signal
import socket
import struct
import subprocess
import sys
import time

import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from topic_names import absolute, project_topics

from uvms_bringup import foxglove_bridge, run_graph
from uvms_ros_common import msg_conversions as mc
from uvms_ros_common import topics

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]  # what the Foxglove app offers
MESSAGE_DATA = 0x01


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def decode_with_schema(channel, payload):
    """Deserialize a CDR payload with a typestore that knows only what the channel's schema says."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(channel["schema"], channel["schemaName"]))
    return store.deserialize_cdr(payload, channel["schemaName"])


async def foxglove_session(port, wanted, deadline, expected=()):
    """Connect, collect advertised channels until every wanted topic is there, subscribe to those,
    return ({topic: channel}, {topic: [(log_time, payload)]}) once each has sent a message and every
    expected topic is advertised (the bridge advertises what its graph polls have found: on a busy
    machine a publisher can be found seconds after data flows on the wanted topics), or at the deadline."""
    from tornado.websocket import websocket_connect

    while True:  # the bridge starts with the graph
        try:
            ws = await websocket_connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS)
            break
        except (ConnectionError, OSError):
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.3)
    assert ws.selected_subprotocol in SUBPROTOCOLS
    info = json.loads(await ws.read_message())
    assert info["op"] == "serverInfo"
    # topic_of: every subscription id ever sent (a re-subscription takes a new id, and data of the old one
    # may still be on its way); a frame of an id never sent is an error of the server, said as such
    channels, received, subscribed, topic_of, next_id = {}, {}, {}, {}, [1]

    async def subscribe(names):
        for t in names:
            subscribed[t], next_id[0] = next_id[0], next_id[0] + 1
            topic_of[subscribed[t]] = t
        subs = [{"id": subscribed[t], "channelId": channels[t]["id"]} for t in names]
        await ws.write_message(json.dumps({"op": "subscribe", "subscriptions": subs}))

    while time.monotonic() < deadline:
        try:
            msg = await asyncio.wait_for(ws.read_message(), max(0.1, deadline - time.monotonic()))
        except asyncio.TimeoutError:
            break
        assert msg is not None, "the server closed the connection"
        if isinstance(msg, str):
            op = json.loads(msg)
            if op["op"] == "advertise":
                for ch in op["channels"]:
                    channels[ch["topic"]] = ch
                new = [t for t in wanted if t in channels and t not in subscribed]
                if new:
                    await subscribe(new)
            elif op["op"] == "status" and "unknown channel" in op.get("message", "").lower():
                # A subscription that crossed the channel's advertisement while the bridge was still
                # discovering (seen once in ~5 runs; the SDK answers "Unknown channel ID: N"): again.
                await asyncio.sleep(0.2)
                await subscribe([t for t in subscribed if t not in received])
        elif msg[0] == MESSAGE_DATA:
            sub_id, log_time = struct.unpack_from("<IQ", msg, 1)
            assert sub_id in topic_of, f"messageData for subscription id {sub_id}, never subscribed"
            topic = topic_of[sub_id]
            received.setdefault(topic, []).append((log_time, bytes(msg[13:])))
            if all(len(received.get(t, ())) >= 3 for t in wanted) and all(t in channels for t in expected):
                break
    ws.close()
    return channels, received


def test_the_bridge_serves_every_project_topic_with_ros2msg_schemas(tmp_path):
    port = free_port()
    cmd = [
        sys.executable,
        "-m",
        "uvms_bringup.run_graph",
        "--scenario",
        "paper",
        "--duration",
        "30",  # stopped with Ctrl-C (SIGINT) as soon as the client has what it checks
        "--lockstep",
        "--real-time-factor",
        "1",
        "--foxglove",
        str(port),
        "--output-dir",
        str(tmp_path),
        "--bag-name",
        "bag",
        "--quiet",
    ]
    graph = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wanted = [absolute(t) for t in (topics.CONTROLLER_STATUS, topics.CONTACT_TRUE, topics.CLOCK)]
    status_topic, contact_topic, clock_topic = wanted
    try:
        channels, received = asyncio.run(
            foxglove_session(port, wanted, time.monotonic() + 25.0, expected=project_topics())
        )
    finally:
        graph.send_signal(signal.SIGINT)
        out, _ = graph.communicate(timeout=60)
    assert graph.returncode == 130, out  # run_graph's code for Ctrl-C: the graph stopped cleanly
    assert "'foxglove_bridge': 0" in out, out  # the bridge's own clean stop
    for topic, type_name in project_topics().items():
        ch = channels.get(topic)
        assert ch is not None, f"{topic} not advertised; advertised: {sorted(channels)}"
        assert (ch["encoding"], ch["schemaEncoding"], ch["schemaName"]) == ("cdr", "ros2msg", type_name)
    assert "MSG: std_msgs/Header" in channels[status_topic]["schema"]  # with dependencies
    with Reader(tmp_path / "bag") as bag:  # the recorder's MCAP schemas are the same texts
        recorded = {c.topic: c.msgdef.data for c in bag.connections}
    for topic in project_topics():
        assert recorded[topic] == channels[topic]["schema"], topic
    for topic in wanted:
        assert len(received.get(topic, ())) >= 3, f"no messageData for {topic}: {sorted(received)}"
    status = decode_with_schema(channels[status_topic], received[status_topic][-1][1])
    assert status.qp_status and len(status.e) == 6 and status.cycle > 0
    assert all(-lo < e < hi for e, lo, hi in zip(status.e, status.e_lower, status.e_upper, strict=True))
    contact = decode_with_schema(channels[contact_topic], received[contact_topic][-1][1])
    assert 0.0 < contact.f < 5.0 and contact.header.frame_id
    clocks = [decode_with_schema(channels[clock_topic], p).clock for _, p in received[clock_topic]]
    ns = [c.sec * 1_000_000_000 + c.nanosec for c in clocks]
    assert ns == sorted(ns) and ns[-1] > 0
    # with use_sim_time the bridge stamps what it forwards with sim time: log time = the clock it carries
    assert [t for t, _ in received[clock_topic]][-1] == mc.leading_stamp_ns(received[clock_topic][-1][1])


def test_leading_stamp_ns_reads_both_byte_orders():
    little = b"\x00\x01\x00\x00" + struct.pack("<iI", 12, 345)
    big = b"\x00\x00\x00\x00" + struct.pack(">iI", 12, 345)
    assert mc.leading_stamp_ns(little) == mc.leading_stamp_ns(big) == 12_000_000_345
    with pytest.raises(mc.InputError):
        mc.leading_stamp_ns(little[:11])


def test_topics_to_serve_takes_new_single_typed_topics():
    graph = [("/a", ["std_msgs/msg/String"]), ("/b", ["x/msg/A", "y/msg/B"]), ("/c", ["std_msgs/msg/Bool"])]
    assert foxglove_bridge.topics_to_serve(graph, {"/a"}, False, {}, set()) == [("/a", "std_msgs/msg/String")]
    assert foxglove_bridge.topics_to_serve(graph, set(), True, {"/a": 1}, set()) == [
        ("/c", "std_msgs/msg/Bool")
    ]
    assert foxglove_bridge.topics_to_serve(graph, set(), True, {}, {"/a", "/c"}) == []


def test_run_graph_foxglove_option():
    assert run_graph.parse_args([]).foxglove is None
    assert (
        run_graph.parse_args(["--foxglove"]).foxglove
        == run_graph.FOXGLOVE_PORT
        == foxglove_bridge.DEFAULT_PORT
    )
    args = run_graph.parse_args(["--foxglove", "9001"])
    ros_args = run_graph.node_arguments(args, "/s.yaml", "paper", 5.0, "/out", "bag")
    assert next(iter(ros_args)) == "foxglove_bridge"  # started first
    assert "port:=9001" in ros_args["foxglove_bridge"] and "use_sim_time:=true" in ros_args["foxglove_bridge"]
    with pytest.raises(run_graph.UsageError, match="0..65535"):
        run_graph.parse_args(["--foxglove", "70000"])


def test_only_watched_topics_are_subscribed_and_clock_with_sim_time():
    sinks = {"/clock": False, "/a": True, "/b": False}
    assert foxglove_bridge.subscriptions_needed(sinks) == {"/a"}
    assert foxglove_bridge.subscriptions_needed(sinks, "/clock") == {"/a", "/clock"}
    assert foxglove_bridge.subscriptions_needed({"/a": False}, "/clock") == set()  # not advertised yet
