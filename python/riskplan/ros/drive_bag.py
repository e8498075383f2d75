"""A drive as a rosbag2 (MCAP storage, metadata version 8, which ROS 2 Humble reads; docs/ros.md), for
Foxglove, RViz and ``ros2 bag play``. Poses are in the frame ``map`` (the scenario's workspace frame, metres,
z = 0); mission time t is ROS time ``start_ns`` + t.

=================================  ===============================  ===============================================
topic                              type                             content
=================================  ===============================  ===============================================
/riskplan/driving/odom_true          nav_msgs/Odometry                the plant's state at every controller step
/riskplan/driving/odom_believed      nav_msgs/Odometry                the state the rover believed it was in, likewise
/riskplan/driving/plan               nav_msgs/Path                    each adopted route ahead, when it was adopted
/riskplan/driving/obstacles          visualization_msgs/MarkerArray   the map of each cycle (as /riskplan/obstacles
                                                                    of riskplan.ros.plan_bag; unknown space too)
/riskplan/driving/map                nav_msgs/OccupancyGrid           the map of each cycle's RiskMap (0..100)
/riskplan/driving/points             sensor_msgs/PointCloud2          each capture, in the frame ``camera``
/tf                                tf2_msgs/TFMessage               map -> camera (the believed camera origin, the
                                                                    cloud's registration) and map -> base_link
                                                                    (believed), at each capture
=================================  ===============================  ===============================================
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from riskplan.ros import BAG_VERSION, typestore
from riskplan.ros.plan_bag import FRAME, _Messages, _ns
from riskplan.ros.pointcloud2 import header, message_from_xyz
from riskplan.scenario.loader import scenario_from_dict

TOPICS = {
    "odom_true": ("/riskplan/driving/odom_true", "nav_msgs/msg/Odometry"),
    "odom_believed": ("/riskplan/driving/odom_believed", "nav_msgs/msg/Odometry"),
    "plan": ("/riskplan/driving/plan", "nav_msgs/msg/Path"),
    "obstacles": ("/riskplan/driving/obstacles", "visualization_msgs/msg/MarkerArray"),
    "map": ("/riskplan/driving/map", "nav_msgs/msg/OccupancyGrid"),
    "points": ("/riskplan/driving/points", "sensor_msgs/msg/PointCloud2"),
    "tf": ("/tf", "tf2_msgs/msg/TFMessage"),
}


def _transform(ts, t_ns, child, xyz, yaw=0.0):
    T = ts.types
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(FRAME, t_ns, ts), child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2])),
            rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))))


def write_drive_bag(folder, result, start_ns: int = 1_700_000_000_000_000_000, map_resolution: float = 0.05) -> Path:
    """Write a riskplan.driving.DriveResult as a rosbag2 folder (MCAP, version 8); the folder must not exist."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = typestore()
    m = _Messages(ts)
    folder = Path(folder)
    events = []
    for key, rows in (("odom_true", result.true_path), ("odom_believed", result.believed_path)):
        events += [(start_ns + _ns(r[0]), key, m.odometry(start_ns + _ns(r[0]), r[1:])) for r in rows]
    for p in result.plans:
        t_ns = start_ns + _ns(p["t"])
        plan = m.path(np.asarray(p["dense"]), start_ns)
        plan.header = header(FRAME, t_ns, ts)
        events.append((t_ns, "plan", plan))
    for c, doc in zip(result.cycles, result.maps):
        if not doc:
            continue
        t_ns = start_ns + _ns(c["t"])
        scenario = scenario_from_dict(doc, source="drive map")
        events.append((t_ns, "obstacles", m.obstacles(scenario, t_ns)))
        events.append((t_ns, "map", m.occupancy(scenario, t_ns, map_resolution)))
    believed = result.believed_path
    for c in result.captures:
        t_ns = start_ns + _ns(c.t)
        pose = believed[min(np.searchsorted(believed[:, 0], c.t - 1e-9), len(believed) - 1)]
        tf = ts.types["tf2_msgs/msg/TFMessage"](transforms=[_transform(ts, t_ns, "camera", c.origin),
                                                            _transform(ts, t_ns, "base_link",
                                                                       (pose[1], pose[2], 0.0), pose[3])])
        events.append((t_ns, "tf", tf))
        events.append((t_ns, "points", message_from_xyz(c.points - c.origin, "camera", t_ns, ts)))
    with Writer(folder, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {key: w.add_connection(topic, msgtype, typestore=ts) for key, (topic, msgtype) in TOPICS.items()}
        order = {key: i for i, key in enumerate(TOPICS)}
        for t_ns, key, msg in sorted(events, key=lambda e: (e[0], order[e[1]])):
            w.write(conns[key], t_ns, ts.serialize_cdr(msg, TOPICS[key][1]))
    return folder


__all__ = ["TOPICS", "write_drive_bag"]
