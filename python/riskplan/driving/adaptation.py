"""The drive's use of the online disturbance set (riskplan.dynamics.online_conformal): each cycle the rover's
sensor log goes in; when M has moved by more than ``AdaptiveOptions.replan_change`` since the planner's M, the
planner takes the new one (DrivePlanner.use_disturbance_set) and the next cycle replans; when the terrain-shift
detector fires, the drive records it and, with ``on_shift = "stop"``, stops where the committed prefix ends and
plans no more (status stopped_terrain).
"""

from __future__ import annotations

from riskplan.driving.commitment import committed_end, stop_at
from riskplan.dynamics.online_conformal import OnlineConformal


class Adaptation:
    """M kept honest for one drive (module docstring); None of it when the options neither adapt nor act on a
    shift (:meth:`of`)."""

    def __init__(self, online: OnlineConformal, conformal, options):
        self.online, self.o = online, options
        self.planned_with = conformal   # the M the planner's trees and checks use
        self.shift_recorded = False
        self.model_changed = False      # set: the next cycle replans on the new M

    @classmethod
    def of(cls, options, model, conformal, plant):
        """The drive's adaptation, or None when ``options`` (AdaptiveOptions) neither adapt nor stop on a shift."""
        if not (options.enabled or options.on_shift != "record"):
            return None
        return cls(OnlineConformal(model, conformal, options, plant.sample_rate, plant.meas_pos), conformal, options)

    def step(self, state, planner, sensor_log: dict, commit_s: float, record) -> None:
        """Take in this cycle's sensor log; act on the detector; hand a moved M to the planner."""
        self.online.add(sensor_log)
        if self.online.shifted and not self.shift_recorded:
            self.shift_recorded = True
            record.terrain_shift = {"t": self.online.shift_t, "cusum": self.online.cusum,
                                    "by": self.online.shift_by}
            if self.o.on_shift == "stop":  # stop where the committed prefix ends (a safe stop), and plan no more
                state.stop_reason = "stopped_terrain"
                if state.moving:
                    stop_at(state, committed_end(state.route, state.t, commit_s), record)
        if self.o.enabled and self.online.changed_since(self.planned_with) > self.o.replan_change:
            self.planned_with = self.online.current()
            planner.use_disturbance_set(self.planned_with)   # built on the old M: the next plan grows afresh
            record.model_update = {"linear": list(self.planned_with.linear),
                                   "angular": list(self.planned_with.angular),
                                   "sustained": dict(self.planned_with.sustained)}
            self.model_changed = True

    def summary(self) -> dict:
        """terrain_shift_t and coverage_of_M of the drive's summary."""
        return {"terrain_shift_t": self.online.shift_t, "coverage_of_M": self.online.coverage()}


__all__ = ["Adaptation"]
