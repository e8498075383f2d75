"""M kept honest online (riskplan.drive.adaptive): on the training terrain the online set covers as the calibrated
one does and the detector stays quiet; on sand the calibrated M stops covering, the adapted one covers again, and
the detector fires; on a side slope the sideways creep fires it. Logs from the ground-truth simulator."""

from __future__ import annotations

import numpy as np
import pytest

import riskplan
from riskplan.drive import DriveOptions, drive
from riskplan.drive.adaptive import AdaptiveOptions, OnlineConformal
from riskplan.dynamics import load_conformal, load_model
from riskplan.dynamics.simulator import TERRAINS, excitation, simulate

MODEL, CONFORMAL = load_model(), load_conformal()


def _feed(terrains, seed, options=AdaptiveOptions()):
    rng = np.random.default_rng(seed)
    on = OnlineConformal(MODEL, CONFORMAL, options, 100.0, TERRAINS["training"].meas_pos)
    x0, t0 = None, 0.0
    for name, seconds in terrains:
        log = simulate(excitation(seconds, 100.0, MODEL.rover, rng), TERRAINS[name], rng, x0=x0)
        x0 = log["true_state"][-1]
        log["t"] = log["t"] + t0
        t0 = float(log["t"][-1]) + 0.01
        for a in range(0, len(log["t"]), 100):   # a cycle's log at a time
            on.add({k: log[k][a:a + 100] for k in ("t", "v_x", "omega", "v_cmd", "omega_cmd", "x", "y", "theta")})
    return on


def test_on_the_training_terrain_the_online_set_covers_and_the_detector_stays_quiet():
    on = _feed([("training", 90.0)], 1)
    cov = on.coverage()
    assert cov["errors"] > 8000
    assert min(cov["fixed"]) > 0.88 and min(cov["adaptive"]) > 0.88
    assert not on.shifted
    m = on.current()
    assert m.linear[0] <= CONFORMAL.linear[0] + 1e-12 and m.linear[1] >= CONFORMAL.linear[1] - 1e-12  # never inside


def test_on_sand_the_calibrated_set_fails_and_the_adapted_one_covers_again():
    on = _feed([("sand", 90.0)], 2)
    cov = on.coverage()
    assert cov["fixed"][0] < 0.85             # sand slips more: the linear errors leave M
    assert cov["adaptive"][0] > 0.88
    assert on.shifted
    assert on.current().linear[1] - on.current().linear[0] > CONFORMAL.linear[1] - CONFORMAL.linear[0]


def test_a_side_slope_fires_the_detector_within_seconds_of_the_change():
    on = _feed([("training", 30.0), ("side-slope", 30.0)], 3)
    assert on.shifted and 30.0 <= on.shift_t <= 40.0


def test_shrink_lets_the_set_follow_gentler_errors():
    on = _feed([("training", 60.0)], 4, AdaptiveOptions(shrink=True))
    assert on.q[0] <= on.q0[0] * 1.5   # free to move both ways (on excitation it may still grow)


def test_bad_adaptive_options_are_refused():
    with pytest.raises(ValueError, match="on_shift"):
        AdaptiveOptions(on_shift="panic")
    with pytest.raises(ValueError, match="gamma"):
        AdaptiveOptions(gamma=0.0)


def test_a_drive_that_stops_on_a_terrain_shift_comes_to_rest_safely():
    sc = riskplan.load_scenario("corridor")
    r = drive(sc, DriveOptions(terrain="side-slope", max_time_s=40.0,
                               adaptive=AdaptiveOptions(on_shift="stop")), seed=1, model=MODEL,
              conformal=CONFORMAL)
    assert r.status == "stopped_terrain", r.status
    assert r.summary["terrain_shift_t"] is not None and r.summary["collisions"] == 0
    assert abs(r.true_path[-1, 4]) < 0.05
