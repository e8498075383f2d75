"""Missions: perceive, plan, drive and replan in one loop, in a world drawn from a scenario
(:func:`riskplan.drive.mission.drive`), and their records (drive.json)."""

from riskplan.drive.mission import STATUSES, DriveResult, drive
from riskplan.drive.options import CameraOptions, DriveOptions, DrivePlanning

__all__ = ["CameraOptions", "DriveOptions", "DrivePlanning", "DriveResult", "STATUSES", "drive"]
