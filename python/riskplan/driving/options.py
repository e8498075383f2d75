"""Options of a simulated mission (``riskplan.drive``), split by job, each a table (riskplan.option_table):

- :class:`CameraOptions`: the simulated stereo camera on the mast;
- :class:`AdaptiveOptions`: M kept honest online and the terrain-shift detector
  (riskplan.dynamics.online_conformal), and what the drive does with them;
- :class:`DrivePlanning`: how plans are made, checked and charged to the simulated clock;
- :class:`DriveOptions`: the loop itself (its cycle, the committed horizon, the rover's localisation drift,
  the terrain, what the rover knows at the start), holding the other two.

Units: seconds of simulated time, metres, degrees for the camera's angles.
"""

from __future__ import annotations

from dataclasses import dataclass

from riskplan.option_table import OptionTable, option
from riskplan.planning.problem import UNKNOWN_MODES
from riskplan.planning.risk_budget import DEFAULT_RISK_BUDGET

#: what the rover may know at the start (DriveOptions.knowledge)
KNOWLEDGE = ("none", "prior", "world")

#: what the drive does when the terrain-shift detector fires (AdaptiveOptions.on_shift)
ON_SHIFT = ("record", "stop")


@dataclass(frozen=True)
class AdaptiveOptions(OptionTable):
    """How the drive keeps M honest (riskplan.dynamics.online_conformal explains the set and the detector)."""

    enabled: bool = option(True, "", "-", "update M online (ACI) and replan with it; off: the calibrated M throughout")
    gamma: float = option(0.005, "(0, 1)", "-", "ACI's step size (Gibbs & Candes' choice)")
    window_s: float = option(30.0, "(0, inf)", "s", "the errors the set is made of: the last this many seconds")
    min_samples: int = option(200, "[20, 100000000]", "-", "errors before the set leaves the calibrated one")
    block_s: float = option(1.0, "(0, inf)", "s", "the blocks whose mean errors the sustained set and the detector "
                                                 "use (the calibrated sustained set's window)")
    lateral_sigmas: float = option(5.0, "(0, inf)", "-",
                                   "a block's mean sideways velocity beyond this many of its noise sigmas is a miss")
    slip_gain_sigma: float = option(0.035, "(0, inf)", "-",
                                    "the spread of a block's slip gain (measured over the model's mean speed) on the "
                                    "training terrain, the slip-gain CUSUM's unit (riskplan.dynamics.online_conformal;"
                                    " measured 0.031-0.042 about a median of 1.01-1.03 on cruising logs, sand "
                                    "0.94-0.97)")
    slip_cusum_k: float = option(0.4, "[0, inf)", "-", "slip-gain CUSUM allowance per block, in sigmas")
    slip_cusum_h: float = option(4.0, "(0, inf)", "-", "slip-gain CUSUM threshold, in sigmas (sand flagged 2-11 s "
                                                      "after the change on 10 seeds, no alarm in 10 min of training "
                                                      "terrain: tests/python/test_adaptive.py)")
    gain_min_speed: float = option(0.1, "[0, inf)", "m/s", "a block commanded slower than this (or reversing) at "
                                                           "any step gives no slip gain")
    detector_k: float = option(0.3, "[0, 1]", "-", "CUSUM allowance per block: above the training terrain's miss rate")
    detector_h: float = option(3.0, "(0, inf)", "-", "CUSUM threshold, in blocks")
    on_shift: str = option("record", "", "-", "when the detector fires: record it (the drive goes on with the "
                                              "adapted M), or stop where it is safe (status stopped_terrain)")
    shrink: bool = option(False, "", "-",
                          "let M shrink below the calibrated set where the rover's own errors are smaller; off: M "
                          "only grows (the calibration's guarantee holds on the training terrain, and gentle "
                          "driving is no evidence that harsher driving will be gentle too)")
    replan_change: float = option(0.1, "[0, inf)", "-",
                                  "M changed by more than this fraction of its calibrated half-width (either "
                                  "axis, bound or centre) since the planner's last M: replan with the new one")

    def cross_checks(self):
        return [] if self.on_shift in ON_SHIFT else [f"on_shift must be one of {', '.join(ON_SHIFT)}, "
                                                     f"got {self.on_shift!r}"]


@dataclass(frozen=True)
class CameraOptions(OptionTable):
    """The mast camera (riskplan.perception.simulate.StereoSensor) as the drive uses it."""

    fov_deg: float = option(110.0, "(0, 360]", "deg", "horizontal field of view centred on the heading: a mast "
                                                     "camera sees 90-120 degrees ahead; 360 is the all-round rig")
    range_m: float = option(6.0, "(0, inf)", "m", "farthest return")
    step_deg: float = option(1.0, "(0, 10]", "deg", "ray spacing in azimuth and elevation (1 degree: 5 cm between "
                                                    "rays at 3 m, returns dense enough that their spacing adds "
                                                    "nothing to sigma there)")
    height_m: float = option(0.6, "(0, inf)", "m", "the camera above the ground")


