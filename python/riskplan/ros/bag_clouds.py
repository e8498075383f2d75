"""Point clouds out of ROS bags: ROS 1 (``.bag``), ROS 2 rosbag2 folders
(sqlite3 ``.db3`` or MCAP, with ``metadata.yaml``), and bare ``.mcap`` or
``.db3`` files, read through ``rosbags`` (no ROS installation).

    cloud = read_bag_cloud("drive.mcap", topic="/zed/point_cloud", time_s=12.5)
    cloud.points   # (N, 3) m, in cloud.frame
    cloud.origins  # (k, 3) m: the sensor position of each message used, in cloud.frame

Which messages: every ``sensor_msgs/PointCloud2`` message of ``topic``
(merged), or with ``time_s`` only the one whose bag time is nearest to
``time_s`` seconds after the bag's first message. ``topic`` may be left out
when the bag has exactly one PointCloud2 topic.

Frames: when the bag holds ``/tf`` or ``/tf_static`` and they link the
message's ``header.frame_id`` to a root frame (``map``, ``odom``, ...), the
points are moved into that root frame and each message's sensor origin is
the frame's position there. Without tf the points stay in the message's
frame, and ``origin`` (x, y, z in that frame, metres) must be given: a ROS
cloud in a sensor frame has its sensor at (0, 0, 0), but that frame is rarely
z-up, and the perception's ground fit needs z up.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from riskplan.errors import RiskplanError
from riskplan.ros.pointcloud2 import stamp_ns, xyz_from_message
from riskplan.ros.tf import TfBuffer

POINTCLOUD2 = ("sensor_msgs/msg/PointCloud2", "sensor_msgs/PointCloud2")
TFMESSAGE = ("tf2_msgs/msg/TFMessage", "tf2_msgs/TFMessage")
BAG_SUFFIXES = (".bag", ".mcap", ".db3")


def is_bag(path) -> bool:
    """A ROS 1 bag, a bare rosbag2 storage file, or a rosbag2 folder (with metadata.yaml)."""
    p = Path(path)
    return p.suffix.lower() in BAG_SUFFIXES or (p.is_dir() and (p / "metadata.yaml").exists())


@dataclass(frozen=True)
class BagCloud:
    """Points (N, 3) m and sensor origins (k, 3) m in ``frame``; what was read, for the user's log."""

    points: np.ndarray
    origins: np.ndarray
    frame: str
    topic: str
    n_messages: int
    stamps_ns: tuple
    dropped_nonfinite: int
    origin_source: str      # "tf" or "--origin"
    note: str = ""          # how the bag was read, when not the plain way (for the user's log)


def _reader(path: Path):
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:
        raise RiskplanError("reading ROS bags needs rosbags: pip install 'riskplan[ros]'") from None
    from riskplan.ros import typestore

    return AnyReader([path], default_typestore=typestore())


class _HumbleReader:
    """A rosbag2 read without the bag's own type definitions: every message this module reads (PointCloud2,
    TFMessage) is deserialised with ROS 2 Humble's definitions (riskplan.ros.typestore). For bags with channels
    whose definitions rosbags cannot parse (service events, ``example_interfaces/srv/AddTwoInts_Event``), which
    AnyReader refuses to open at all. ``path``: a rosbag2 folder or a bare .mcap / .db3 file."""

    def __init__(self, path: Path):
        from rosbags.rosbag2 import Reader

        from riskplan.ros import typestore

        self._reader = Reader(path)
        self._types = typestore()

    def open(self):
        self._reader.open()

    def close(self):
        self._reader.close()

    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    @property
    def connections(self):
        return self._reader.connections

    @property
    def start_time(self) -> int:
        return self._reader.start_time

    def messages(self, connections=()):
        return self._reader.messages(connections=connections)

    def deserialize(self, raw, msgtype):
        return self._types.deserialize_cdr(raw, msgtype)


class _NoMessages(RiskplanError):
    """The topic exists but yields no message (see :func:`_read_storage`)."""


