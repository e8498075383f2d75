"""ROS interop (riskplan[ros]): PCD files and ROS bags in, a plan bag, a nav2 map and nav2 error codes out.

Every file here is real: written by pypcd4 and rosbags (the libraries a rover team's own tools use), or by
riskplan's CLI, and read back through the CLI or the same libraries.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

import riskplan
from riskplan.cli.main import main as cli

pypcd4 = pytest.importorskip("pypcd4")  # installed by the test set-up (scripts/setup.sh); here for a bare install
rosbags = pytest.importorskip("rosbags")

from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from riskplan.perception import perceive, read_cloud  # noqa: E402
from riskplan.ros.map_server import map_cells, read_pgm  # noqa: E402
from riskplan.ros.nav2 import STATUS_ERROR_CODES, ComputePathToPoseError, compute_path_to_pose, error_code  # noqa: E402
from riskplan.ros.pointcloud2 import header, xyz_from_message  # noqa: E402

ROS2 = get_typestore(Stores.ROS2_HUMBLE)
ROS1 = get_typestore(Stores.ROS1_NOETIC)
ORIGIN = (0.6, 3.0, 0.6)


@pytest.fixture(scope="module")
def corridor_cloud(tmp_path_factory):
    """A simulated stereo capture of the corridor scenario from ORIGIN, as an ASCII PLY: (path, points)."""
    out = tmp_path_factory.mktemp("cloud") / "corridor.ply"
    assert cli(["perceive", "simulate", "corridor", "--out", str(out), "--origin", *map(str, ORIGIN),
                "--resolution", "0.5", "--ascii"]) == 0
    pts, _ = read_cloud(out)
    return out, pts


def _obstacles(path):
    return yaml.safe_load(path.read_text())["obstacles"]


def _perceive_cli(cloud, out, *extra):
    return cli(["perceive", str(cloud), "--goal", "5.5", "3.0", "--start", "0.6", "3.0", "--out", str(out), *extra])


# -- PCD -----------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("ascii_", [True, False])
def test_pcd_round_trip_through_the_cli_gives_the_ply_scenario(tmp_path, corridor_cloud, ascii_):
    ply, _ = corridor_cloud
    pcd = tmp_path / "corridor.pcd"
    assert cli(["perceive", "simulate", "corridor", "--out", str(pcd), "--origin", *map(str, ORIGIN),
                "--resolution", "0.5", *(["--ascii"] if ascii_ else [])]) == 0
    assert ("DATA ascii" if ascii_ else "DATA binary") in pcd.read_bytes()[:400].decode("ascii", "replace")
    assert _perceive_cli(ply, tmp_path / "from_ply.yaml", "--origin", *map(str, ORIGIN)) == 0
    assert _perceive_cli(pcd, tmp_path / "from_pcd.yaml", "--origin", *map(str, ORIGIN)) == 0
    assert _obstacles(tmp_path / "from_pcd.yaml") == _obstacles(tmp_path / "from_ply.yaml")


def test_pcd_with_extra_fields_and_compression_reads_xyz(tmp_path):
    rng = np.random.default_rng(3)
    xyz = rng.uniform(-2, 2, (500, 3)).astype(np.float32)
    xyz[7] = np.nan
    intensity = rng.uniform(0, 1, (500, 1)).astype(np.float32)
    path = tmp_path / "scan.pcd"
    cloud = pypcd4.PointCloud.from_xyzi_points(np.hstack([xyz, intensity]))
    cloud.save(path, encoding=pypcd4.Encoding.BINARY_COMPRESSED)
    pts, dropped = read_cloud(path)
    assert dropped == 1
    np.testing.assert_array_equal(pts, np.delete(xyz, 7, axis=0).astype(float))


def test_bad_pcd_is_one_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.pcd"
    bad.write_text("VERSION 0.7\nFIELDS x y\n")
    assert cli(["perceive", str(bad), "--goal", "1", "1", "--out", str(tmp_path / "s.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "bad.pcd" in err and "not a valid PCD file" in err and err.count("\n") == 1


# -- PointCloud2 decoding ------------------------------------------------------------------------------------------

def _cloud_msg(ts, xyz, frame, stamp_ns, big_endian=False, pad=4, height=1, row_pad=0, dtype="f4"):
    """A PointCloud2 with intensity after x y z, `pad` bytes of padding per point and `row_pad` per row."""
    PF = ts.types["sensor_msgs/msg/PointField"]
    size = np.dtype(dtype).itemsize
    code = {"f4": PF.FLOAT32, "f8": PF.FLOAT64}[dtype]
    order = ">" if big_endian else "<"
    step = 4 * size + pad
    n = len(xyz)
    width = n // height
    rec = np.zeros(n, dtype=np.dtype({"names": ["x", "y", "z", "i"], "formats": [order + dtype] * 4,
                                      "offsets": [0, size, 2 * size, 3 * size], "itemsize": step}))
    rec["x"], rec["y"], rec["z"], rec["i"] = xyz[:, 0], xyz[:, 1], xyz[:, 2], 7.0
    rows = rec.view(np.uint8).reshape(height, width * step)
    data = np.hstack([rows, np.zeros((height, row_pad), np.uint8)]).ravel()
    fields = [PF(name=c, offset=k * size, datatype=code, count=1) for k, c in enumerate(["x", "y", "z", "intensity"])]
    if ts is ROS1:
        sec, nsec = divmod(stamp_ns, 10**9)
        stamp = ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        hdr = ts.types["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
    else:
        hdr = header(frame, stamp_ns, ts)
    kw = dict(header=hdr, height=height, width=width, fields=fields, is_bigendian=big_endian,
              point_step=step, row_step=width * step + row_pad, data=data, is_dense=True)
    return ts.types["sensor_msgs/msg/PointCloud2"](**kw)


@pytest.mark.parametrize("big_endian,dtype,height,row_pad", [(False, "f4", 1, 0), (True, "f4", 1, 0),
                                                             (False, "f8", 4, 8), (True, "f8", 2, 3)])
def test_pointcloud2_layouts_decode(big_endian, dtype, height, row_pad):
    xyz = np.random.default_rng(1).uniform(-5, 5, (40, 3)).astype(dtype)
    msg = _cloud_msg(ROS2, xyz, "s", 0, big_endian, pad=4, height=height, row_pad=row_pad, dtype=dtype)
    np.testing.assert_array_equal(xyz_from_message(msg), xyz.astype(float))


# -- bags ----------------------------------------------------------------------------------------------------------

def _transform(ts, parent, child, stamp_ns, xyz, yaw=0.0, pitch=0.0):
    T = ts.types
    # rotation yaw about z after pitch about y: q = q_z(yaw) q_y(pitch)
    cz, sz, cy, sy = math.cos(yaw / 2), math.sin(yaw / 2), math.cos(pitch / 2), math.sin(pitch / 2)
    q = T["geometry_msgs/msg/Quaternion"](x=-sz * sy, y=cz * sy, z=sz * cy, w=cz * cy)
    tr = T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](x=xyz[0], y=xyz[1], z=xyz[2]),
                                          rotation=q)
    return T["geometry_msgs/msg/TransformStamped"](header=header(parent, stamp_ns, ts), child_frame_id=child,
                                                   transform=tr)


def _rotation(yaw, pitch):
    Rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    Ry = np.array([[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0], [-math.sin(pitch), 0, math.cos(pitch)]])
    return Rz @ Ry


def test_rosbag2_sqlite3_cloud_in_a_rotated_sensor_frame_is_moved_into_the_map_frame(tmp_path, corridor_cloud):
    """A rover's recording: map -> base_link on /tf (moving), base_link -> camera on /tf_static (tilted and
    turned), the cloud in the camera frame with padded points. The CLI puts it back where the simulator made it."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    ply, world = corridor_cloud
    t0 = 1_700_000_000_000_000_000
    base = np.array([ORIGIN[0] - 0.2, ORIGIN[1], 0.0])
    cam_offset, yaw, pitch = np.array([0.2, 0.0, 0.6]), 0.3, 0.1
    R = _rotation(yaw, pitch)
    in_camera = (world - (base + cam_offset)) @ R  # p_cam = R^T (p - t): rows times R
    bag = tmp_path / "drive"
    with Writer(bag, version=8, storage_plugin=StoragePlugin.SQLITE3) as w:
        c_tf = w.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=ROS2)
        c_static = w.add_connection("/tf_static", "tf2_msgs/msg/TFMessage", typestore=ROS2)
        c_pts = w.add_connection("/zed/points", "sensor_msgs/msg/PointCloud2", typestore=ROS2)
        TF = ROS2.types["tf2_msgs/msg/TFMessage"]
        static = TF(transforms=[_transform(ROS2, "base_link", "camera", t0, cam_offset, yaw, pitch)])
        w.write(c_static, t0, ROS2.serialize_cdr(static, TF.__msgtype__))
        for k, dx in enumerate((-1.0, 0.0, 1.0)):  # the base moves; the cloud's stamp is the middle one
            moving = TF(transforms=[_transform(ROS2, "map", "base_link", t0 + k * 10**8, base + [dx, 0, 0])])
            w.write(c_tf, t0 + k * 10**8, ROS2.serialize_cdr(moving, TF.__msgtype__))
        msg = _cloud_msg(ROS2, in_camera.astype(np.float32), "camera", t0 + 10**8)
        w.write(c_pts, t0 + 10**8 + 5, ROS2.serialize_cdr(msg, msg.__msgtype__))
    assert _perceive_cli(bag, tmp_path / "from_bag.yaml") == 0
    assert _perceive_cli(ply, tmp_path / "from_ply.yaml", "--origin", *map(str, ORIGIN)) == 0
    a, b = _obstacles(tmp_path / "from_bag.yaml"), _obstacles(tmp_path / "from_ply.yaml")
    assert len(a) == len(b) > 0
    for oa, ob in zip(a, b):  # float32 in a rotated frame: the same obstacles within a millimetre
        assert oa.keys() == ob.keys()
        assert abs(oa["sigma"] - ob["sigma"]) < 2e-3
        if "circle" in oa:
            np.testing.assert_allclose(oa["circle"]["center"], ob["circle"]["center"], atol=1e-3)
            assert abs(oa["circle"]["radius"] - ob["circle"]["radius"]) < 1e-3
        else:
            assert len(oa["polygon"]) == len(ob["polygon"])
            np.testing.assert_allclose(oa["polygon"], ob["polygon"], atol=1e-3)
    from riskplan.ros.bag_clouds import read_bag_cloud
    got = read_bag_cloud(bag)
    assert got.frame == "map" and got.origin_source == "tf" and got.n_messages == 1
    np.testing.assert_allclose(got.origins, [base + cam_offset], atol=1e-12)
    np.testing.assert_allclose(got.points, world, atol=2e-5)