@dataclass(frozen=True)
class DrivePlanning(OptionTable):
    """How the drive plans: a fresh AO-RRT tree of ``first_iterations`` for a first plan or a new goal, then
    ``replan_iterations`` more on the kept tree at each replan (riskplan.planning.replan), each plan refined by
    SCP when ``refine``; a plan is driven only when its predicted collision probability on the map of the moment
    is within ``risk_budget``. The simulated clock charges each plan ``iteration_s`` per iteration and
    ``refine_s`` per refinement (and DriveOptions.perceive_s for the perception before it), so a drive does not
    depend on the machine that simulates it."""

    first_iterations: int = option(6000, "[1, 1000000000]", "-", "AO-RRT iterations of a plan from a fresh tree")
    replan_iterations: int = option(2000, "[1, 1000000000]", "-", "AO-RRT iterations of a replan on the kept tree")
    deliberate_iterations: int = option(30000, "[1, 1000000000]", "-",
                                        "AO-RRT iterations of a fresh tree when the kept tree's best route is refused "
                                        "for its risk: the rover stops or stands, and may think longer")
    deliberate_again_m: float = option(0.5, "[0, inf)", "m",
                                       "a fresh deliberation only where it may find something new: the plan's start "
                                       "this far from where the last one started, a seen rock more or fewer, or "
                                       "deliberate_again_seen_m2 more ground seen (0: deliberate whenever refused)")
    deliberate_again_seen_m2: float = option(1.0, "[0, inf)", "m^2",
                                             "newly seen ground that makes a deliberation at the same spot worth "
                                             "another try")
    chance_constraint: bool = option(False, "", "-",
                                     "prune AO-RRT branches whose nominal boundary risk exceeds the risk budget "
                                     "(AoRrtOptions.risk_budget); off: it leaves out the tracking error and steers "
                                     "to routes at the budget's edge, which the check then refuses (docs/drive.md)")
    refine: bool = option(False, "", "-",
                          "refine every new plan with SCP (the AO-RRT plan stays when it fails). Off by default: "
                          "on perceived maps one refinement takes seconds on this project's 2-core machines "
                          "(docs/drive.md), longer than a cycle")
    risk_weight: float = option(100.0, "[0, inf)", "1/(m s)", "AO-RRT's w_risk (0: risk-neutral)")
    risk_budget: float = option(DEFAULT_RISK_BUDGET, "(0, 1]", "-",
                                "the largest predicted collision probability a driven plan may have, on the map "
                                "of the moment (riskplan.planning.risk_budget says why this default)")
    iteration_s: float = option(150e-6, "[0, inf)", "s",
                                "simulated time charged per AO-RRT iteration: what a replan on a kept tree costs "
                                "on perceived maps on this project's 2-core machines, its update included "
                                "(docs/drive.md)")
    refine_s: float = option(0.5, "[0, inf)", "s", "simulated time charged per SCP refinement")
    flip_margin: float = option(0.1, "[0, 1]", "-",
                                "an improvement replan replaces a plan that still passes its check only when it "
                                "is cheaper by this fraction (no flip-flopping between sides of a rock)")
    improve_every: int = option(0, "[0, 1000]", "-", "cycles between improvement replans of a plan that passes its "
                                                     "check (0: replan only when the check fails)")
    seed: int = option(1, "[0, inf)", "-", "AO-RRT's seed (each plan adds the cycle's number)")
    unknown: str = option("priced", "", "-",
                          "how a route counts space no capture saw: priced (it may cross it at a cost per metre, "
                          "never counted as risk; the rover commits only seen-free space: riskplan.driving."
                          "optimism) or obstacle (kept out as if solid, as releases before 0.9 did)")
    rock_cover: float = option(-1.0, "[-1, 1)", "-",
                               "prior fraction of unseen ground covered by rock, which prices unseen space "
                               "(riskplan.driving.optimism); < 0: the map's own estimate (seen rock area over seen "
                               "area, 0.02-0.5); give an orbital rock-abundance figure where one exists")
    unknown_detour_m: float = option(2.0, "[0, inf)", "m",
                                     "the detour rock found in unseen space costs, at the rover's top speed: the "
                                     "price per metre of unseen route is rock_cover times this at AO-RRT's time "
                                     "weight (0: unseen space is free)")

    guide: bool = option(True, "", "-",
                         "guide AO-RRT by a grid route on the map (AO-RRT's margin off the seen rocks, unseen space "
                         "passable when priced): its states join the waypoint cache the search samples from, which "
                         "threads narrow passages (riskplan.planning.grid_route)")

    def cross_checks(self):
        return [] if self.unknown in UNKNOWN_MODES else [f"unknown must be one of {', '.join(UNKNOWN_MODES)}, "
                                                         f"got {self.unknown!r}"]


#: seconds: the median measured of a cycle's perception, map stabilisation and route check, riskplan's drive of the
#: bundled paper scenario on this project's 2-core machines (0.53 s a cycle, 0.57 s on the cycles that replanned;
#: bench_drive reports it beside the charge: benchmarks/results_drive.txt)
PERCEIVE_S = 0.55


