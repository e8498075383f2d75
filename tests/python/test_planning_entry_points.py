"""Entry points of AO-RRT: the CLI, the on-board C++ tool, the OMPL peers,
the GIL released while planning, and Ctrl-C."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
from scipy.stats import binomtest
import pytest

import riskplan
from riskplan import _core
from riskplan.dynamics import default_conformal_path, default_model_path
from riskplan.planning import aorrt_options, build_problem, plan_aorrt
from riskplan.planning.trajectory_io import REQUIRED, read_trajectory

ONBOARD = Path(_core.__file__).parent / "bin" / "riskplan_plan"


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "riskplan.cli.main", *map(str, args)], capture_output=True,
                          text=True, **kw)


def test_cli_plan_refiner_none_writes_trajectory_and_figure(tmp_path):
    # an iteration budget, not a time limit: a loaded machine must not turn this into "no solution"
    proc = _cli("plan", "corridor", "--refiner", "none", "--max-iterations", "3000", "--seed", "2", "--risk-budget", "1",
                "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "aorrt" in proc.stdout and "R_traj" in proc.stdout
    doc = read_trajectory(tmp_path / "trajectory.json")
    for key in REQUIRED:
        assert key in doc
    K = len(doc["controls"])
    assert len(doc["states"]) == K + 1 and len(doc["durations"]) == K
    assert len(doc["dense"]) == sum(doc["substeps"]) + 1 and len(doc["dense"][0]) == 6
    s = riskplan.load_scenario("corridor")
    assert doc["metrics"]["joint_collision_risk"] == pytest.approx(riskplan.trajectory_risk(s, np.array(doc["states"])))
    assert set(doc["metrics"]) >= {"joint_collision_risk", "control_cost", "min_clearance", "plan_time_s"}
    assert doc["stages"]["aorrt"]["metrics"] == doc["metrics"]
    assert (tmp_path / "plan.png").read_bytes()[:4] == b"\x89PNG"
    assert doc["metrics"]["min_clearance"] >= 0.05 - 1e-12  # the default clearance margin
    wide = _cli("plan", "corridor", "--refiner", "none", "--max-iterations", "3000", "--seed", "2", "--risk-budget", "1",
                "--clearance-margin", "0.15", "--out", tmp_path / "wide")
    assert wide.returncode == 0, wide.stderr
    doc = read_trajectory(tmp_path / "wide" / "trajectory.json")
    assert doc["metrics"]["min_clearance"] >= 0.15 - 1e-12 and doc["stages"]["aorrt"]["options"]["clearance_margin"] == 0.15
    bad = _cli("plan", "corridor", "--clearance-margin", "-1", "--out", tmp_path / "bad")
    assert bad.returncode == 2 and "--clearance-margin: must be in [0, 10], got -1 m" in bad.stderr and "Traceback" not in bad.stderr


def test_cli_plan_walled_off_exits_3_without_traceback(tmp_path, write_yaml):
    f = write_yaml({"name": "walled", "workspace": [6.0, 4.0], "robot": {"radius": 0.2},
                    "start": [0.5, 2.0, 0, 0, 0], "goal": [5.5, 2.0, 0, 0, 0], "goal_tolerance": {"position": 0.2},
                    "obstacles": [{"polygon": [[4.5, 0.0], [4.7, 0.0], [4.7, 4.0], [4.5, 4.0]], "sigma": 0.05}]})
    proc = _cli("plan", f, "--max-iterations", "300", "--out", tmp_path / "o")
    assert proc.returncode == 3 and "no solution within the budget" in proc.stdout
    assert "Traceback" not in proc.stderr


def test_cli_plan_bad_options_are_clear(tmp_path):
    proc = _cli("plan", "paper", "--alpha", "2", "--out", tmp_path)
    assert proc.returncode == 2 and "alpha" in proc.stderr and "Traceback" not in proc.stderr
    proc = _cli("plan", "paper", "--scp-curvature", "newton", "--out", tmp_path)
    assert proc.returncode == 2 and "--scp-curvature" in proc.stderr and "Traceback" not in proc.stderr


def test_onboard_tool_plans_from_json_without_python(tmp_path):
    assert ONBOARD.exists(), ONBOARD
    scen = tmp_path / "scenario.json"
    assert _cli("check", "paper", "--write-json", scen).returncode == 0
    out = tmp_path / "traj.json"
    env = {"PATH": "/usr/bin:/bin"}  # no Python environment needed
    budget = tmp_path / "budget.json"  # an iteration budget: the machine's load must not decide the outcome
    budget.write_text(json.dumps({"max_iterations": 3000, "time_limit": 120.0}))
    proc = subprocess.run([str(ONBOARD), "--scenario", scen, "--model", default_model_path(), "--conformal",
                           default_conformal_path(), "--options", budget, "--seed", "4", "--risk-budget", "1", "--out",
                           out], capture_output=True, text=True, env=env)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(out.read_text())["risk_budget"] == 1.0
    # the default budget (0.01, one definition: riskplan.planning.risk_budget) judges the same plan
    strict = subprocess.run([str(ONBOARD), "--scenario", scen, "--model", default_model_path(), "--conformal",
                             default_conformal_path(), "--options", budget, "--seed", "4", "--risk-budget", "1e-12",
                             "--out", tmp_path / "strict.json"], capture_output=True, text=True, env=env)
    assert strict.returncode == 3 and "over_risk_budget" in strict.stdout
    assert json.loads((tmp_path / "strict.json").read_text())["status"] == "over_risk_budget"
    bad = subprocess.run([str(ONBOARD), "--scenario", scen, "--model", default_model_path(), "--conformal",
                          default_conformal_path(), "--risk-budget", "2", "--out", out], capture_output=True, text=True)
    assert bad.returncode == 2 and "--risk-budget" in bad.stderr
    doc = read_trajectory(out)
    s = riskplan.load_scenario("paper")
    states = np.array(doc["states"])
    assert doc["metrics"]["joint_collision_risk"] == pytest.approx(riskplan.trajectory_risk(s, states), abs=1e-12)
    assert s.is_valid(np.array(doc["dense"])[:, 1:3]).all()
    # the same seed and iteration budget in Python gives the very same plan
    opts = json.dumps({"max_iterations": 1500, "time_limit": 60.0, "seed": 9})
    (tmp_path / "o.json").write_text(opts)
    subprocess.run([str(ONBOARD), "--scenario", scen, "--model", default_model_path(), "--conformal",
                    default_conformal_path(), "--options", tmp_path / "o.json", "--risk-budget", "1", "--out", out],
                   check=True,
                   capture_output=True)
    py = plan_aorrt(s, max_iterations=1500, time_limit=60.0, seed=9)
    assert py.has_solution
    onboard = read_trajectory(out)
    np.testing.assert_array_equal(np.array(onboard["states"]), py.states)
    # the on-board tool reads the conformal file's sustained set itself: the same collision probability
    for key in ("collision_probability", "collision_probability_worst"):
        assert onboard["metrics"][key] == pytest.approx(py.metrics[key], abs=1e-12)


def test_onboard_tool_reports_bad_input(tmp_path):
    bad = tmp_path / "s.json"
    bad.write_text(json.dumps({"name": "x", "workspace": [6, 4], "robot": {"radius": -1}}))
    proc = subprocess.run([str(ONBOARD), "--scenario", bad, "--model", default_model_path(), "--conformal",
                           default_conformal_path(), "--out", tmp_path / "t.json"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"error: {bad}: ")


@pytest.mark.parametrize("planner, iterations", [("aorrt", 3000), ("sst", 20000), ("rrt", 20000)])
def test_ompl_planners_solve_the_same_problem(planner, iterations):
    # budgeted by iterations (the time limit is only a ceiling), so a loaded machine cannot fail it
    s = riskplan.load_scenario("paper")
    problem, opts = build_problem(s), aorrt_options()
    run = _core.run_ompl_planner(problem, opts, planner, 300.0, 1, max_iterations=iterations)
    assert run.solved, planner
    assert 0 < run.iterations <= iterations
    score = _core.score_path(problem, opts, run.controls, run.substeps)
    assert score.valid and score.reaches_goal
    assert score.cost > 0 and np.isfinite(score.cost)


def test_score_path_agrees_with_aorrt_cost():
    s = riskplan.load_scenario("paper")
    plan = plan_aorrt(s, max_iterations=1500, time_limit=60.0, seed=3)
    score = _core.score_path(build_problem(s), aorrt_options(), plan.controls, plan.substeps.astype(np.int32))
    assert score.valid and score.reaches_goal
    assert score.cost == pytest.approx(plan.cost, rel=1e-9)
    np.testing.assert_allclose(score.states, plan.states, atol=1e-12)


def test_planning_releases_the_gil():
    s = riskplan.load_scenario("paper")
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.002)

    t = threading.Thread(target=count)
    t.start()
    t0 = time.perf_counter()
    plan = plan_aorrt(s, max_iterations=4000, time_limit=300.0, seed=1)
    t1 = time.perf_counter()
    done.set()
    t.join()
    # with the GIL held for the whole C++ call no tick could fall inside it; a machine's load changes how many
    # ticks fall inside, not whether any do
    inside = [x for x in ticks if t0 < x < t1]
    assert plan.stats["iterations"] == 4000
    assert len(inside) >= 3, (len(inside), t1 - t0)


def test_ctrl_c_stops_planning_promptly(tmp_path):
    code = ("import riskplan\nfrom riskplan.planning import plan_aorrt\n"
            "print('ready', flush=True)\nplan_aorrt(riskplan.load_scenario('paper'), time_limit=60.0)\n")
    # SIG_DFL before exec: a shell's background job inherits SIGINT ignored, and Python then never raises
    # KeyboardInterrupt; a user's terminal does not do that
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(1.0)
    t0 = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    assert time.perf_counter() - t0 < 10.0  # "promptly": the planner polls for signals every few iterations
    assert "KeyboardInterrupt" in err


def test_onboard_tool_help_and_bad_numbers(tmp_path):
    ok = subprocess.run([str(ONBOARD), "--help"], capture_output=True, text=True)
    assert ok.returncode == 0 and "--max-iterations" in ok.stdout and "exit status" in ok.stdout
    base = [str(ONBOARD), "--scenario", "s.json", "--model", "m.json", "--conformal", "c.json", "--out",
            str(tmp_path / "t.json")]
    for flag, value, message in (("--seed", "-1", "non-negative integer"), ("--max-iterations", "1e3", "integer"),
                                  ("--time-limit", "inf", "finite number")):
        proc = subprocess.run(base + [flag, value], capture_output=True, text=True)
        assert proc.returncode == 2, (flag, proc.stderr)
        assert proc.stderr.startswith(f"error: {flag}: ") and message in proc.stderr


def test_grow_resumes_the_search_from_python():
    s = riskplan.load_scenario("paper")
    opts = aorrt_options(max_iterations=300, time_limit=300.0, seed=5)
    planner = _core.AoRrtPlanner(build_problem(s), opts)
    first = planner.plan()
    second = planner.grow()
    assert (first.stats["iterations"], second.stats["iterations"]) == (300, 600)
    assert second.stats["nodes"] >= first.stats["nodes"]
    whole = _core.AoRrtPlanner(build_problem(s), aorrt_options(max_iterations=600, time_limit=300.0, seed=5))
    whole.plan()
    np.testing.assert_array_equal(whole.tree_nodes(), planner.tree_nodes())


def test_edge_evaluator_rejects_a_reference_without_substeps():
    ev = _core.EdgeEvaluator(build_problem(riskplan.load_scenario("paper")))
    with pytest.raises(ValueError, match="at least 2 rows"):
        ev.track(np.zeros((1, 5)), np.array([0.3, 0.0]))


def test_cli_plan_validate_writes_the_monte_carlo_collision_rate(tmp_path):
    proc = _cli("plan", "corridor", "--refiner", "none", "--max-iterations", "3000", "--seed", "2", "--risk-budget", "1",
                "--validate", "100", "--validate-seed", "3", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    v = read_trajectory(tmp_path / "trajectory.json")["validation"]
    assert v["runs"] == 100 and v["seed"] == 3 and v["collisions"] == round(100 * v["collision_rate"])
    wilson = binomtest(v["collisions"], 100).proportion_ci(method="wilson")  # scipy's, independent of ours
    assert v["ci95"] == pytest.approx([wilson.low, wilson.high], abs=1e-12)
    assert "collision rate" in proc.stdout
    # the same seed gives the same rate: the validation is reproducible
    from riskplan.evaluation import monte_carlo
    doc = read_trajectory(tmp_path / "trajectory.json")
    mc = monte_carlo(riskplan.load_scenario("corridor"), np.array(doc["dense"]), runs=100, seed=3)
    assert mc.collision_rate == v["collision_rate"]
    bad = _cli("plan", "corridor", "--validate", "-1", "--out", tmp_path)
    assert bad.returncode == 2 and "--validate" in bad.stderr and "Traceback" not in bad.stderr


def test_a_plan_of_no_motion_carries_its_risk():
    """The rover at the end of its plan (the drive loop's last cycle): the kept tree's plan from a root in the goal
    region has no edge, and its metrics still carry collision_probability (the rover standing at its one state),
    so the risk budget can judge it (a KeyError once ended a drive)."""
    from scipy.stats import norm
    from riskplan.planning.replan import Replanner

    s = riskplan.load_scenario("paper")
    tree = Replanner(s, aorrt_options(max_iterations=3000, seed=1, time_limit=300.0))
    p = tree.plan()
    tree.advance(p.states[-1], float(np.sum(p.durations)))
    q = tree.plan(1)
    assert q.has_solution and len(q.dense) == 1 and len(q.controls) == 0
    c = s.sdf(q.dense[:, 1:3], per_obstacle=True).min(axis=0)  # the standing rover's clearances
    assert q.metrics["collision_probability"] == pytest.approx(1.0 - np.prod(norm.cdf(c / s.sigmas)), abs=1e-9)
