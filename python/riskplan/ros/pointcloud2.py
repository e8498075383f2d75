"""``sensor_msgs/PointCloud2`` <-> (N, 3) float64 points (m).

Reading honours the message's layout as REP 2002 / sensor_msgs define it:
the x, y, z fields may have any numeric datatype and offset, points may be
padded (``point_step``), rows may be padded (``row_step``, for organised
clouds with ``height > 1``), and the data may be big-endian. Non-finite
points are kept here; :func:`riskplan.perception.read_cloud` and the bag
reader drop and count them.
"""

from __future__ import annotations

import numpy as np

from riskplan.errors import RiskplanError

# sensor_msgs/PointField datatypes -> numpy kinds (without byte order)
DATATYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def xyz_from_message(msg) -> np.ndarray:
    """(height * width, 3) float64 points of a PointCloud2 message."""
    fields = {f.name: f for f in msg.fields}
    missing = [c for c in ("x", "y", "z") if c not in fields]
    if missing:
        raise RiskplanError(f"PointCloud2 lacks field(s) {', '.join(missing)} (has: {', '.join(fields) or 'none'})")
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for c in ("x", "y", "z"):
        f = fields[c]
        if f.datatype not in DATATYPES:
            raise RiskplanError(f"PointCloud2 field {c}: unknown datatype {f.datatype}")
        names.append(c)
        formats.append(order + DATATYPES[f.datatype])
        offsets.append(f.offset)
    if msg.point_step <= 0:
        raise RiskplanError(f"PointCloud2: point_step must be > 0, got {msg.point_step}")
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": msg.point_step})
    if max(o + dtype.fields[c][0].itemsize for c, o in zip(names, offsets)) > msg.point_step:
        raise RiskplanError("PointCloud2: the x, y, z fields run past point_step")
    data = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    height, width = int(msg.height), int(msg.width)
    row_step = int(msg.row_step) or width * msg.point_step
    if row_step < width * msg.point_step or len(data) < (height - 1) * row_step + width * msg.point_step:
        raise RiskplanError(f"PointCloud2: {len(data)} data bytes do not hold {height} x {width} points "
                            f"(point_step {msg.point_step}, row_step {row_step})")
    rows = []
    for r in range(height):  # rows may be padded: take each row's first width * point_step bytes
        row = data[r * row_step: r * row_step + width * msg.point_step]
        rows.append(row.view(dtype))
    pts = np.concatenate(rows) if rows else np.zeros(0, dtype=dtype)
    return np.stack([pts[c].astype(np.float64) for c in ("x", "y", "z")], axis=1)


def message_from_xyz(points: np.ndarray, frame_id: str, stamp_ns: int, typestore):
    """An unorganised (height 1), dense, little-endian float32 x y z PointCloud2 of (N, 3) points (m)."""
    pts = np.ascontiguousarray(np.asarray(points, dtype="<f4"))
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise RiskplanError(f"points: expected (N, 3), got shape {pts.shape}")
    T = typestore.types
    field = T["sensor_msgs/msg/PointField"]
    fields = [field(name=c, offset=4 * i, datatype=field.FLOAT32, count=1) for i, c in enumerate("xyz")]
    return T["sensor_msgs/msg/PointCloud2"](
        header=header(frame_id, stamp_ns, typestore), height=1, width=len(pts), fields=fields, is_bigendian=False,
        point_step=12, row_step=12 * len(pts), data=pts.view(np.uint8).ravel(),
        is_dense=bool(np.isfinite(pts).all()))


def header(frame_id: str, stamp_ns: int, typestore):
    """A std_msgs/Header at ``stamp_ns`` nanoseconds (ROS time)."""
    T = typestore.types
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame_id)


def stamp_ns(hdr) -> int:
    """Nanoseconds of a std_msgs/Header's stamp (ROS 1 headers have ``sec``/``nanosec`` through rosbags too)."""
    return int(hdr.stamp.sec) * 1_000_000_000 + int(hdr.stamp.nanosec)
