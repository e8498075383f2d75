"""Perception front end (the paper's hardware pipeline): point cloud ->
ground removal -> clusters -> footprints with allocated uncertainty sigma ->
the space no capture saw, as obstacles -> a scenario that the planners take as is;
where the seen space holds no route, the next best view to capture from."""

from riskplan.perception.cloud_io import CloudError, read_cloud, write_ply
from riskplan.perception.explore import Exploration, explore
from riskplan.perception.next_view import NextViewOptions, ViewPlan, next_best_view
from riskplan.perception.pipeline import PerceptionOptions, PerceptionResult, perceive
from riskplan.perception.simulate import StereoSensor, simulate_cloud
from riskplan.perception.visibility import UnknownRegion, UnknownSpaceOptions

__all__ = ["CloudError", "Exploration", "NextViewOptions", "PerceptionOptions", "PerceptionResult", "StereoSensor",
           "ViewPlan", "explore", "next_best_view", "perceive", "read_cloud", "simulate_cloud", "write_ply",
           "UnknownRegion", "UnknownSpaceOptions"]
