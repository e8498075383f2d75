"""ROS interoperability without a ROS installation (the ``riskplan[ros]`` extra).

Messages are (de)serialised by the pure-Python ``rosbags`` library:

- :mod:`riskplan.ros.pointcloud2`: ``sensor_msgs/PointCloud2`` <-> (N, 3) points;
- :mod:`riskplan.ros.tf`: a small ``/tf`` + ``/tf_static`` buffer (frames, origins);
- :mod:`riskplan.ros.bag_clouds`: point clouds out of ROS 1 / ROS 2 bags (sqlite3, MCAP);
- :mod:`riskplan.ros.plan_bag`: a plan as a rosbag2 (MCAP) for Foxglove, RViz, ``ros2 bag play``;
- :mod:`riskplan.ros.drive_bag`: a drive (riskplan.drive) as a rosbag2 (MCAP);
- :mod:`riskplan.ros.map_server`: the RiskMap as a nav2 ``map_server`` YAML + PGM;
- :mod:`riskplan.ros.nav2`: what a ``ComputePathToPose`` action server needs (error codes, poses).

Nothing here imports rclpy: a ROS 2 node wraps these functions (see docs/ros.md).
"""

ROS2_DISTRO = "ROS2_HUMBLE"  # the message definitions bags are written with (rosbags' typestore)

#: rosbag2 metadata version every bag riskplan writes: ROS 2 Humble's reader (rosbag2 0.15) reads 8 and fails on 9,
#: where offered_qos_profiles became a YAML list ("bad conversion", rosbag2 #2013); docs/ros.md
BAG_VERSION = 8


def typestore():
    """The rosbags typestore of ROS 2 Humble messages (identical for every type used here up to Jazzy)."""
    from riskplan.errors import RiskplanError

    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise RiskplanError("ROS bag support needs rosbags: pip install 'riskplan[ros]'") from None
    return get_typestore(getattr(Stores, ROS2_DISTRO))


def bag_folder(out) -> "Path":
    """The rosbag2 folder for ``out``: ``scan.mcap`` -> ``scan/`` (holding ``scan.mcap`` and ``metadata.yaml``);
    a name without the suffix is the folder itself. rosbag2 writes a new folder: one that exists is an error."""
    from pathlib import Path

    from riskplan.errors import RiskplanError

    out = Path(out)
    folder = out.with_suffix("") if out.suffix.lower() == ".mcap" else out
    if folder.exists():
        raise RiskplanError(f"{folder}: exists; a rosbag2 is written to a new folder")
    if not folder.parent.is_dir():
        raise RiskplanError(f"{folder}: the folder {folder.parent} does not exist")
    return folder