def read_bag_cloud(path, topic: str | None = None, time_s: float | None = None, origin=None) -> BagCloud:
    """Read and merge the PointCloud2 messages of ``topic`` (see the module doc)."""
    path = Path(path)
    if not path.exists():
        raise RiskplanError(f"{path}: no such bag")
    if origin is not None:
        origin = np.asarray(origin, dtype=float).reshape(-1, 3)
    try:
        reader = _reader(path)
        reader.open()
    except RiskplanError:
        raise
    except Exception as e:  # noqa: BLE001 - rosbags' reader errors: a corrupt or unsupported bag
        problem = _problem(e)
        if path.suffix.lower() == ".bag":
            raise RiskplanError(f"{path}: cannot read the bag: {problem}") from None
        return _read_humble(path, topic, time_s, origin, problem)
    try:
        return _read(reader, path, topic, time_s, origin)
    except _NoMessages as e:
        return _read_storage(path, topic, time_s, origin, e)
    except RiskplanError:
        raise
    except Exception as e:  # noqa: BLE001 - rosbags' reader errors: a corrupt or unsupported bag
        raise RiskplanError(f"{path}: cannot read the bag: {_problem(e)}") from None
    finally:
        reader.close()


def _problem(e: Exception) -> str:
    first = str(e).splitlines()[0] if str(e) else ""
    return f"{type(e).__name__}: {first}"


def _read_humble(path: Path, topic, time_s, origin, problem: str) -> BagCloud:
    """The bag as :class:`_HumbleReader` reads it, after AnyReader could not open it (``problem``)."""
    try:
        with _HumbleReader(path) as reader:
            cloud = _read(reader, path, topic, time_s, origin)
    except _NoMessages as e:
        cloud = _read_storage(path, topic, time_s, origin, e, humble=True)
    except RiskplanError as e:
        raise RiskplanError(f"{e} (and the bag's own type definitions could not be read: {problem})") from None
    except Exception as e:  # noqa: BLE001 - rosbags' reader errors
        raise RiskplanError(f"{path}: cannot read the bag: {problem}; without its type definitions: "
                            f"{_problem(e)}") from None
    return replace(cloud, note=f"read with ROS 2 Humble's message definitions, as the bag's own could not be "
                               f"parsed ({problem})")


def _read_storage(path: Path, topic, time_s, origin, empty: _NoMessages, humble: bool = False) -> BagCloud:
    """A topic that metadata.yaml lists but that yields no message. rosbags matches metadata.yaml's connection,
    its QoS string included, against the storage's own, and where rosbag2 wrote the two differently (3 of
    rosbag2's own test bags) it returns nothing. Read the folder's storage files bare, with their own channels."""
    files = sorted(p for p in path.iterdir() if p.suffix.lower() in (".mcap", ".db3")) if path.is_dir() else []
    clouds = []
    for f in files:
        try:
            with (_HumbleReader(f) if humble else _reader(f)) as reader:
                clouds.append(_read(reader, path, topic, time_s, origin))
        except _NoMessages:
            continue
    if not clouds:
        raise empty
    cloud = clouds[0] if len(clouds) == 1 else _merge(clouds)
    return replace(cloud, note=f"{cloud.topic} read from the storage file{'s' if len(files) > 1 else ''} "
                               f"directly: metadata.yaml's record of it does not match the storage's "
                               f"({_listed_qos(path, cloud.topic)})")


def _listed_qos(path: Path, topic: str) -> str:
    """What metadata.yaml says of a topic's offered QoS (for the user's note)."""
    try:
        import yaml

        meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        listed = [t["topic_metadata"] for t in meta.get("topics_with_message_count", [])
                  if t["topic_metadata"]["name"] == topic]
        qos = listed[0].get("offered_qos_profiles", "") if listed else ""
        return f"its offered_qos_profiles there: {str(qos)[:80]!r}"
    except Exception:  # noqa: BLE001 - only a note
        return "metadata.yaml unreadable"


def _merge(clouds: list) -> BagCloud:
    first = clouds[0]
    return replace(first, points=np.concatenate([c.points for c in clouds]),
                   origins=_distinct([o for c in clouds for o in c.origins]),
                   n_messages=sum(c.n_messages for c in clouds),
                   stamps_ns=tuple(t for c in clouds for t in c.stamps_ns),
                   dropped_nonfinite=sum(c.dropped_nonfinite for c in clouds))