def test_ros1_bag_without_tf_needs_origin(tmp_path, corridor_cloud, capsys):
    from rosbags.rosbag1 import Writer

    _, world = corridor_cloud
    bag = tmp_path / "capture.bag"
    with Writer(bag) as w:
        conn = w.add_connection("/points", "sensor_msgs/msg/PointCloud2", typestore=ROS1)
        msg = _cloud_msg(ROS1, world.astype(np.float32), "odom", 1_700_000_000_000_000_000)
        w.write(conn, 1_700_000_000_000_000_000, ROS1.serialize_ros1(msg, msg.__msgtype__))
    assert _perceive_cli(bag, tmp_path / "s.yaml") == 2
    err = capsys.readouterr().err
    assert "no /tf links frame 'odom'" in err and "--origin" in err
    assert _perceive_cli(bag, tmp_path / "s.yaml", "--origin", *map(str, ORIGIN)) == 0
    assert _perceive_cli(corridor_cloud[0], tmp_path / "p.yaml", "--origin", *map(str, ORIGIN)) == 0
    assert _obstacles(tmp_path / "s.yaml") == _obstacles(tmp_path / "p.yaml")


def test_mcap_from_simulate_merges_captures_or_takes_one_by_time(tmp_path, capsys):
    out = tmp_path / "scan.mcap"
    assert cli(["perceive", "simulate", "corridor", "--out", str(out), "--origin", "0.6", "3.0", "0.6",
                "--origin", "3.0", "3.0", "0.6", "--resolution", "0.5"]) == 0
    folder = tmp_path / "scan"
    assert (folder / "metadata.yaml").exists() and (folder / "scan.mcap").exists()
    from riskplan.ros.bag_clouds import read_bag_cloud
    both = read_bag_cloud(folder)
    assert both.n_messages == 2 and both.topic == "/points"
    np.testing.assert_allclose(both.origins, [[0.6, 3.0, 0.6], [3.0, 3.0, 0.6]], atol=1e-6)
    second = read_bag_cloud(folder / "scan.mcap", time_s=0.09)  # the bare MCAP file reads too
    assert second.n_messages == 1
    np.testing.assert_allclose(second.origins, [[3.0, 3.0, 0.6]], atol=1e-6)
    assert len(second.points) < len(both.points)
    capsys.readouterr()
    assert _perceive_cli(folder, tmp_path / "merged.yaml") == 0
    assert "sensor origin(s) from tf" in capsys.readouterr().err
    assert cli(["perceive", "simulate", "corridor", "--out", str(out)]) == 2  # rosbag2 never overwrites
    assert "exists" in capsys.readouterr().err


