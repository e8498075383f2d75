"""Rare-event validation (riskplan.evaluation.montecarlo.importance_monte_carlo): unbiased against exact
probabilities, tight where plain Monte Carlo sees nothing, and agreeing with plain Monte Carlo where it sees
enough; the record `riskplan plan --validate N --rare` writes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.stats import norm

from riskplan import _core
from riskplan.cli.main import main as cli
from riskplan.evaluation.montecarlo import importance_monte_carlo, monte_carlo
from riskplan.scenario.loader import scenario_from_dict


def _line_past(rocks):
    """A straight dense reference along y = 1 (T, 6) and a scenario with ``rocks`` [(x, y, radius, sigma)]."""
    doc = {"name": "line", "workspace": [6.0, 2.0], "robot": {"radius": 0.2}, "start": [0.5, 1.0, 0.0, 0.0, 0.0],
           "goal": [5.5, 1.0, 0.0, 0.0, 0.0], "goal_tolerance": {"position": 0.3},
           "obstacles": [{"circle": {"center": [x, y], "radius": r}, "sigma": s} for x, y, r, s in rocks]}
    t = np.arange(0, 401) * 0.05
    dense = np.column_stack([t, 0.5 + 0.25 * t, np.ones_like(t), np.zeros_like(t), np.full_like(t, 0.25),
                             np.zeros_like(t)])
    return scenario_from_dict(doc, source="test"), dense


@pytest.mark.parametrize("z", [2.0, 3.7])   # about 2e-2 and 1e-4 per rock
def test_untracked_importance_sampling_is_unbiased_against_the_exact_probability(z):
    sigma = 0.05
    clearance = z * sigma
    # two rocks, each passed at `clearance` (rover-disc clearance: the rock's distance less both radii)
    sc, dense = _line_past([(2.0, 1.0 + 0.2 + 0.3 + clearance, 0.3, sigma), (4.0, 1.0 - 0.2 - 0.3 - clearance, 0.3,
                                                                               sigma)])
    exact = 1 - norm.cdf(z) ** 2
    assert abs(_core.nominal_risk(sc.field, dense[:, 1:3]) - exact) < 1e-9 * max(exact, 1e-9) + 1e-12
    r = importance_monte_carlo(sc, dense, runs=3000, seed=3, tracking=False)
    se = r.relative_std_error * r.estimate
    assert abs(r.estimate - exact) <= 4 * se, (r.estimate, exact, se)
    assert r.relative_std_error < 0.1          # where plain MC at 3000 runs would see 0 to a few collisions
    assert exact <= r.upper95 <= r.estimate * (1 + 3 * r.relative_std_error)   # a bound of the truth, and a tight one
    assert r.shifted == (0, 1)


def test_importance_sampling_agrees_with_plain_monte_carlo_where_that_sees_enough():
    sc, dense = _line_past([(2.5, 1.0 + 0.2 + 0.3 + 0.08, 0.3, 0.05)])   # about 5% per run, tracking included
    plain = monte_carlo(sc, dense, runs=4000, seed=1)
    assert plain.collisions >= 50
    rare = importance_monte_carlo(sc, dense, runs=3000, seed=2)
    se = math.hypot(rare.relative_std_error * rare.estimate,
                    math.sqrt(plain.collision_rate * (1 - plain.collision_rate) / plain.runs))
    assert abs(rare.estimate - plain.collision_rate) <= 3 * se


def test_no_obstacle_near_the_plan_gives_zero_with_no_shift():
    sc, dense = _line_past([(3.0, 1.9, 0.05, 0.01)])   # 0.65 m away: 65 sigma
    r = importance_monte_carlo(sc, dense, runs=200, seed=0)
    assert r.estimate == 0.0 and r.shifted == () and math.isinf(r.relative_std_error)
    # no hits is no proof of zero: the bound is the exact one of 200 plain runs (the rule of three), not 0
    assert r.upper95 == pytest.approx(1 - 0.05 ** (1 / 200), rel=1e-9) and r.upper95 > 0.014


def test_with_no_hits_the_bounds_are_bounds():
    """Zero collisions in n runs bound the probability at 1 - 0.05^(1/n) for plain runs, and at that over the
    defensive share for importance-sampled ones (each run is a plain one with that probability)."""
    from riskplan.evaluation.montecarlo import importance_upper95, upper_bound95

    assert upper_bound95(0, 1000) == pytest.approx(1 - 0.05 ** 0.001, rel=1e-9)
    assert upper_bound95(5, 1000) > 5 / 1000 and upper_bound95(1000, 1000) == 1.0
    assert importance_upper95(0.0, 0.0, 0, 1000, 0.1) == pytest.approx(10 * upper_bound95(0, 1000), rel=1e-9)
    assert importance_upper95(1e-3, 1e-4, 40, 1000, 0.1) == pytest.approx(1e-3 + 1.6448536269514722e-4)
    sc, dense = _line_past([(3.0, 1.9, 0.05, 0.01)])
    plain = monte_carlo(sc, dense, runs=300, seed=0)
    assert plain.collisions == 0 and plain.upper95 == pytest.approx(1 - 0.05 ** (1 / 300), rel=1e-9)


def test_bad_arguments_are_refused():
    sc, dense = _line_past([(3.0, 1.6, 0.1, 0.05)])
    with pytest.raises(ValueError, match="defensive"):
        importance_monte_carlo(sc, dense, runs=10, defensive=0.0)
    with pytest.raises(ValueError, match="runs"):
        importance_monte_carlo(sc, dense, runs=0)


def test_the_cli_writes_the_importance_record(tmp_path, capsys):
    out = tmp_path / "o"
    # this AO-RRT plan predicts 0.32, over the default 1% budget: exit 3, and the validation is written all the same
    assert cli(["plan", "paper", "--refiner", "none", "--max-iterations", "2000", "--seed", "1", "--no-progress",
                "--validate", "500", "--rare", "--out", str(out)]) == 3
    doc = json.loads((out / "trajectory.json").read_text())
    assert doc["status"] == "over_risk_budget" and doc["metrics"]["collision_probability"] > 0.1
    v = doc["validation"]
    assert v["method"] == "importance" and v["runs"] == 500
    for key in ("estimate", "relative_std_error", "upper95"):
        assert key in v
    assert "importance sampled" in capsys.readouterr().out
    assert cli(["plan", "paper", "--rare", "--out", str(out)]) == 2   # --rare without --validate
    assert cli(["plan", "paper", "--terrain", "sand", "--out", str(out)]) == 2
