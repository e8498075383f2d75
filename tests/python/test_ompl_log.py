"""OMPL's benchmark log and database from benchmarks/bench_aorrt.py --ompl-log, checked by this file's own
reader of the grammar in OMPL's doc/markdown/benchmark.md (written from the EBNF, not from riskplan's writer)."""

from __future__ import annotations

import math
import re
import sqlite3
import subprocess
import sys
from datetime import datetime
from pathlib import Path

import pytest

from riskplan.errors import RiskplanError
from riskplan.evaluation.ompl_log import BenchmarkLog, PlannerRuns, log_lines, write_benchmark_db, write_ompl_log

ROOT = Path(__file__).resolve().parents[2]
NUM = r"[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?"


class Grammar:
    """A recursive-descent reader of the logfile grammar; each rule consumes lines or raises AssertionError."""

    def __init__(self, text: str):
        assert text.endswith("\n"), "every line ends with EOL"
        self.lines = text[:-1].split("\n")
        self.i = 0

    def peek(self) -> str:
        return self.lines[self.i] if self.i < len(self.lines) else ""

    def line(self, pattern: str) -> re.Match:
        m = re.fullmatch(pattern, self.peek())
        assert m, f"line {self.i + 1}: {self.peek()!r} does not match {pattern!r}"
        self.i += 1
        return m

    def optional(self, pattern: str):
        return self.line(pattern) if re.fullmatch(pattern, self.peek()) else None

    def multi_line_string(self) -> str:
        self.line(r"<<<\|")
        body = []
        while self.peek() != "|>>>":
            assert self.i < len(self.lines), "unterminated <<<| block"
            body.append(self.lines[self.i])
            self.i += 1
        self.i += 1
        return "\n".join(body)

    @staticmethod
    def data(token: str, kind: str):
        if token == "":
            return None
        if token in ("inf", "nan", "-inf"):
            assert kind == "REAL", f"{token} in a {kind} property"
            return float(token)
        assert re.fullmatch(NUM, token), f"{token!r} is not a number"
        if kind == "BOOLEAN":
            assert token in ("0", "1"), f"BOOLEAN {token!r}"
            return token == "1"
        if kind in ("INTEGER", "ENUM"):
            assert re.fullmatch(r"[-+]?\d+", token), f"{kind} {token!r}"
            return int(token)
        return float(token)

    def properties(self, count: int) -> list:
        return [self.line(r"(.+) (BOOLEAN|INTEGER|REAL|ENUM)").groups() for _ in range(count)]

    def logfile(self) -> dict:
        out = {"version": self.optional(r"(\S+) version (\S+)")}
        out["experiment"] = self.line(r"Experiment (\S+)").group(1)
        n = self.optional(r"(\d+) experiment properties")
        out["exp_properties"] = {}
        for _ in range(int(n.group(1)) if n else 0):
            name, kind, value = self.line(rf"(\S+) (INTEGER|REAL) = ({NUM})").group(1, 2, 3)
            out["exp_properties"][name] = self.data(value, kind)
        out["host"] = self.line(r"Running on (\S+)").group(1)
        out["date"] = self.line(r"Starting at (.+)").group(1)
        out["setup"] = self.multi_line_string()
        out["cpuinfo"] = self.multi_line_string() if self.peek() == "<<<|" else None
        out["seed"] = int(self.line(r"(\d+) is the random seed").group(1))
        out["time_limit"] = float(self.line(rf"({NUM}) seconds per run").group(1))
        out["memory_limit"] = float(self.line(rf"({NUM}) MB per run").group(1))
        runs = self.optional(r"(\d+) runs per planner")
        out["runs_per_planner"] = int(runs.group(1)) if runs else None
        out["total_time"] = float(self.line(rf"({NUM}) seconds spent to collect the data").group(1))
        n = self.optional(rf"({NUM}) enum types?")
        out["enums"] = {}
        for _ in range(int(n.group(1)) if n else 0):
            name, *values = self.line(r"[^|]+(\|[^|]+)+").group(0).split("|")
            out["enums"][name] = values
        out["planners"] = [self.planner_data() for _ in range(int(self.line(r"(\d+) planners").group(1)))]
        assert self.i == len(self.lines), f"{len(self.lines) - self.i} lines after the last planner"
        return out

    def planner_data(self) -> dict:
        p = {"name": self.line(r"\S+").group(0)}
        n = int(self.line(r"(\d+) common properties").group(1))
        p["common"] = dict(self.line(r"(.+?) = (.*)").groups() for _ in range(n))
        p["properties"] = self.properties(int(self.line(r"(\d+) properties for each run").group(1)))
        p["runs"] = []
        for _ in range(int(self.line(r"(\d+) runs").group(1))):
            row = self.line(r"((?:[^;]*; )*)").group(1)
            tokens = row.split("; ")[:-1]
            assert len(tokens) == len(p["properties"]), f"{len(tokens)} values for {len(p['properties'])} properties"
            p["runs"].append({name: self.data(t, kind) for (name, kind), t in zip(p["properties"], tokens)})
        p["progress_properties"], p["progress"] = [], []
        n = self.optional(r"(\d+) progress properties for each run")
        if n:
            p["progress_properties"] = self.properties(int(n.group(1)))
            for _ in range(int(self.line(r"(\d+) runs").group(1))):
                series = []
                for sample in self.line(r"((?:(?:[^,;]*,)+;)*)").group(1).split(";")[:-1]:
                    tokens = sample.split(",")[:-1]
                    assert len(tokens) == len(p["progress_properties"])
                    series.append({name: self.data(t, kind)
                                   for (name, kind), t in zip(p["progress_properties"], tokens)})
                p["progress"].append(series)
        self.line(r"\.")
        return p