@dataclass(frozen=True)
class DriveOptions(OptionTable):
    """One simulated mission (riskplan.drive). Each cycle the rover captures, perceives everything seen so
    far, checks the plan it drives on that map, replans from the end of the committed prefix when the check
    fails, and drives ``cycle_s`` of its plan; the plan always holds ``commit_s`` committed seconds ahead, ending
    where the rover can stop safely."""

    cycle_s: float = option(1.0, "(0, 60]", "s", "simulated time between two plan checks: what the rover drives "
                                                "of its plan per cycle")
    commit_s: float = option(2.0, "(0, 60]", "s", "the committed horizon (>= cycle_s): the plan the rover drives "
                                                 "whatever the planner does; a replan starts where it ends")
    capture_every: int = option(1, "[1, 1000]", "-", "a capture every this many cycles")
    keep_recent: int = option(8, "[1, 100000]", "-", "captures perceived each cycle: the most recent this many ...")
    keep_every: int = option(4, "[1, 100000]", "-",
                             "... and every this many of the older ones (what the rover saw further back, thinned: "
                             "the perception's cost grows with the captures it holds)")
    map_tolerance_m: float = option(0.02, "[0, inf)", "m",
                                    "a perceived boundary that moved less than this since the last cycle (and whose "
                                    "sigma changed by less than sigma_tolerance) keeps its last form: re-perceiving "
                                    "jitters boundaries by millimetres, and each change costs the kept tree a "
                                    "re-costing (riskplan.driving.sensing.stabilised)")
    sigma_tolerance: float = option(0.1, "[0, inf)", "-", "the relative sigma change map_tolerance_m goes with")
    max_time_s: float = option(240.0, "(0, 100000]", "s", "the mission's simulated time limit")
    perceive_s: float = option(PERCEIVE_S, "[0, inf)", "s",
                               "simulated time charged to a plan for the thinking before it on a perceived map: "
                               "perception, the map's stabilisation and the route check (the median measured on "
                               "this project's 2-core machines, docs/drive.md); not charged when the map is given "
                               "(knowledge world); 0: only the plan itself is charged")
    drift_per_m: float = option(0.02, "[0, inf)", "-", "localisation drift per metre driven (visual odometry's "
                                                      "1-2%): the believed pose wanders from the true one by this "
                                                      "times the distance, along the track and across it (a scale "
                                                      "error and a heading bias drawn once per drive: "
                                                      "riskplan.driving.rover)")
    terrain: str = option("training", "", "-", "the ground-truth plant (riskplan.dynamics.simulator.TERRAINS)")
    terrain_after: str = option("", "", "-", "a plant the ground changes to at terrain_change_s (\"\": none)")
    terrain_change_s: float = option(0.0, "[0, inf)", "s", "when the ground changes to terrain_after")
    knowledge: str = option("none", "", "-",
                            "what the rover knows at the start: none (the workspace, start and goal; it perceives "
                            "the rest), prior (the scenario's obstacles as a coarse orbital map, sigma grown by "
                            "prior_sigma_m, no unknown space; captures add to it) or world (the drawn world itself, "
                            "every boundary at the perception's sigma floor, widened by the drift over its distance from the start: "
                            "the oracle)")
    prior_sigma_m: float = option(0.1, "[0, inf)", "m", "the prior's extra boundary uncertainty, in quadrature")
    view_clearance_m: float = option(0.15, "[0, inf)", "m",
                                     "a view point (where the rover drives to look again) is pulled back along "
                                     "its approach until the rover disc there keeps this much off the map, unknown "
                                     "space included: 3 sigma of an unknown-space boundary (UnknownSpaceOptions."
                                     "sigma_m 0.05 m); the route there must still pass the risk budget")
    stop_after: int = option(3, "[1, 1000]", "-", "cycles in a row with no plan to drive before the rover gives up "
                                                  "(standing still: stopped_no_route or stopped_budget)")
    camera: CameraOptions = option(default_factory=CameraOptions, doc="the mast camera")
    adaptive: AdaptiveOptions = option(default_factory=AdaptiveOptions,
                                       doc="M kept honest online, and the terrain-shift detector")
    planning: DrivePlanning = option(default_factory=DrivePlanning, doc="how plans are made and checked")

    def cross_checks(self):
        from riskplan.dynamics.simulator import TERRAINS

        problems = []
        if self.commit_s < self.cycle_s:
            problems.append(f"commit_s ({self.commit_s:g} s) must be >= cycle_s ({self.cycle_s:g} s): the rover "
                            f"drives cycle_s of the committed plan each cycle")
        if self.knowledge not in KNOWLEDGE:
            problems.append(f"knowledge must be one of {', '.join(KNOWLEDGE)}, got {self.knowledge!r}")
        if self.terrain not in TERRAINS:
            problems.append(f"terrain must be one of {', '.join(TERRAINS)}, got {self.terrain!r}")
        if self.terrain_after and self.terrain_after not in TERRAINS:
            problems.append(f"terrain_after must be \"\" or one of {', '.join(TERRAINS)}, got {self.terrain_after!r}")
        return problems


__all__ = ["AdaptiveOptions", "CameraOptions", "DEFAULT_RISK_BUDGET", "DriveOptions", "DrivePlanning", "KNOWLEDGE",
           "ON_SHIFT"]
