"""Reading rosbag2 MCAP recordings of the UVMS graph into numpy arrays (rosbags, no rclpy).

One entry point for every analysis tool:

    bag = open_bag(path, required=(topics.TAU, ...))   # validates, raises BagError
    data = bag.read([topics.TAU, "/uvms/controller_status"])   # {topic as asked: TopicData}
    data[topics.TAU].stamp_s, .log_s, .msgs

Names: a bag holds absolute topic names. A relative (project) name is resolved in the bag's namespace:
the one namespace whose topics are the project's (``/uvms`` for a default graph, ``/NS`` for a graph run
under ``run_graph --namespace NS``), or the one given (``open_bag(path, namespace=...)``, the tools'
``--namespace``) when a bag holds several graphs. Absolute names are taken as they are.

Times: every TopicData holds both the header stamp (``stamp_ns``: the time the publisher put in the
message, sim time when ``use_sim_time``) and the bag log time (``log_ns``: when the recorder received
it, wall time). /clock has no header; its ``stamp_ns`` is ``clock.clock``. Messages without either get
``stamp_ns`` = ``log_ns``.

Message types: standard types come from the rosbags ROS 2 Jazzy store; uvms_msgs types are taken from
the definitions embedded in the bag (so old bags stay readable after a .msg change) and, for any type the
bag does not describe, from the uvms_msgs .msg files (ament index share dir, else the source tree).

Errors: everything that makes a bag unusable raises BagError with a message naming the path and what
is wrong (not a directory, no metadata.yaml, truncated/corrupt MCAP, zero messages, missing topics).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from rosbags.interfaces import Nodetype
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from uvms_ros_common import topics
from uvms_ros_common.topics import PROJECT_TOPICS as TOPIC_TYPES
from uvms_scenario.scenario import Scenario, load_scenario


class BagError(Exception):
    """A recording that cannot be analysed; the message names the bag and what is wrong."""


# --------------------------------------------------------------------------------------------- types


def uvms_msg_dir() -> Path:
    """Directory holding uvms_msgs/msg/*.msg: ament index share dir, else the source tree."""
    candidates = []
    try:
        candidates.append(Path(get_package_share_directory("uvms_msgs")) / "msg")
    except PackageNotFoundError:  # not installed: the source tree
        pass
    root = os.environ.get("UVMS_REPO_ROOT")
    if root:
        candidates.append(Path(root) / "ros2_ws" / "src" / "uvms_msgs" / "msg")
    # source layout: ros2_ws/src/uvms_analysis/uvms_analysis/bagio.py -> ros2_ws/src/uvms_msgs/msg
    candidates.append(Path(__file__).resolve().parents[2] / "uvms_msgs" / "msg")
    for c in candidates:
        if c.is_dir() and any(c.glob("*.msg")):
            return c
    raise BagError(
        "cannot find the uvms_msgs message definitions (*.msg); looked in: "
        + ", ".join(str(c) for c in candidates)
    )


def uvms_types_from_files(msg_dir: Path | None = None) -> dict:
    """rosbags Typesdict of every uvms_msgs/msg/*.msg."""
    msg_dir = msg_dir or uvms_msg_dir()
    types: dict = {}
    for f in sorted(Path(msg_dir).glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"uvms_msgs/msg/{f.stem}"))
    return {k: v for k, v in types.items() if k.startswith("uvms_msgs/")}


def make_typestore(extra: dict | None = None):
    """ROS 2 Jazzy typestore with the uvms_msgs types registered (extra overrides the .msg files)."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    try:
        types.update(uvms_types_from_files())
    except BagError:
        if not extra:
            raise
    types.update(extra or {})
    ts.register(types)
    return ts


def register_installed_type(ts, type_name: str) -> None:
    """Register pkg/msg/Name in the typestore, with every type it uses that the store lacks, from the
    installed share/<pkg>/msg/<Name>.msg files (ament index). BagError if a definition is missing."""
    todo, types = [type_name], {}
    while todo:
        name = todo.pop()
        if name in ts.fielddefs or name in types:
            continue
        try:
            pkg, kind, short = name.split("/")
            text = (Path(get_package_share_directory(pkg)) / kind / f"{short}.msg").read_text()
        except Exception as exc:  # not pkg/msg/Name, package not installed, no .msg file
            raise BagError(f"no message definition for {name} ({type(exc).__name__}: {exc})") from None
        found = get_types_from_msg(text, name)
        types.update(found)
        for _, fields in found.values():
            for _, desc in fields:
                while desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                    desc = desc[1][0]
                if desc[0] == Nodetype.NAME:
                    todo.append(desc[1])
    ts.register(types)


def message_definition(ts, type_name: str) -> tuple[str, str]:
    """(text, encoding) of pkg/msg/Name: the full definition with every type it uses, as MCAP's ros2
    profile stores it in a schema (encoding 'ros2msg', or 'ros2idl' for IDL-only types). What the
    recorder writes into the bag and the Foxglove bridge advertises; registers the type from the
    installed .msg files first if the typestore lacks it (BagError if there is none)."""
    if type_name not in ts.fielddefs:
        register_installed_type(ts, type_name)
    text, _ = ts.generate_msgdef(type_name, ros_version=2)
    return text, ("ros2idl" if text.startswith("=" * 80 + "\nIDL: ") else "ros2msg")


# ---------------------------------------------------------------------------------------- reading


@dataclass
class TopicData:
    """Messages of one topic in log-time order, with both time bases."""

    topic: str
    msgtype: str
    log_ns: np.ndarray  # int64, bag log time (recorder receive time, wall clock)
    stamp_ns: np.ndarray  # int64, header.stamp (or clock.clock for /clock)
    msgs: list = field(repr=False)

    def __len__(self) -> int:
        return len(self.msgs)

    @property
    def log_s(self) -> np.ndarray:
        return self.log_ns.astype(np.float64) * 1e-9

    @property
    def stamp_s(self) -> np.ndarray:
        return self.stamp_ns.astype(np.float64) * 1e-9

    def field(self, path: str, dtype=np.float64) -> np.ndarray:
        """Stack attribute `path` (dotted, e.g. 'wrench.force.x') of every message into an array.

        Fixed-size arrays give shape (N, k); variable-length arrays of unequal length are padded with NaN.
        """
        vals = [_getattr_path(m, path) for m in self.msgs]
        if not vals:
            return np.zeros((0,), dtype=dtype)
        if isinstance(vals[0], (np.ndarray, list, tuple)):
            rows = [np.asarray(v, dtype=dtype).ravel() for v in vals]
            width = max((r.size for r in rows), default=0)
            if all(r.size == width for r in rows):
                return np.vstack(rows) if width else np.zeros((len(rows), 0), dtype=dtype)
            out = np.full((len(rows), width), np.nan, dtype=np.float64)
            for i, r in enumerate(rows):
                out[i, : r.size] = r
            return out
        return np.asarray(vals, dtype=dtype)

    def strings(self, path: str) -> list:
        return [_getattr_path(m, path) for m in self.msgs]


def _getattr_path(obj, path: str):
    for p in path.split("."):
        obj = getattr(obj, p)
    return obj


def time_to_ns(t) -> int:
    """builtin_interfaces/Time -> int nanoseconds."""
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def _stamp_of(msg, log_ns: int) -> int:
    h = getattr(msg, "header", None)
    if h is not None and hasattr(h, "stamp"):
        return time_to_ns(h.stamp)
    c = getattr(msg, "clock", None)
    if c is not None and hasattr(c, "sec"):
        return time_to_ns(c)
    return log_ns


class Bag:
    """An opened, validated rosbag2 directory. Use open_bag()."""

    def __init__(
        self,
        path: Path,
        reader,
        typestore,
        topic_counts: dict,
        topic_types: dict,
        start_ns: int,
        end_ns: int,
        namespace: str = topics.DEFAULT_NAMESPACE,
    ):
        self.path = path
        self.namespace = namespace  # where the relative project names resolve
        self._reader = reader
        self.typestore = typestore
        self.topic_counts = topic_counts  # {topic: message count} (from the bag index)
        self.topic_types = topic_types  # {topic: msgtype}
        self.start_ns = start_ns
        self.end_ns = end_ns

    @property
    def duration_wall_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9

    @property
    def scenario_path(self) -> Path:
        return self.path / "scenario.yaml"

    def name(self, topic: str) -> str:
        """The absolute name of a topic in this bag (relative names resolved in its namespace)."""
        return topics.absolute(topic, self.namespace)

    def has(self, topic: str) -> bool:
        return self.topic_counts.get(self.name(topic), 0) > 0

    def read(self, names: Iterable[str]) -> dict:
        """{name as asked: TopicData} for each requested topic present in the bag (absent ones skipped)."""
        asked = {self.name(t): t for t in names if self.name(t) in self.topic_types}
        conns = [c for c in self._reader.connections if c.topic in asked]
        buf = {t: ([], [], []) for t in asked}
        try:
            for conn, log_ns, raw in self._reader.messages(connections=conns):
                msg = self.typestore.deserialize_cdr(raw, conn.msgtype)
                lg, st, ms = buf[conn.topic]
                lg.append(int(log_ns))
                st.append(_stamp_of(msg, int(log_ns)))
                ms.append(msg)
        except BagError:
            raise
        except Exception as exc:  # corrupt chunk, CDR mismatch, truncated data
            raise BagError(
                f"{self.path}: cannot read messages ({type(exc).__name__}: {exc}); "
                "the recording is corrupt or cut short"
            ) from exc
        out = {}
        for t, (lg, st, ms) in buf.items():
            lg_a = np.asarray(lg, dtype=np.int64)
            order = np.argsort(lg_a, kind="stable")
            out[asked[t]] = TopicData(
                t,
                self.topic_types[t],
                lg_a[order],
                np.asarray(st, dtype=np.int64)[order],
                [ms[i] for i in order],
            )
        return out

    def iter_raw(self, names: Sequence[str]):
        """Yield (absolute topic, msgtype, log_ns, raw_cdr_bytes) in log-time order (for replay)."""
        wanted = {self.name(t) for t in names}
        conns = [c for c in self._reader.connections if c.topic in wanted]
        try:
            for conn, log_ns, raw in self._reader.messages(connections=conns):
                yield conn.topic, conn.msgtype, int(log_ns), bytes(raw)
        except Exception as exc:
            raise BagError(
                f"{self.path}: cannot read messages ({type(exc).__name__}: {exc}); "
                "the recording is corrupt or cut short"
            ) from exc

    def close(self) -> None:
        try:
            self._reader.close()
        except Exception:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _check_directory(path: Path) -> None:
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    if not path.is_dir():
        hint = " (pass the bag directory, not the .mcap file inside it)" if path.suffix == ".mcap" else ""
        raise BagError(f"{path}: not a rosbag2 directory{hint}")
    meta = path / "metadata.yaml"
    mcaps = sorted(p.name for p in path.glob("*.mcap"))
    if not meta.is_file():
        if mcaps:
            raise BagError(
                f"{path}: metadata.yaml is missing (found {', '.join(mcaps)}): the bag was cut short "
                "or the recorder did not finish; rosbag2 writes metadata.yaml when recording stops "
                "(`ros2 bag reindex` can rebuild it)"
            )
        raise BagError(f"{path}: not a rosbag2 directory (no metadata.yaml and no .mcap file)")


def _bag_msgdef_types(reader) -> dict:
    """uvms_msgs types from the message definitions embedded in the bag (may be empty)."""
    types: dict = {}
    for c in reader.connections:
        if not c.msgtype.startswith("uvms_msgs/"):
            continue
        md = getattr(c, "msgdef", None)
        data = getattr(md, "data", None) if md is not None else None
        if not data:
            continue
        fmt = str(getattr(md, "format", "MSG"))
        if "IDL" in fmt.upper():
            continue
        try:
            t = get_types_from_msg(data, c.msgtype)
        except Exception:
            continue
        types.update({k: v for k, v in t.items() if k.startswith("uvms_msgs/")})
    return types


def bag_namespace(topic_types: dict, namespace=None) -> str:
    """The namespace the project's relative names resolve in (pure): ``namespace`` when given, else the
    one namespace holding project topics (the default one when there is none); BagError if several."""
    if namespace is not None:
        return topics.normalize_namespace(namespace)
    found = topics.namespaces_of(topic_types)
    if len(found) > 1:
        raise BagError(
            f"the bag holds the project's topics in several namespaces ({', '.join(found)}): "
            "pick one with --namespace"
        )
    return found[0] if found else topics.DEFAULT_NAMESPACE


def open_bag(path, required: Sequence[str] = (), namespace=None) -> Bag:
    """Open and validate a rosbag2 MCAP directory; raise BagError naming what is wrong.

    required: topics that must be present with at least one message; all missing ones are named.
    namespace: where relative names resolve (default: found from the bag, see bag_namespace).
    """
    path = Path(path)
    _check_directory(path)
    reader = Reader(path)
    try:
        reader.open()
    except Exception as exc:
        msg = str(exc)
        low = msg.lower()
        if (
            "magic" in low
            or "footer" in low
            or "summary" in low
            or "truncat" in low
            or "unexpected end" in low
        ):
            raise BagError(
                f"{path}: the MCAP file is truncated or corrupt ({msg}): no valid footer/summary, "
                "the recording was cut short"
            ) from exc
        raise BagError(f"{path}: cannot open the bag ({type(exc).__name__}: {msg})") from exc
    try:
        counts = {t: int(info.msgcount) for t, info in reader.topics.items()}
        types = {t: info.msgtype for t, info in reader.topics.items()}
        total = sum(counts.values())
        if total == 0 or reader.message_count == 0:
            raise BagError(
                f"{path}: the bag holds zero messages (recording cut short or nothing was published)"
            )
        try:
            ns = bag_namespace(types, namespace)
        except BagError as exc:
            raise BagError(f"{path}: {exc}") from None
        required = [topics.absolute(t, ns) for t in required]
        missing = [t for t in required if counts.get(t, 0) == 0]
        if missing:
            present = ", ".join(f"{t} ({n})" for t, n in sorted(counts.items())) or "none"
            raise BagError(f"{path}: missing required topic(s): {', '.join(missing)}; present: {present}")
        expected = {topics.absolute(t, ns): type_name for t, type_name in TOPIC_TYPES.items()}
        wrong = [
            f"{t} is {types[t]}, expected {expected[t]}"
            for t in required
            if t in expected and types.get(t) != expected[t]
        ]
        if wrong:
            raise BagError(f"{path}: wrong message type: " + "; ".join(wrong))
        typestore = make_typestore(_bag_msgdef_types(reader))
        return Bag(path, reader, typestore, counts, types, int(reader.start_time), int(reader.end_time), ns)
    except BagError:
        reader.close()
        raise
    except Exception as exc:
        reader.close()
        raise BagError(f"{path}: cannot open the bag ({type(exc).__name__}: {exc})") from exc


def bag_scenario(bag_dir) -> tuple[Scenario | None, str | None]:
    """The bag's scenario.yaml as a validated Scenario: (Scenario, None), or (None, warning) when the file
    is missing or does not load and validate (then the scenario's f_d(t), limits and bounds are unknown
    to the analysis). Never raises."""
    p = Path(bag_dir) / "scenario.yaml"
    if not p.is_file():
        return None, f"{p} not found: scenario parameters unknown, bounds taken from the status messages only"
    try:
        return load_scenario(str(p)), None
    except Exception as exc:  # ScenarioError (one line) or anything a malformed file provokes
        text = " ".join(str(exc).split()) or type(exc).__name__
        return None, (
            f"{p} does not validate ({text}): scenario parameters unknown (f_d(t), force limits), bounds "
            "taken from the status messages only"
        )
