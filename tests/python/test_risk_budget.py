"""The risk budget (riskplan.planning.risk_budget): a plan over it is written for inspection with status
over_risk_budget and exit 3, AO-RRT's chance constraint prunes what cannot meet it, and the reliability report's
overconfidence test (riskplan.evaluation.reliability.overconfident)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import riskplan
from riskplan import _core
from riskplan.cli.main import main as cli
from riskplan.end_to_end import plan
from riskplan.evaluation.reliability import holm, overconfident
from riskplan.planning.risk_budget import DEFAULT_RISK_BUDGET, checked_budget

AORRT = {"max_iterations": 3000, "time_limit": 300.0, "seed": 1}


@pytest.fixture(scope="module")
def paper():
    return riskplan.load_scenario("paper")


def test_a_plan_over_the_budget_is_returned_with_its_status(paper):
    free = plan(paper, "none", aorrt=AORRT, risk_budget=1.0)
    assert free.status == "aorrt_only" and free.within_budget
    p = free.final.metrics["collision_probability"]
    assert p > 0
    strict = plan(paper, "none", aorrt=AORRT, risk_budget=0.5 * p)
    assert strict.status == "over_risk_budget" and strict.has_solution and not strict.within_budget
    np.testing.assert_array_equal(strict.final.dense, free.final.dense)  # the same plan, only judged
    assert DEFAULT_RISK_BUDGET == 0.01


def test_the_chance_constraint_keeps_the_plans_nominal_risk_within_the_budget(paper):
    r = plan(paper, "none", aorrt=dict(AORRT, max_iterations=4000), risk_budget=1e-3, chance_constraint=True)
    assert r.options["aorrt"]["chance_bound"] == 1e-3
    assert r.has_solution   # seed 1 at 4000 iterations finds one (P_nom 9.9e-4)
    assert _core.nominal_risk(paper.field, np.asarray(r.final.dense)[:, 1:3]) <= 1e-3
    assert r.stages["aorrt"].stats["chance_pruned"] > 0
    free = plan(paper, "none", aorrt=dict(AORRT, max_iterations=4000), risk_budget=1.0)
    assert _core.nominal_risk(paper.field, np.asarray(free.final.dense)[:, 1:3]) > 1e-3   # the bound did the work


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.5, float("nan"), "x"])
def test_a_bad_budget_is_one_clear_error(bad):
    with pytest.raises(ValueError, match="risk_budget"):
        checked_budget(bad)


def test_the_cli_writes_an_over_budget_plan_and_exits_3(tmp_path, capsys):
    out = tmp_path / "o"
    rc = cli(["plan", "paper", "--refiner", "none", "--max-iterations", "3000", "--seed", "1", "--no-progress",
              "--risk-budget", "1e-9", "--out", str(out)])
    assert rc == 3
    doc = json.loads((out / "trajectory.json").read_text())
    assert doc["status"] == "over_risk_budget" and doc["risk_budget"] == 1e-9
    assert "over the risk budget" in capsys.readouterr().out
    assert cli(["plan", "paper", "--risk-budget", "0", "--out", str(out)]) == 2
    assert "--risk-budget" in capsys.readouterr().err


def test_holm_rejects_exactly_what_its_step_down_rule_says():
    p = np.array([0.001, 0.02, 0.003, 0.5])
    # sorted: 0.001 <= 0.01/4, 0.003 <= 0.01/3, 0.02 > 0.01/2: stop
    np.testing.assert_array_equal(holm(p, 0.01), [True, False, True, False])
    # 0.0051 > 0.01/2 stops the step-down there, though it is below alpha
    np.testing.assert_array_equal(holm(np.array([0.001, 0.0051, 0.5]), 0.01), [True, False, False])
    assert not holm(np.array([0.02, 0.03]), 0.01).any()


def test_the_overconfidence_test_rejects_only_a_prediction_the_mc_refutes():
    predicted = [0.01, 0.01, 0.05, 0.0]
    collisions = [40, 14, 50, 0]       # 40 / 1000 is far above 1%; 14 / 1000 is chance; 0 against 0 is fine
    runs = [1000, 1000, 1000, 1000]
    p, rejected = overconfident(predicted, collisions, runs)
    np.testing.assert_array_equal(rejected, [True, False, False, False])
    assert p[3] == 1.0 and 0.05 < p[1] < 0.2
