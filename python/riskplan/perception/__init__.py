"""Perception front end (the paper's hardware pipeline): point cloud ->
ground removal -> clusters -> footprints with allocated uncertainty sigma ->
the space no capture saw, as obstacles -> a scenario that the planners take as is."""

from riskplan.perception.cloud_io import CloudError, read_cloud, write_ply
from riskplan.perception.pipeline import PerceptionOptions, PerceptionResult, perceive
from riskplan.perception.simulate import StereoSensor, simulate_cloud
from riskplan.perception.visibility import UnknownRegion, UnknownSpaceOptions

__all__ = ["CloudError", "PerceptionOptions", "PerceptionResult", "StereoSensor", "perceive", "read_cloud",
           "simulate_cloud", "write_ply", "UnknownRegion", "UnknownSpaceOptions"]