def test_bag_topic_choice_errors_name_the_topics(tmp_path, capsys):
    from rosbags.rosbag2 import StoragePlugin, Writer

    bag = tmp_path / "two"
    with Writer(bag, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        for topic in ("/front/points", "/rear/points"):
            conn = w.add_connection(topic, "sensor_msgs/msg/PointCloud2", typestore=ROS2)
            msg = _cloud_msg(ROS2, np.ones((4, 3), np.float32), "map", 5)
            w.write(conn, 5, ROS2.serialize_cdr(msg, msg.__msgtype__))
    assert _perceive_cli(bag, tmp_path / "s.yaml", "--origin", "0", "0", "0") == 2
    assert "choose one with --topic: /front/points, /rear/points" in capsys.readouterr().err
    assert _perceive_cli(bag, tmp_path / "s.yaml", "--topic", "/points", "--origin", "0", "0", "0") == 2
    assert "no PointCloud2 topic '/points'" in capsys.readouterr().err


def _one_cloud_bag(folder, extra=None):
    """A rosbag2 MCAP holding one PointCloud2 on /points (and ``extra(writer)``'s channels)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    pts = np.random.default_rng(0).uniform(1, 2, (40, 3)).astype(np.float32)
    with Writer(folder, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/points", "sensor_msgs/msg/PointCloud2", typestore=ROS2)
        msg = _cloud_msg(ROS2, pts, "map", 5)
        w.write(conn, 5, ROS2.serialize_cdr(msg, msg.__msgtype__))
        if extra is not None:
            extra(w)
    return pts


_NEVER = "\n    sec: 2147483647\n    nsec: 4294967295"
QOS_DEPTH_5 = ("- history: 1\n  depth: 5\n  reliability: 1\n  durability: 2\n  deadline:" + _NEVER + "\n  lifespan:"
               + _NEVER + "\n  liveliness: 1\n  liveliness_lease_duration:" + _NEVER
               + "\n  avoid_ros_namespace_conventions: false")  # rosbag2's (v8) QoS string, as ros2 bag record writes


def test_a_bag_whose_metadata_qos_differs_from_the_mcaps_still_reads(tmp_path, capsys):
    """rosbags returns no messages when metadata.yaml's QoS string differs from the MCAP channel's (as on 3 of
    rosbag2's own test bags); riskplan reads the storage file's own channel and says so."""
    bag = tmp_path / "qos"
    pts = _one_cloud_bag(bag)
    meta_file = bag / "metadata.yaml"
    meta = yaml.safe_load(meta_file.read_text())
    for t in meta["rosbag2_bagfile_information"]["topics_with_message_count"]:
        t["topic_metadata"]["offered_qos_profiles"] = QOS_DEPTH_5
    meta_file.write_text(yaml.safe_dump(meta))
    with AnyReader([bag], default_typestore=ROS2) as r:  # what rosbags alone gives: nothing
        assert not list(r.messages(connections=[c for c in r.connections if c.topic == "/points"]))
    from riskplan.ros.bag_clouds import read_bag_cloud
    cloud = read_bag_cloud(bag, origin=[0, 0, 0])
    np.testing.assert_array_equal(cloud.points, pts.astype(float))
    assert "metadata.yaml" in cloud.note and "depth: 5" in cloud.note
    assert _perceive_cli(bag, tmp_path / "s.yaml", "--origin", "0", "0", "0") == 0
    assert "read from the storage file directly" in capsys.readouterr().err


SERVICE_EVENT_DEF = """service_msgs/ServiceEventInfo info
example_interfaces/srv/AddTwoInts_Request[<=1] request
example_interfaces/srv/AddTwoInts_Response[<=1] response
================================================================================
MSG: service_msgs/ServiceEventInfo
uint8 event_type
builtin_interfaces/Time stamp
char[16] client_gid
int64 sequence_number
"""


def test_a_bag_with_service_event_channels_reads_its_clouds(tmp_path, capsys):
    """rosbags cannot open a rosbag2 with service-event channels at all (it parses every channel's definition);
    riskplan reads the PointCloud2 with ROS 2 Humble's definitions and notes what could not be parsed."""
    def service(w):
        c = w.add_connection("/add_two_ints/_service_event", "example_interfaces/srv/AddTwoInts_Event",
                             msgdef=SERVICE_EVENT_DEF, rihs01="RIHS01_" + "0" * 64)
        w.write(c, 6, bytes(48))

    bag = tmp_path / "service"
    pts = _one_cloud_bag(bag, service)
    with pytest.raises(Exception):
        with AnyReader([bag], default_typestore=ROS2):
            pass
    from riskplan.ros.bag_clouds import read_bag_cloud
    cloud = read_bag_cloud(bag, origin=[0, 0, 0])
    np.testing.assert_array_equal(cloud.points, pts.astype(float))
    assert "Humble" in cloud.note
    bare = read_bag_cloud(bag / "service.mcap", origin=[0, 0, 0])  # the bare MCAP reads too, either way
    np.testing.assert_array_equal(bare.points, pts.astype(float))
    assert _perceive_cli(bag, tmp_path / "s.yaml", "--origin", "0", "0", "0") == 0
    assert "could not be parsed" in capsys.readouterr().err


# -- the plan as a bag ---------------------------------------------------------------------------------------------

def _yaw(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def test_plan_bag_matches_trajectory_json(tmp_path):
    out, bag = tmp_path / "out", tmp_path / "plan.mcap"
    assert cli(["plan", "paper", "--refiner", "none", "--max-iterations", "2000", "--seed", "2", "--no-progress",
                "--risk-budget", "1",
                "--out", str(out), "--bag", str(bag)]) == 0
    doc = json.loads((out / "trajectory.json").read_text())
    dense, states = np.array(doc["dense"]), np.array(doc["states"])
    controls, durations = np.array(doc["controls"]), np.array(doc["durations"])
    t_knots = np.concatenate([[0.0], np.cumsum(durations)])
    seen = {}
    with AnyReader([tmp_path / "plan"]) as r:
        for conn, t, raw in r.messages():
            seen.setdefault(conn.topic, []).append((t, r.deserialize(raw, conn.msgtype)))
    assert set(seen) == {"/riskplan/path", "/riskplan/knots", "/riskplan/state", "/riskplan/cmd",
                         "/riskplan/obstacles", "/riskplan/risk_map"}
    (t0, path), = seen["/riskplan/path"]
    assert path.header.frame_id == "map" and len(path.poses) == len(dense)
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses])
    np.testing.assert_array_equal(xy, dense[:, 1:3])
    yaw = np.array([_yaw(p.pose.orientation) for p in path.poses])
    np.testing.assert_allclose(np.angle(np.exp(1j * (yaw - dense[:, 3]))), 0.0, atol=1e-12)
    stamps = np.array([p.header.stamp.sec * 10**9 + p.header.stamp.nanosec for p in path.poses]) - t0
    np.testing.assert_allclose(stamps * 1e-9, dense[:, 0], atol=1e-9)
    odom = seen["/riskplan/state"]
    assert len(odom) == len(states)
    for (t, m), x, tk in zip(odom, states, t_knots):
        assert abs((t - t0) * 1e-9 - tk) < 1e-9
        got = [m.pose.pose.position.x, m.pose.pose.position.y, _yaw(m.pose.pose.orientation),
               m.twist.twist.linear.x, m.twist.twist.angular.z]
        np.testing.assert_allclose(got[:2] + got[3:], list(x[:2]) + list(x[3:]), atol=0, rtol=0)
        assert abs(np.angle(np.exp(1j * (got[2] - x[2])))) < 1e-12
    cmd = seen["/riskplan/cmd"]
    assert len(cmd) == len(controls)
    np.testing.assert_array_equal([[m.twist.linear.x, m.twist.angular.z] for _, m in cmd], controls)
    np.testing.assert_allclose([(t - t0) * 1e-9 for t, _ in cmd], t_knots[:-1], atol=1e-9)
    scenario = riskplan.load_scenario("paper")
    (_, markers), = seen["/riskplan/obstacles"]
    assert len(markers.markers) == 4 * len(scenario.obstacles)
    assert {m.ns for m in markers.markers} == {"nominal", "sigma_outer", "sigma_inner", "label"}
    meta = yaml.safe_load((tmp_path / "plan" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 8  # ROS 2 Humble reads 8 and fails on 9 (docs/ros.md); pinned as ros.BAG_VERSION
    (_, grid), = seen["/riskplan/risk_map"]
    cells = map_cells(scenario, 0.05)
    assert (grid.info.height, grid.info.width) == cells.shape
    assert grid.info.resolution == np.float32(0.05)  # a float32 field
    np.testing.assert_array_equal(np.asarray(grid.data).reshape(cells.shape), np.rint(100 * cells).astype(np.int8))


# -- nav2 map_server -----------------------------------------------------------------------------------------------

def _nav2_scale_load(pixels, occupied, free):
    """map_server's 'scale' mode, negate 0, as nav2_map_server's map_io documents it (the test's own copy)."""
    p = (255.0 - pixels.astype(float)) / 255.0
    occ = np.rint((p - free) / (occupied - free) * 100.0)
    return np.where(p > occupied, 100, np.where(p < free, 0, occ)).astype(np.int8)


@pytest.mark.parametrize("interior", ["occupied", "risk"])
def test_map_server_files_load_back_to_the_riskmap(tmp_path, interior):
    out = tmp_path / "paper_map.yaml"
    assert cli(["show", "paper", "--out", str(tmp_path / "r.png"), "--map-server", str(out), "--map-resolution",
                "0.04", "--map-interior", interior]) == 0
    meta = yaml.safe_load(out.read_text())
    assert set(meta) == {"image", "mode", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"}
    assert meta["image"] == "paper_map.pgm" and meta["mode"] == "scale" and meta["negate"] == 0
    assert meta["resolution"] == 0.04 and meta["origin"] == [0.0, 0.0, 0.0]
    image = read_pgm(tmp_path / meta["image"])
    scenario = riskplan.load_scenario("paper")
    assert image.shape == (150, 200)  # 6 m x 8 m at 4 cm, first row on top
    p = (255.0 - image[::-1].astype(float)) / 255.0  # back to row 0 at the bottom
    ny, nx = image.shape
    X, Y = np.meshgrid((np.arange(nx) + 0.5) * 0.04, (np.arange(ny) + 0.5) * 0.04)
    centres = np.stack([X.ravel(), Y.ravel()], axis=1)
    risk = scenario.risk_map(centres).reshape(ny, nx)
    inside = (scenario.sdf(centres) < 0).reshape(ny, nx)
    expected = np.where(inside, 1.0, risk) if interior == "occupied" else risk
    assert np.max(np.abs(p - expected)) <= 0.5 / 255 + 1e-12
    assert inside.any() and (interior == "risk" or np.all(p[inside] == 1.0))
    grid = _nav2_scale_load(image, meta["occupied_thresh"], meta["free_thresh"])
    assert (grid == 100).any() and (grid == 0).any() and ((grid > 0) & (grid < 100)).any()  # sigma bands graded


def test_map_server_rejects_bad_thresholds(tmp_path, capsys):
    assert cli(["show", "paper", "--out", str(tmp_path / "r.png"), "--map-server", str(tmp_path / "m.yaml"),
                "--free-thresh", "0.7"]) == 2
    assert "free_thresh < occupied_thresh" in capsys.readouterr().err


# -- nav2 ComputePathToPose ----------------------------------------------------------------------------------------

def test_status_codes_cover_every_plan_status():
    import inspect
    import re

    from riskplan import end_to_end
    documented = set(re.findall(r'"([a-z_]+)"', inspect.getdoc(end_to_end.PlanResult).split("final_stage")[0]))
    # less the refiners' own statuses and the refiner "none"
    assert documented - {"converged", "max_iterations", "none"} == set(STATUS_ERROR_CODES)
    assert STATUS_ERROR_CODES["no_solution"] == ComputePathToPoseError.NO_VALID_PATH
    assert STATUS_ERROR_CODES["over_risk_budget"] == ComputePathToPoseError.NO_VALID_PATH
    assert all(STATUS_ERROR_CODES[s] == 0 for s in ("refined_scp", "refined_ipopt", "aorrt_only", "fallback_aorrt"))


def test_compute_path_to_pose_codes():
    s = riskplan.load_scenario("paper")
    E = ComputePathToPoseError
    assert compute_path_to_pose(s, [0.1, 3.0, 0.0], [7.5, 3.0, 0.0]).error_code == E.START_OUTSIDE_MAP
    assert compute_path_to_pose(s, [0.5, 3.0, 0.0], [7.5, 9.0, 0.0]).error_code == E.GOAL_OUTSIDE_MAP
    centre = s.obstacles[0].center if hasattr(s.obstacles[0], "center") else s.obstacles[0].vertices.mean(axis=0)
    assert compute_path_to_pose(s, [*centre, 0.0], [7.5, 3.0, 0.0]).error_code == E.START_OCCUPIED
    assert compute_path_to_pose(s, [0.5, 3.0, 0.0], [*centre, 0.0]).error_code == E.GOAL_OCCUPIED
    ok = compute_path_to_pose(s, [0.5, 3.0, 0.0], [7.5, 3.0, 0.0], refiner="none",
                              aorrt={"max_iterations": 3000, "time_limit": 300.0, "seed": 1}, risk_budget=1.0)
    assert ok.error_code == E.NONE and ok.error_msg == ""
    risky = compute_path_to_pose(s, [0.5, 3.0, 0.0], [7.5, 3.0, 0.0], refiner="none",
                                 aorrt={"max_iterations": 3000, "time_limit": 300.0, "seed": 1}, risk_budget=1e-9)
    assert risky.error_code == E.NO_VALID_PATH and "risk budget" in risky.error_msg and len(risky.poses) == 0
    np.testing.assert_array_equal(ok.poses, np.asarray(ok.result.final.dense)[:, 1:4])
    assert ok.result.final.states[0][:2].tolist() == [0.5, 3.0]
    few = compute_path_to_pose(s, [0.5, 3.0, 0.0], [7.5, 3.0, 0.0], refiner="none",
                               aorrt={"max_iterations": 5, "time_limit": 300.0, "seed": 1})
    assert few.error_code == E.NO_VALID_PATH and "5 iterations" in few.error_msg and len(few.poses) == 0
    late = compute_path_to_pose(s, [0.5, 3.0, 0.0], [7.5, 3.0, 0.0], refiner="none",
                                aorrt={"time_limit": 0.005, "seed": 1})
    assert late.error_code == E.TIMEOUT and error_code(late.result)[0] == E.TIMEOUT
