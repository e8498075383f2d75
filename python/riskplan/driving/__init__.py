"""Missions: perceive, plan, drive and replan in one loop, in a world drawn from a scenario, and their records
(drive.json). The loop is riskplan.driving.loop (``riskplan.drive`` is its function); docs/architecture.md
lists the modules, one job each.
"""

from riskplan.driving.interface import DrivePlanner, PlanOutcome, Refusal, RouteCheck
from riskplan.driving.loop import Mission, drive
from riskplan.driving.options import AdaptiveOptions, CameraOptions, DriveOptions, DrivePlanning
from riskplan.driving.result import STATUSES, DriveResult

__all__ = ["AdaptiveOptions", "CameraOptions", "DriveOptions", "DrivePlanner", "DrivePlanning", "DriveResult",
           "Mission", "PlanOutcome", "Refusal", "RouteCheck", "STATUSES", "drive"]