def _read(reader, path: Path, topic, time_s, origin) -> BagCloud:
    clouds = sorted({c.topic for c in reader.connections if c.msgtype in POINTCLOUD2})
    if not clouds:
        have = ", ".join(sorted(f"{c.topic} ({c.msgtype})" for c in reader.connections)) or "no topics"
        raise RiskplanError(f"{path}: no sensor_msgs/PointCloud2 topic in the bag (it has {have})")
    if topic is None:
        if len(clouds) > 1:
            raise RiskplanError(f"{path}: {len(clouds)} PointCloud2 topics, choose one with --topic: "
                                f"{', '.join(clouds)}")
        topic = clouds[0]
    elif topic not in clouds:
        raise RiskplanError(f"{path}: no PointCloud2 topic {topic!r} (PointCloud2 topics: {', '.join(clouds)})")
    tf = TfBuffer()
    tf_conns = [c for c in reader.connections if c.msgtype in TFMESSAGE and c.topic in ("/tf", "/tf_static")]
    for conn, _, raw in (reader.messages(connections=tf_conns) if tf_conns else ()):  # [] would mean every topic
        tf.add(reader.deserialize(raw, conn.msgtype), static=conn.topic == "/tf_static")
    conns = [c for c in reader.connections if c.topic == topic]
    entries = [(t, conn, raw) for conn, t, raw in reader.messages(connections=conns)]
    if not entries:
        raise _NoMessages(f"{path}: topic {topic} has no messages")
    if time_s is not None:
        target = reader.start_time + int(round(time_s * 1e9))
        entries = [min(entries, key=lambda e: abs(e[0] - target))]
    points, origins, stamps, roots = [], [], [], set()
    for t, conn, raw in entries:
        msg = reader.deserialize(raw, conn.msgtype)
        stamp = stamp_ns(msg.header) or t  # an unstamped message: its bag time
        pts = xyz_from_message(msg)
        root, T = tf.to_root(msg.header.frame_id, stamp)
        if root != msg.header.frame_id.lstrip("/"):
            pts = pts @ T[:3, :3].T + T[:3, 3]
            origins.append(T[:3, 3])
        elif origin is None:
            raise RiskplanError(
                f"{path}: no /tf links frame {msg.header.frame_id!r} of {topic} to a world frame; give the sensor "
                "position in that frame with --origin X Y Z (m, z up)")
        roots.add(root)
        points.append(pts)
        stamps.append(stamp)
    if len(roots) > 1:
        raise RiskplanError(f"{path}: the messages of {topic} resolve to different frames ({', '.join(sorted(roots))})")
    pts = np.concatenate(points)
    finite = np.all(np.isfinite(pts), axis=1)
    if not finite.any():
        raise RiskplanError(f"{path}: all {len(pts)} points of {topic} are non-finite (NaN or inf)")
    source = "tf" if origins and origin is None else "--origin"
    return BagCloud(points=pts[finite], origins=origin if origin is not None else _distinct(origins),
                    frame=roots.pop(), topic=topic, n_messages=len(entries), stamps_ns=tuple(stamps),
                    dropped_nonfinite=int((~finite).sum()), origin_source=source)


def _distinct(rows) -> np.ndarray:
    """The rows in first-seen order, repeats (a parked sensor) dropped."""
    out = []
    for r in rows:
        if not any(np.array_equal(r, o) for o in out):
            out.append(r)
    return np.array(out)


def write_cloud_bag(path, clouds, origins, frame: str = "map", sensor_frame: str = "sensor",
                    topic: str = "/points", start_ns: int = 1_700_000_000_000_000_000, period_s: float = 0.1) -> Path:
    """Write captures as a rosbag2 folder (MCAP) the way a rover records them: each cloud (N_i, 3), given in
    ``frame``, is stored in ``sensor_frame`` (translated by its origin (3,), m, no rotation) on ``topic``, with
    the ``frame -> sensor_frame`` transform on ``/tf`` at the same stamp. ``period_s`` apart, from ``start_ns``."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from riskplan.ros import BAG_VERSION, typestore
    from riskplan.ros.pointcloud2 import header, message_from_xyz

    ts = typestore()
    T = ts.types
    path = Path(path)
    origins = np.asarray(origins, dtype=float).reshape(-1, 3)
    if len(origins) != len(clouds):
        raise RiskplanError(f"write_cloud_bag: {len(clouds)} clouds but {len(origins)} origins")
    with Writer(path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP) as w:
        c_cloud = w.add_connection(topic, "sensor_msgs/msg/PointCloud2", typestore=ts)
        c_tf = w.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=ts)
        for i, (pts, o) in enumerate(zip(clouds, origins)):
            t = start_ns + int(round(i * period_s * 1e9))
            tr = T["geometry_msgs/msg/TransformStamped"](
                header=header(frame, t, ts), child_frame_id=sensor_frame,
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](x=float(o[0]), y=float(o[1]), z=float(o[2])),
                    rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))
            w.write(c_tf, t, ts.serialize_cdr(T["tf2_msgs/msg/TFMessage"](transforms=[tr]), "tf2_msgs/msg/TFMessage"))
            msg = message_from_xyz(np.asarray(pts, dtype=float) - o, sensor_frame, t, ts)
            w.write(c_cloud, t, ts.serialize_cdr(msg, "sensor_msgs/msg/PointCloud2"))
    return path
