"""A plan as a rosbag2 (MCAP storage) that Foxglove opens and ``ros2 bag play``
replays into RViz. All poses are in the frame ``map`` (the scenario's
workspace frame, metres, z = 0); the plan starts at ROS time ``start_ns``.

Topics (the message choice is the documented interface):

==========================  ===============================  ======================================================
topic                       type                             content
==========================  ===============================  ======================================================
/riskplan/path              nav_msgs/Path                    every nominal substep of ``dense``, each pose stamped
                                                             at start + t; yaw = theta. One message at start.
/riskplan/knots             nav_msgs/Path                    the K + 1 knots of ``states``, stamped at their times.
/riskplan/state             nav_msgs/Odometry                one per knot, at its time: pose (x, y, theta), twist
                                                             linear.x = v_x (m/s), angular.z = omega (rad/s);
                                                             child_frame_id ``base_link``.
/riskplan/cmd               geometry_msgs/TwistStamped       one per edge, at its start: linear.x = v_cmd (m/s),
                                                             angular.z = omega_cmd (rad/s), held for the edge.
/riskplan/obstacles         visualization_msgs/MarkerArray   per obstacle: ns ``nominal`` (filled footprint),
                                                             ``sigma_outer`` / ``sigma_inner`` (boundary +- sigma,
                                                             line strips), ``label`` (text, sigma in m).
/riskplan/risk_map          nav_msgs/OccupancyGrid           RiskMap cells, 0..100 = round(100 value); cells where
                                                             the rover disc overlaps an obstacle are 100 (as
                                                             riskplan.ros.map_server.map_cells).
==========================  ===============================  ======================================================

The one-shot topics (path, knots, obstacles, risk_map) are offered with
transient-local durability, as a latched map is, so a late subscriber
(RViz's Map display) still receives them during ``ros2 bag play``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from riskplan.errors import RiskplanError
from riskplan.ros import BAG_VERSION, typestore
from riskplan.ros.map_server import map_cells
from riskplan.ros.pointcloud2 import header
from riskplan.scenario.model import CircleObstacle, Scenario
from riskplan.scenario.outline import obstacle_outline

FRAME = "map"
TOPICS = {
    "path": ("/riskplan/path", "nav_msgs/msg/Path"),
    "knots": ("/riskplan/knots", "nav_msgs/msg/Path"),
    "state": ("/riskplan/state", "nav_msgs/msg/Odometry"),
    "cmd": ("/riskplan/cmd", "geometry_msgs/msg/TwistStamped"),
    "obstacles": ("/riskplan/obstacles", "visualization_msgs/msg/MarkerArray"),
    "risk_map": ("/riskplan/risk_map", "nav_msgs/msg/OccupancyGrid"),
}
LATCHED = ("path", "knots", "obstacles", "risk_map")


class _Messages:
    """Message constructors over one typestore."""

    def __init__(self, ts):
        self.ts, self.T = ts, ts.types

    def point(self, x=0.0, y=0.0, z=0.0):
        return self.T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z))

    def pose(self, x, y, yaw):
        q = self.T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        return self.T["geometry_msgs/msg/Pose"](position=self.point(x, y), orientation=q)

    def vector(self, x=0.0, y=0.0, z=0.0):
        return self.T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def twist(self, v, omega):
        return self.T["geometry_msgs/msg/Twist"](linear=self.vector(v), angular=self.vector(z=omega))

    def path(self, rows, t0_ns):
        """rows (N, >= 4) [t, x, y, theta, ...]."""
        poses = [self.T["geometry_msgs/msg/PoseStamped"](header=header(FRAME, t0_ns + _ns(r[0]), self.ts),
                                                          pose=self.pose(r[1], r[2], r[3])) for r in rows]
        return self.T["nav_msgs/msg/Path"](header=header(FRAME, t0_ns, self.ts), poses=poses)

    def odometry(self, t_ns, state):
        cov = np.zeros(36)
        return self.T["nav_msgs/msg/Odometry"](
            header=header(FRAME, t_ns, self.ts), child_frame_id="base_link",
            pose=self.T["geometry_msgs/msg/PoseWithCovariance"](pose=self.pose(*state[:3]), covariance=cov),
            twist=self.T["geometry_msgs/msg/TwistWithCovariance"](twist=self.twist(state[3], state[4]),
                                                                  covariance=cov.copy()))

    def command(self, t_ns, control):
        return self.T["geometry_msgs/msg/TwistStamped"](header=header(FRAME, t_ns, self.ts),
                                                        twist=self.twist(control[0], control[1]))

    def color(self, r, g, b, a):
        return self.T["std_msgs/msg/ColorRGBA"](r=float(r), g=float(g), b=float(b), a=float(a))

    def marker(self, t0_ns, ns, i, kind, points=(), color=(1, 0, 0, 1), scale=(0.02, 0.02, 0.02), text="",
               position=(0.0, 0.0)):
        M = self.T["visualization_msgs/msg/Marker"]
        T = self.T
        return M(header=header(FRAME, t0_ns, self.ts), ns=ns, id=int(i), type=kind, action=M.ADD,
                 pose=self.pose(position[0], position[1], 0.0), scale=self.vector(*scale), color=self.color(*color),
                 lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False,
                 points=[self.point(*p) for p in points], colors=[], texture_resource="",
                 texture=T["sensor_msgs/msg/CompressedImage"](header=header("", 0, self.ts), format="",
                                                               data=np.zeros(0, dtype=np.uint8)),
                 uv_coordinates=[], text=text, mesh_resource="",
                 mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, dtype=np.uint8)),
                 mesh_use_embedded_materials=False)

    def obstacles(self, scenario: Scenario, t0_ns):
        M = self.T["visualization_msgs/msg/Marker"]
        markers = []
        for i, o in enumerate(scenario.obstacles):
            nominal = obstacle_outline(o, 0.0, 72)[:-1]
            centre = o.center if isinstance(o, CircleObstacle) else nominal.mean(axis=0)
            fan = [p for a, b in zip(nominal, np.roll(nominal, -1, axis=0)) for p in (centre, a, b)]
            markers.append(self.marker(t0_ns, "nominal", i, M.TRIANGLE_LIST, [(*p, 0.0) for p in fan],
                                       (0.35, 0.35, 0.35, 0.9), (1.0, 1.0, 1.0)))
            for ns, offset in (("sigma_outer", o.sigma), ("sigma_inner", -o.sigma)):
                line = obstacle_outline(o, offset, 72)
                markers.append(self.marker(t0_ns, ns, i, M.LINE_STRIP, [(*p, 0.0) for p in line],
                                           (0.84, 0.15, 0.16, 0.9), (0.01, 0.0, 0.0)))
            markers.append(self.marker(t0_ns, "label", i, M.TEXT_VIEW_FACING, (), (1, 1, 1, 1), (0.0, 0.0, 0.12),
                                       f"sigma {o.sigma:g} m", position=centre))
        return self.T["visualization_msgs/msg/MarkerArray"](markers=markers)

    def occupancy(self, scenario: Scenario, t0_ns, resolution):
        cells = map_cells(scenario, resolution)
        ny, nx = cells.shape
        info = self.T["nav_msgs/msg/MapMetaData"](
            map_load_time=header(FRAME, t0_ns, self.ts).stamp, resolution=float(resolution), width=nx, height=ny,
            origin=self.pose(0.0, 0.0, 0.0))
        data = np.rint(100.0 * cells).astype(np.int8).ravel()  # row-major from the bottom row, as OccupancyGrid
        return self.T["nav_msgs/msg/OccupancyGrid"](header=header(FRAME, t0_ns, self.ts), info=info, data=data)


def _ns(seconds: float) -> int:
    return int(round(float(seconds) * 1e9))


def _latched_qos():
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    never = QosTime(sec=0, nsec=0)
    return Qos(history=QosHistory.KEEP_LAST, depth=1, reliability=QosReliability.RELIABLE,
               durability=QosDurability.TRANSIENT_LOCAL, deadline=never, lifespan=never,
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=never,
               avoid_ros_namespace_conventions=False)


def write_plan_bag(folder, scenario: Scenario, trajectory: dict, start_ns: int,
                   map_resolution: float = 0.05) -> Path:
    """Write the plan of a ``riskplan.trajectory/1`` document (see planning.trajectory_io) on ``scenario`` as a
    rosbag2 folder (MCAP); the folder must not exist. Returns the folder."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    dense = np.asarray(trajectory["dense"], dtype=float)
    states = np.asarray(trajectory["states"], dtype=float)
    controls = np.asarray(trajectory["controls"], dtype=float)
    durations = np.asarray(trajectory["durations"], dtype=float)
    if dense.ndim != 2 or dense.shape[1] != 6 or len(states) != len(controls) + 1 or len(durations) != len(controls):
        raise RiskplanError("plan bag: the trajectory needs dense (N, 6), states (K+1, 5), controls (K, 2), "
                            f"durations (K,); got {dense.shape}, {states.shape}, {controls.shape}, {durations.shape}")
    ts = typestore()
    m = _Messages(ts)
    t_knots = np.concatenate([[0.0], np.cumsum(durations)])
    folder = Path(folder)
    with Writer(folder, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for key, (topic, msgtype) in TOPICS.items():
            qos = [_latched_qos()] if key in LATCHED else []
            conns[key] = w.add_connection(topic, msgtype, typestore=ts, offered_qos_profiles=qos)

        def put(key, t_ns, msg):
            w.write(conns[key], t_ns, ts.serialize_cdr(msg, TOPICS[key][1]))

        put("risk_map", start_ns, m.occupancy(scenario, start_ns, map_resolution))
        put("obstacles", start_ns, m.obstacles(scenario, start_ns))
        put("path", start_ns, m.path(dense, start_ns))
        put("knots", start_ns, m.path(np.column_stack([t_knots, states]), start_ns))
        events = [(start_ns + _ns(t), "state", m.odometry(start_ns + _ns(t), x)) for t, x in zip(t_knots, states)]
        events += [(start_ns + _ns(t), "cmd", m.command(start_ns + _ns(t), u)) for t, u in zip(t_knots, controls)]
        for t_ns, key, msg in sorted(events, key=lambda e: (e[0], e[1])):
            put(key, t_ns, msg)
    return folder
