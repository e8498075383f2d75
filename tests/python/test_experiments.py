"""The one-call plan, the executors, the paper experiment and the sweep:
their files, their aggregation, parallel = serial = Ray, and Ctrl-C."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
from scipy.stats import binomtest
import pytest

import riskplan
from riskplan.errors import RiskplanError
from riskplan.experiments import ExperimentConfig, PlannerSetup, SweepConfig, run_experiment, run_sweep, run_tasks
from riskplan.experiments import summary
from riskplan.planning.trajectory_io import read_trajectory

WALLED = {"name": "walled", "workspace": [6.0, 4.0], "robot": {"radius": 0.2},
          "start": [0.5, 2.0, 0, 0, 0], "goal": [5.5, 2.0, 0, 0, 0], "goal_tolerance": {"position": 0.2},
          "obstacles": [{"polygon": [[4.5, 0.0], [4.7, 0.0], [4.7, 4.0], [4.5, 4.0]], "sigma": 0.05}]}
FAST_AORRT = {"max_iterations": 1500, "time_limit": 120.0}


# ---- one call -------------------------------------------------------------------------------------------------

def test_plan_one_call_refiner_none_and_no_solution():
    s = riskplan.load_scenario("corridor")
    r = riskplan.plan(s, refiner="none", aorrt=dict(FAST_AORRT, seed=3), risk_budget=1.0)
    assert r.status == "aorrt_only" and r.final_stage == "aorrt" and r.has_solution
    assert r.metrics["joint_collision_risk"] == r.stages["aorrt"].metrics["joint_collision_risk"]
    doc = r.trajectory_document()
    assert doc["format"] == "riskplan.trajectory/1" and len(doc["states"]) == len(doc["controls"]) + 1
    with pytest.raises(TypeError):
        r.stages["scp"] = None  # frozen
    walled = riskplan.plan(riskplan.scenario_from_dict(WALLED), aorrt={"max_iterations": 300, "time_limit": 300.0})
    assert walled.status == "no_solution" and not walled.has_solution and walled.metrics == {}
    with pytest.raises(RiskplanError, match="no trajectory"):
        walled.final
    with pytest.raises(RiskplanError, match="refiner"):
        riskplan.plan(s, refiner="magic")


def test_plan_refiner_exception_falls_back_to_aorrt(monkeypatch):
    import riskplan.refine

    def broken(*a, **k):
        raise ArithmeticError("injected")

    monkeypatch.setattr(riskplan.refine, "refine_scp", broken)
    r = riskplan.plan(riskplan.load_scenario("corridor"), refiner="scp", aorrt=dict(FAST_AORRT, seed=3),
                      risk_budget=1.0)
    assert r.status == "fallback_aorrt" and r.final_stage == "aorrt" and "injected" in r.refiner_error
    assert r.trajectory_document()["stages"]["scp"]["status"] == "failed"


def test_plan_scp_refines_and_reports_both_stages():
    s = riskplan.load_scenario("corridor")
    # 10 iterations: enough for the re-simulated plan to follow the optimised knots within accept_deviation
    # (after 3 it drifts 4 cm and riskplan.plan falls back to AO-RRT, tests/python/test_bad_inputs.py)
    r = riskplan.plan(s, refiner="scp", aorrt=dict(FAST_AORRT, seed=3), refine={"stop": {"max_iterations": 10}})
    assert r.status == "refined_scp" and set(r.stages) == {"aorrt", "scp"}
    assert r.stages["scp"].status in ("converged", "max_iterations", "stalled")
    assert len(r.final.states) == len(r.stages["aorrt"].states)
    assert s.is_valid(r.final.dense[:, 1:3]).all()


# ---- executors ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("executor", ["serial", "process"])
def test_run_tasks_keeps_order_and_reports_errors(executor):
    seen = []
    run = run_tasks(math.sqrt, [9.0, -1.0, 16.0, 25.0], executor=executor, workers=2, progress=False,
                    on_result=lambda i, r: seen.append(i))
    assert run.results == [3.0, None, 4.0, 5.0]
    assert list(run.errors) == [1] and "ValueError" in run.errors[1]
    assert sorted(seen) == [0, 2, 3] and not run.interrupted and run.finished == 3


def test_workers_get_one_xla_thread_and_a_shared_compilation_cache(monkeypatch, tmp_path):
    from riskplan.experiments.executors import worker_env_vars

    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("XLA_FLAGS", "--xla_dump_to=/nowhere")
    env = worker_env_vars()
    assert env["JAX_COMPILATION_CACHE_DIR"] == str(tmp_path / "riskplan" / "jax")
    assert env["XLA_FLAGS"].startswith("--xla_dump_to=/nowhere ") and "intra_op_parallelism_threads=1" in env["XLA_FLAGS"]
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "mine"))
    assert worker_env_vars()["JAX_COMPILATION_CACHE_DIR"] == str(tmp_path / "mine")


def test_run_tasks_rejects_bad_arguments():
    with pytest.raises(RiskplanError, match="executor"):
        run_tasks(math.sqrt, [1.0], executor="threads")
    with pytest.raises(RiskplanError, match="workers"):
        run_tasks(math.sqrt, [1.0], workers=0)
    with pytest.raises(RiskplanError, match="address"):
        run_tasks(math.sqrt, [1.0], executor="process", address="auto")


# ---- aggregation ----------------------------------------------------------------------------------------------

def _record(label, seed, r_a, c_a, r_s=None, c_s=None):
    st = {"aorrt": {"status": "solved", "metrics": {"joint_collision_risk": r_a, "control_cost": c_a,
                                                      "min_clearance": 0.1}}}
    if r_s is not None:
        st["scp"] = {"status": "converged", "metrics": {"joint_collision_risk": r_s, "control_cost": c_s,
                                                          "min_clearance": 0.2},
                     "montecarlo": {"collision_rate": r_s / 2, "rms_tracking_error_m": 0.02}}
    return {"label": label, "seed": seed, "stages": st, "final_stage": "scp" if r_s is not None else "aorrt"}


def test_rows_are_median_min_max_per_planner_and_stage():
    recs = [_record("a", 1, 0.9, 4.0, 0.3, 3.0), _record("a", 2, 1.0, 5.0, 0.1, 2.0), _record("a", 3, 0.5, 6.0),
            _record("b", 1, 0.2, 4.5, 0.01, 3.3), None]
    rows = summary.rows(recs, ["a", "b"], ["aorrt", "scp"])
    a_aorrt, a_scp = summary.find_row(rows, "a", "aorrt"), summary.find_row(rows, "a", "scp")
    assert a_aorrt["joint_collision_risk"] == {"median": 0.9, "min": 0.5, "max": 1.0, "n": 3}
    assert a_scp["cases"] == 2 and a_scp["seeds"] == [1, 2] and a_scp["control_cost"]["median"] == 2.5
    assert a_scp["mc_collision_rate"]["max"] == 0.15 and a_aorrt["mc_collision_rate"]["n"] == 0
    table = summary.markdown_table(rows)
    assert table.count("\n") == 1 + 4 and "| a | scp | 2 | 0.2 [0.1, 0.3] |" in table
    assert summary.stat([])["n"] == 0 and math.isnan(summary.stat([float("nan")])["median"])


def test_targets_follow_the_rows():
    from riskplan.experiments.experiment import check_targets

    recs = [_record("risk-neutral", 1, 0.95, 4.0, 0.3, 3.0), _record("risk-aware", 1, 0.1, 4.2, 0.005, 3.2)]
    rows = summary.rows(recs, ["risk-neutral", "risk-aware"], ["aorrt", "scp"])
    assert [x["met"] for x in check_targets(rows)] == [True, True, True, True]
    recs[1]["stages"]["scp"]["metrics"]["control_cost"] = 3.5  # 17% above the risk-neutral refined cost
    assert [x["met"] for x in check_targets(summary.rows(recs, ["risk-neutral", "risk-aware"], ["aorrt", "scp"]))] \
        == [True, True, True, False]


# ---- the experiment -------------------------------------------------------------------------------------------

def test_small_experiment_writes_results_table_plans_and_figures(tmp_path):
    config = ExperimentConfig(seeds=(1, 2), aorrt={"max_iterations": 2000, "time_limit": 120.0},
                              refine={"stop": {"max_iterations": 15}}, mc_runs=100)
    lines = []
    res = run_experiment(config, tmp_path, executor="serial", progress=False, log=lines.append)
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["format"] == "riskplan.experiment/1" and doc["seeds"] == [1, 2] and not doc["interrupted"]
    assert [(r["planner"], r["stage"]) for r in doc["rows"]] == [
        ("risk-neutral", "aorrt"), ("risk-neutral", "scp"), ("risk-neutral", "scp_paper_step"),
        ("risk-aware", "aorrt"), ("risk-aware", "scp"), ("risk-aware", "scp_paper_step")]
    for c in doc["cases"]:  # both steps from the same AO-RRT plan: the default's curvature, the paper's none
        assert "curvature_resets" in c["stages"]["scp"]["metrics"]
        assert "curvature_resets" not in c["stages"]["scp_paper_step"]["metrics"]
        assert c["stages"]["scp_paper_step"]["metrics"]["control_cost"] != c["stages"]["scp"]["metrics"]["control_cost"]
    for row in doc["rows"]:
        for key in ("joint_collision_risk", "control_cost"):
            s = row[key]
            assert set(s) >= {"median", "min", "max"} and s["min"] <= s["median"] <= s["max"]
        cases = [c for c in doc["cases"] if c["label"] == row["planner"] and row["stage"] in c["stages"]]
        vals = [c["stages"][row["stage"]]["metrics"]["joint_collision_risk"] for c in cases]
        assert row["joint_collision_risk"]["median"] == pytest.approx(float(np.median(vals)))
        for c in cases:
            mc = c["stages"][row["stage"]]["montecarlo"]
            assert mc["runs"] == 100 and mc["collision_rate"] == mc["collisions"] / 100
            wilson = binomtest(mc["collisions"], 100).proportion_ci(method="wilson")  # scipy's, independent
            assert mc["ci95"] == pytest.approx([wilson.low, wilson.high], abs=1e-12)
    assert len(doc["targets"]) == 4 and len(lines) == 4
    table = (tmp_path / "results.md").read_text()
    assert "| risk-aware | scp |" in table and "## Targets" in table
    for label in ("risk-neutral", "risk-aware"):
        for seed in (1, 2):
            t = read_trajectory(tmp_path / "plans" / f"{label}_seed{seed}.json")
            assert t["scenario"] == "paper" and set(t["stages"]) >= {"aorrt"}
    assert res.ensemble["label"] == "risk-neutral" and len(res.ensemble["edges"]) > 0
    from riskplan.viz.experiment_plot import save_experiment_figures
    figures = save_experiment_figures(riskplan.load_scenario("paper"), res, tmp_path)  # drawn from the result
    for name in ("trajectories", "ensemble", "montecarlo"):
        assert figures[name].stat().st_size > 10_000
    # every finished case was checkpointed: a resumed run plans nothing and writes the same results
    assert len(list((tmp_path / "checkpoints").glob("*.json"))) == 4
    resumed = []
    run_experiment(config, tmp_path, executor="serial", progress=False, log=resumed.append, resume=True)
    assert resumed == ["resuming: 4 of 4 cases from " + str(tmp_path / "checkpoints")]
    assert json.loads((tmp_path / "results.json").read_text())["rows"] == doc["rows"]
    # a checkpoint of a different case (another SCP budget) is not taken
    other = ExperimentConfig(seeds=(1,), aorrt=config.aorrt, refine={"stop": {"max_iterations": 14}}, mc_runs=0)
    lines = []
    run_experiment(other, tmp_path / "other", executor="serial", progress=False, log=lines.append)
    assert not (tmp_path / "other" / "checkpoints" / "risk-aware_seed2.json").exists()
    from riskplan.experiments.experiment import _read_checkpoint
    assert _read_checkpoint(tmp_path, other.cases(riskplan.load_scenario("paper"))[0]) is None


def test_experiment_config_rejects_nonsense():
    with pytest.raises(RiskplanError, match="seed"):
        ExperimentConfig(seeds=())
    with pytest.raises(RiskplanError, match="distinct"):
        ExperimentConfig(planners=(PlannerSetup("x", {}), PlannerSetup("x", {})))
    with pytest.raises(RiskplanError, match="risk weights"):
        SweepConfig(risk_weights=(1.0, -2.0))


# ---- the sweep: process pool, Ray, Ctrl-C ---------------------------------------------------------------------

def _small_sweep(**kw):
    return SweepConfig(scenario="paper", risk_weights=(0.0, 50.0), seeds=(1,), refiner="none", mc_runs=60,
                       aorrt=dict(FAST_AORRT), **kw)


def test_sweep_on_ray_matches_the_process_pool(tmp_path):
    pytest.importorskip("ray")
    a = run_sweep(_small_sweep(), tmp_path / "new" / "pool", executor="process", workers=2, progress=False, log=lambda s: 0)
    b = run_sweep(_small_sweep(), tmp_path / "ray", executor="ray", workers=2, progress=False, log=lambda s: 0)
    assert len(a.points) == len(b.points) == 2 and not a.errors and not b.errors
    key = lambda p: (p["risk_weight"], p["seed"])  # noqa: E731
    for p, q in zip(sorted(a.points, key=key), sorted(b.points, key=key)):
        assert p.keys() == q.keys()
        for k in ("control_cost", "joint_collision_risk", "min_clearance", "mc_collision_rate"):
            assert q[k] == pytest.approx(p[k], rel=1e-9, abs=1e-12), k
    doc = json.loads((tmp_path / "ray" / "sweep.json").read_text())
    assert doc["finished"] == doc["total"] == 2 and [r["risk_weight"] for r in doc["rows"]] == [0.0, 50.0]
    assert (tmp_path / "new" / "pool" / "sweep.json").exists()
    from riskplan.viz.experiment_plot import save_sweep_figure
    assert save_sweep_figure("paper", b, 0.01, tmp_path / "ray" / "pareto.png")["figure"].stat().st_size > 10_000
    assert "| 50 | 1 |" in (tmp_path / "ray" / "sweep.md").read_text()


def test_ctrl_c_during_a_sweep_stops_workers_and_keeps_finished(tmp_path):
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "riskplan.cli.main", "sweep", "paper", "--risk-weights", "0", "5", "20", "50",
           "100", "200", "400", "--seeds", "1", "--refiner", "none", "--mc-runs", "20", "--max-iterations", "4000",
           "--executor", "process", "--workers", "1", "--no-progress", "--out", str(out)]
    # SIG_DFL before exec: a background job of a shell inherits SIGINT ignored (then no KeyboardInterrupt)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 240
    finished = 0
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            finished = json.loads((out / "sweep.json").read_text())["finished"]
        except (OSError, ValueError, KeyError):
            finished = 0
        if finished >= 1:
            break
        time.sleep(0.1)
    assert finished >= 1, proc.communicate()[1]
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["interrupted"] and 1 <= doc["finished"] < doc["total"] == 7
    assert len(doc["points"]) == doc["finished"]
    assert "Interrupted" in (out / "sweep.md").read_text()
    for _ in range(50):  # the workers are gone with their parent
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("worker processes outlived the interrupted sweep")


def test_cli_experiment_and_sweep_bad_input(tmp_path):
    def cli(*a):
        return subprocess.run([sys.executable, "-m", "riskplan.cli.main", *map(str, a)], capture_output=True,
                              text=True)

    p = cli("sweep", "paper", "--risk-weights", "-1", "--out", tmp_path / "s")
    assert p.returncode == 2 and "risk weights must be >= 0" in p.stderr and "Traceback" not in p.stderr
    p = cli("experiment", "--seeds", "0", "--out", tmp_path / "e")
    assert p.returncode == 2 and "--seeds" in p.stderr
    p = cli("experiment", "--address", "auto", "--out", tmp_path / "e")
    assert p.returncode == 2 and "--address needs --executor ray" in p.stderr
    (tmp_path / "a_file").write_text("")
    p = cli("sweep", "paper", "--out", tmp_path / "a_file" / "x")
    assert p.returncode == 2 and "--out" in p.stderr and "Traceback" not in p.stderr


def _fresh_python(code: str, env_extra: dict) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("JAX_COMPILATION_CACHE_DIR", "RISKPLAN_JAX_CACHE")}
    env.update(env_extra)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)


def test_compilation_cache_is_on_by_default_owner_only_and_has_one_switch(tmp_path):
    code = ("import jax, riskplan.jax_config as c; import os, stat\n"
            "d = jax.config.jax_compilation_cache_dir\n"
            "print(d); print(oct(stat.S_IMODE(os.stat(d).st_mode)) if d else '-')\n")
    on = _fresh_python(code, {"XDG_CACHE_HOME": str(tmp_path)})
    assert on.returncode == 0, on.stderr
    folder, mode = on.stdout.split()
    assert folder == str(tmp_path / "riskplan" / "jax") and mode == "0o700"
    off = _fresh_python(code, {"XDG_CACHE_HOME": str(tmp_path / "other"), "RISKPLAN_JAX_CACHE": "0"})
    assert off.returncode == 0, off.stderr
    assert off.stdout.split()[1] == "-" and not (tmp_path / "other").exists()
    loose = tmp_path / "loose"  # ours but open to all: made owner-only
    loose.mkdir()
    loose.chmod(0o777)
    fixed = _fresh_python(code, {"JAX_COMPILATION_CACHE_DIR": str(loose)})
    assert fixed.returncode == 0 and fixed.stdout.split() == [str(loose), "0o700"], fixed.stderr
    if os.geteuid() == 0:  # a folder of another user, writable by all: refused
        foreign = tmp_path / "foreign"
        foreign.mkdir()
        foreign.chmod(0o777)
        os.chown(foreign, 65534, 65534)
        refused = _fresh_python(code, {"JAX_COMPILATION_CACHE_DIR": str(foreign)})
        assert refused.returncode == 0 and refused.stdout.split()[1] == "-" and "cache off" in refused.stderr


def test_plan_without_refiner_does_not_import_jax(tmp_path):
    code = ("import runpy, sys\n"
            f"sys.argv = ['riskplan', 'plan', 'corridor', '--refiner', 'none', '--max-iterations', '1000', "
            f"'--out', {str(tmp_path)!r}]\n"
            "try:\n    runpy.run_module('riskplan.cli.main', run_name='__main__')\nexcept SystemExit as e:\n"
            "    assert not e.code, e.code\n"
            "print('jax' in sys.modules)\n")
    proc = _fresh_python(code, {})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "False"
    assert (tmp_path / "trajectory.json").exists()
