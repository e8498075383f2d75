"""M kept honest online (riskplan.dynamics.online_conformal): on the training terrain the online set covers as the calibrated
one does and the detector stays quiet; on sand the calibrated M stops covering, the adapted one covers again, and
the detector fires; on a side slope the sideways creep fires it. Logs from the ground-truth simulator."""

from __future__ import annotations

import numpy as np
import pytest

import riskplan
from riskplan.driving import DriveOptions, drive
from riskplan.driving.options import AdaptiveOptions
from riskplan.dynamics.online_conformal import OnlineConformal
from riskplan.dynamics import load_conformal, load_model
from riskplan.dynamics.simulator import TERRAINS, excitation, simulate

MODEL, CONFORMAL = load_model(), load_conformal()


def _feed(terrains, seed, options=AdaptiveOptions(), commands=None):
    """The online set after driving ``terrains`` [(name, seconds)] in turn, on the calibration's excitation or on
    ``commands`` (n, 2) at 100 Hz, a cycle's log at a time."""
    rng = np.random.default_rng(seed)
    on = OnlineConformal(MODEL, CONFORMAL, options, 100.0, TERRAINS["training"].meas_pos)
    x0, t0 = None, 0.0
    for name, seconds in terrains:
        u = excitation(seconds, 100.0, MODEL.rover, rng) if commands is None else commands
        log = simulate(u, TERRAINS[name], rng, x0=x0)
        x0 = log["true_state"][-1]
        log["t"] = log["t"] + t0
        t0 = float(log["t"][-1]) + 0.01
        for a in range(0, len(log["t"]), 100):   # a cycle's log at a time
            on.add({k: log[k][a:a + 100] for k in ("t", "v_x", "omega", "v_cmd", "omega_cmd", "x", "y", "theta")})
    return on


def _cruise(seconds: float, seed: int) -> np.ndarray:
    """(n, 2) commands at 100 Hz as a drive gives them: a forward speed held 3-6 s at a time, gentle weaving."""
    rng = np.random.default_rng(seed)
    n = int(seconds * 100)
    u = np.zeros((n, 2))
    i = 0
    while i < n:
        hold = int(rng.uniform(3, 6) * 100)
        u[i:i + hold, 0] = rng.uniform(0.25, MODEL.rover.v_cmd_max)
        i += hold
    u[:, 1] = 0.3 * np.sin(np.arange(n) / 100 * 2 * np.pi / rng.uniform(4, 8))
    return u


def test_sand_is_flagged_by_the_slip_gain_within_seconds_and_cruising_on_training_terrain_never():
    """Sand's extra slip is in the speed a command reaches: the slip-gain CUSUM flags it within seconds of the
    change (measured 2-11 s on seeds 0-9), where the block-mean test alone took 20-30 s; cruising on the training
    terrain it stays quiet."""
    after = []
    for s in range(5):
        on = _feed([("training", 40.0), ("sand", 40.0)], 60 + s, commands=_cruise(40, s))
        assert on.shifted and on.shift_by == "slip gain", (s, on.shift_by)
        after.append(on.shift_t - 40.0)
    assert min(after) >= 0.0 and max(after) <= 12.0 and np.median(after) <= 6.0, after
    for s in range(2):
        quiet = _feed([("training", 120.0)], 41 + s, commands=_cruise(120, s + 1))
        assert quiet.slip_cusum < AdaptiveOptions().slip_cusum_h and quiet.shift_by != "slip gain"
        gains = np.array([g for g in quiet.gains if g is not None])
        assert len(gains) > 100 and abs(np.median(gains) - 1.0) < 0.04   # the shadow model agrees with the plant


def test_on_the_training_terrain_the_online_set_covers_and_the_detector_stays_quiet():
    on = _feed([("training", 90.0)], 1)
    cov = on.coverage()
    assert cov["errors"] > 8000
    # 95% sets (measured 0.945-0.968 over seeds 1-3, either set and axis)
    assert min(cov["fixed"]) > 0.93 and min(cov["adaptive"]) > 0.93
    assert not on.shifted
    m = on.current()
    assert m.linear[0] <= CONFORMAL.linear[0] + 1e-12 and m.linear[1] >= CONFORMAL.linear[1] - 1e-12  # never inside


def test_on_sand_the_calibrated_set_fails_and_the_adapted_one_covers_again():
    on = _feed([("sand", 90.0)], 2)
    cov = on.coverage()
    assert cov["fixed"][0] < 0.87             # sand slips more: the linear errors leave M (0.81-0.85, seeds 2, 5, 6)
    assert cov["adaptive"][0] > 0.93          # ... and ACI brings the coverage back to 95% (0.942-0.951)
    assert on.shifted
    assert on.current().linear[1] - on.current().linear[0] > CONFORMAL.linear[1] - CONFORMAL.linear[0]


def test_a_side_slope_fires_the_detector_within_seconds_of_the_change():
    on = _feed([("training", 30.0), ("side-slope", 30.0)], 3)
    assert on.shifted and 30.0 <= on.shift_t <= 40.0


def test_shrink_lets_the_set_follow_gentler_errors():
    """Driving straight at a steady 0.2 m/s makes errors far gentler than the calibration's excitation: with
    shrink the set follows them down (measured q / q0 0.52 and 0.31), without it the set never goes inside the
    calibrated one."""
    steady = np.tile([0.2, 0.0], (6000, 1))
    on = _feed([("training", 60.0)], 4, AdaptiveOptions(shrink=True), commands=steady)
    off = _feed([("training", 60.0)], 4, AdaptiveOptions(shrink=False), commands=steady)
    assert (on.q < 0.75 * on.q0).all(), on.q / on.q0
    assert (off.q >= off.q0 - 1e-12).all(), off.q / off.q0
    assert min(on.coverage()["adaptive"]) > 0.93   # a tighter set that still covers its 95%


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