@pytest.fixture(scope="module")
def bench_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("ompl") / "aorrt.log"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks/bench_aorrt.py"), "--tables", "d", "--seeds", "2",
                           "--budgets", "0.2", "0.4", "--scenarios", "corridor", "--ompl-log", str(out),
                           "--mc-runs", "40"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return out.with_name("aorrt_corridor.log"), out.with_suffix(".db")


def test_benchmark_log_follows_the_grammar(bench_log):
    log = Grammar(bench_log[0].read_text()).logfile()
    assert log["version"].groups()[0] == "riskplan" and log["experiment"] == "riskplan_corridor"
    assert log["exp_properties"] == {"mc_runs": 40, "seeds": 2}
    datetime.strptime(log["date"], "%Y-%b-%d %H:%M:%S")
    assert log["time_limit"] == 0.4 and log["runs_per_planner"] == 2 and log["total_time"] > 0
    assert log["enums"]["status"][6] == "Exact solution" and log["enums"]["status"][4] == "Timeout"
    assert [p["name"] for p in log["planners"]] == ["riskplan_AO-RRT", "control_SST", "control_RRT"]
    for p in log["planners"]:
        names = [n for n, _ in p["properties"]]
        for needed in ("time", "solved", "status", "closed loop cvar", "joint collision risk", "mc collision rate"):
            assert needed in names
        assert len(p["runs"]) == 2
        for run in p["runs"]:
            assert run["status"] in (4, 6) and (run["status"] == 6) == run["solved"]
            assert run["time"] > 0
            if run["solved"]:
                assert 0 <= run["joint collision risk"] <= 1 and 0 <= run["mc collision rate"] <= 1
                assert run["closed loop cvar"] >= 0 and run["solution segments"] >= 1
                assert run["correct solution"] is True  # a solved plan re-simulates valid and ends in the goal
            else:
                assert run["joint collision risk"] is None
    aorrt = log["planners"][0]
    # a log of timeouts only would pass the grammar: riskplan's planner solves corridor well inside 0.4 s
    # (its first solution comes after a few hundred iterations), so at least one of its runs is a solution
    assert any(run["solved"] for run in aorrt["runs"])
    assert [n for n, _ in aorrt["progress_properties"]] == ["time", "iterations", "best cost"]
    for series, run in zip(aorrt["progress"], aorrt["runs"]):
        times = [s["time"] for s in series]
        costs = [s["best cost"] for s in series]
        assert times == sorted(times) and costs == sorted(costs, reverse=True)  # anytime: cost only falls
        if run["solved"]:
            assert series and math.isclose(costs[-1], run["closed loop cost"], rel_tol=1e-9)
    assert log["planners"][2]["progress"] == []  # RRT is not anytime


def test_benchmark_database_has_ompl_tables(bench_log):
    con = sqlite3.connect(bench_log[1])
    tables = {name for (name,) in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert {"experiments", "plannerConfigs", "enums", "runs", "progress"} <= tables
    views = {name for (name,) in con.execute("SELECT name FROM sqlite_master WHERE type = 'view'")}
    assert views == {"bestPlannerConfigs", "bestPlannerConfigsPerExperiment"}
    cols = {row[1]: row[2] for row in con.execute("PRAGMA table_info(runs)")}
    assert cols["joint_collision_risk"] == "REAL" and cols["solved"] == "BOOLEAN" and cols["status"] == "ENUM"
    log = Grammar(bench_log[0].read_text()).logfile()
    rows = con.execute("SELECT plannerConfigs.name, runs.time, runs.solved, runs.mc_collision_rate FROM runs "
                       "JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid ORDER BY runs.id").fetchall()
    expected = [(p["name"], r["time"], int(r["solved"]), r["mc collision rate"]) for p in log["planners"]
                for r in p["runs"]]
    assert rows == expected
    n_progress = sum(len(s) for p in log["planners"] for s in p["progress"])
    assert con.execute("SELECT COUNT(*) FROM progress").fetchone()[0] == n_progress
    assert con.execute("SELECT mc_runs, runcount FROM experiments").fetchall() == [(40, 2)]
    assert con.execute("SELECT COUNT(*) FROM enums WHERE name = 'status'").fetchone()[0] == 10


def _log(**planner):
    p = PlannerRuns("p", {"k": 1}, [("time", "REAL"), ("ok", "BOOLEAN")], [{"time": float("inf"), "ok": True}, {}],
                    **planner)
    return BenchmarkLog("e", [p], 1.0, 0.0, 2, 3.0, 7, "host", datetime(2026, 1, 2, 3, 4, 5))


def test_writer_values_and_refusals(tmp_path):
    path = write_ompl_log(tmp_path / "x.log", _log())
    parsed = Grammar(path.read_text()).logfile()
    assert parsed["planners"][0]["runs"][0]["time"] == math.inf and parsed["planners"][0]["runs"][1] == {
        "time": None, "ok": None}
    db = write_benchmark_db(tmp_path / "x.db", _log())
    assert sqlite3.connect(db).execute("SELECT time, ok FROM runs").fetchall() == [(None, 1), (None, None)]
    with pytest.raises(RiskplanError, match="letters, digits"):
        log_lines(_log(progress_properties=[("best-cost", "REAL")], progress=[[], []]))
    with pytest.raises(RiskplanError, match="progress series"):
        log_lines(_log(progress_properties=[("time", "REAL")], progress=[[]]))
    bad = _log()
    bad.planners[0].run_properties.append(("x", "STRING"))
    with pytest.raises(RiskplanError, match="type 'STRING'"):
        log_lines(bad)
