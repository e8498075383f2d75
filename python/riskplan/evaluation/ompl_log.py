"""Benchmark results in OMPL's formats, for Planner Arena and OMPL's scripts.

- :func:`write_ompl_log`: the benchmark *log* file, in the grammar OMPL
  documents (doc/markdown/benchmark.md, "The benchmark logfile format"):
  preamble (library version, experiment name and properties, host, date,
  setup and CPU blocks, seed, time and memory limits, runs per planner,
  total time, enum types), then per planner its common properties, its
  typed per-run properties and one line per run, and, for anytime planners,
  typed progress properties with one line of samples per run.
- :func:`write_benchmark_db`: the SQLite database that OMPL's
  ``ompl_benchmark_statistics.py`` makes from such logs, with the same five
  tables (experiments, plannerConfigs, enums, runs, progress; one column per
  property, spaces in names turned to underscores) and the two views
  (bestPlannerConfigsPerExperiment, bestPlannerConfigs) Planner Arena reads.

Property types are OMPL's: BOOLEAN (0/1), INTEGER, REAL, ENUM (an index into
an enum type of the preamble). A missing value is written empty; inf and nan
as such (the database stores them as NULL, as OMPL's script does).
"""

from __future__ import annotations

import math
import sqlite3
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from riskplan.errors import RiskplanError
from riskplan.files import write_text_atomic

TYPES = ("BOOLEAN", "INTEGER", "REAL", "ENUM")
#: ompl::base::PlannerStatus, in its order (the ``status`` enum of every OMPL log)
PLANNER_STATUS = ("Unknown status", "Invalid start", "Invalid goal", "Unrecognized goal type", "Timeout",
                  "Approximate solution", "Exact solution", "Crash", "Abort", "Infeasible")


@dataclass
class PlannerRuns:
    """One planner configuration's runs.

    ``run_properties``: [(name, TYPE)]; ``runs``: one {name: value} per run (absent or None: no value).
    ``progress_properties``: [(name, TYPE)], ``("time", "REAL")`` first by OMPL's convention; ``progress``:
    one list of samples {name: value} per run (empty: not an anytime planner).
    """

    name: str
    common: dict = field(default_factory=dict)
    run_properties: list = field(default_factory=list)
    runs: list = field(default_factory=list)
    progress_properties: list = field(default_factory=list)
    progress: list = field(default_factory=list)


@dataclass
class BenchmarkLog:
    """One experiment: the preamble's fields and the planners' runs (times in s, memory in MB)."""

    experiment: str
    planners: list
    time_limit_s: float
    memory_limit_mb: float
    runs_per_planner: int
    total_time_s: float
    seed: int
    host: str
    date: datetime
    setup: str = ""
    cpuinfo: str = ""
    library: str = "riskplan"
    version: str = "0.0.0"
    properties: dict = field(default_factory=dict)   # name -> (TYPE, value): experiment properties
    enums: dict = field(default_factory=lambda: {"status": PLANNER_STATUS})


def _check_name(name: str, what: str) -> None:
    if not name or "\n" in name or ";" in name or "," in name or "|" in name:
        raise RiskplanError(f"OMPL log: bad {what} {name!r} (no newlines, ';', ',' or '|')")
    if what == "property name" and not name.replace(" ", "_").replace("_", "").isalnum():
        raise RiskplanError(f"OMPL log: property {name!r}: letters, digits, spaces and '_' only (OMPL's script "
                            "makes each a SQL column, spaces turned to '_')")


def _value(v, kind: str) -> str:
    if v is None:
        return ""
    if kind == "BOOLEAN":
        return "1" if v else "0"
    if kind in ("INTEGER", "ENUM"):
        return str(int(v))
    x = float(v)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def _block_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if not line.startswith("|>>>")]


def _block(text: str) -> list[str]:
    return ["<<<|", *_block_lines(text), "|>>>"]


def _block_text(text: str) -> str:
    """A multi-line block as the log's reader gets it back: each line with its newline."""
    return "".join(line + "\n" for line in _block_lines(text))


def log_lines(log: BenchmarkLog) -> list[str]:
    """The log file's lines (without newlines)."""
    lines = [f"{log.library} version {log.version}", f"Experiment {log.experiment.replace(' ', '_') or 'NO_NAME'}"]
    if log.properties:
        lines.append(f"{len(log.properties)} experiment properties")
        for name, (kind, value) in log.properties.items():
            if not name or any(ch.isspace() for ch in name) or "=" in name:
                raise RiskplanError(f"OMPL log: experiment property {name!r}: no spaces or '=' in the name")
            if kind not in ("INTEGER", "REAL"):
                raise RiskplanError(f"OMPL log: experiment property {name!r}: type must be INTEGER or REAL")
            lines.append(f"{name} {kind} = {_value(value, kind)}")
    lines.append(f"Running on {log.host.replace(' ', '_') or 'UNKNOWN'}")
    lines.append(f"Starting at {log.date.strftime('%Y-%b-%d %H:%M:%S')}")
    lines += _block(log.setup) + _block(log.cpuinfo)
    lines += [f"{int(log.seed)} is the random seed", f"{float(log.time_limit_s)!r} seconds per run",
              f"{float(log.memory_limit_mb)!r} MB per run", f"{int(log.runs_per_planner)} runs per planner",
              f"{float(log.total_time_s)!r} seconds spent to collect the data"]
    lines.append(f"{len(log.enums)} enum type" + ("s" if len(log.enums) != 1 else ""))
    for name, values in log.enums.items():
        lines.append("|".join([name, *values]))
    lines.append(f"{len(log.planners)} planners")
    for p in log.planners:
        _check_name(p.name, "planner name")
        lines.append(p.name)
        lines.append(f"{len(p.common)} common properties")
        lines += [f"{k} = {v}" for k, v in sorted(p.common.items())]
        for name, kind in [*p.run_properties, *p.progress_properties]:
            _check_name(name, "property name")
            if kind not in TYPES:
                raise RiskplanError(f"OMPL log: property {name!r}: type {kind!r} is not one of {', '.join(TYPES)}")
        lines.append(f"{len(p.run_properties)} properties for each run")
        lines += [f"{name} {kind}" for name, kind in p.run_properties]
        lines.append(f"{len(p.runs)} runs")
        for run in p.runs:
            lines.append("".join(f"{_value(run.get(name), kind)}; " for name, kind in p.run_properties))
        if p.progress_properties and p.progress:
            if len(p.progress) != len(p.runs):
                raise RiskplanError(f"OMPL log: planner {p.name}: {len(p.progress)} progress series for "
                                    f"{len(p.runs)} runs")
            lines.append(f"{len(p.progress_properties)} progress properties for each run")
            lines += [f"{name} {kind}" for name, kind in p.progress_properties]
            lines.append(f"{len(p.progress)} runs")
            for series in p.progress:
                lines.append("".join("".join(f"{_value(s.get(name), kind)}," for name, kind in p.progress_properties)
                                     + ";" for s in series))
        lines.append(".")
    return lines


def write_ompl_log(path, log: BenchmarkLog) -> Path:
    return write_text_atomic(path, "\n".join(log_lines(log)) + "\n")


def _column(name: str) -> str:
    col = name.replace(" ", "_")
    if not col.replace("_", "").isalnum():
        raise RiskplanError(f"benchmark database: property {name!r} does not make a column name")
    return col


def _sql_value(v, kind: str):
    if v is None:
        return None
    if kind == "REAL":
        x = float(v)
        return None if not math.isfinite(x) else x
    return int(v)


def write_benchmark_db(path, logs) -> Path:
    """Write (replace) the SQLite database of one experiment or a list of them, as
    ompl_benchmark_statistics.py makes it from their log files."""
    logs = [logs] if isinstance(logs, BenchmarkLog) else list(logs)
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.unlink(missing_ok=True)
    con = sqlite3.connect(tmp)
    try:
        _create(con)
        for log in logs:
            _fill(con, log)
        _views(con)
        con.commit()
    finally:
        con.close()
    tmp.replace(path)
    return path


def _columns(c, table: str) -> set:
    return {row[1] for row in c.execute(f"PRAGMA table_info({table})")}


def _create(con: sqlite3.Connection) -> None:
    con.execute("PRAGMA foreign_keys = ON")
    con.executescript("""
        CREATE TABLE experiments (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512), totaltime REAL,
            timelimit REAL, memorylimit REAL, runcount INTEGER, version VARCHAR(128), hostname VARCHAR(1024),
            cpuinfo TEXT, date DATETIME, seed VARCHAR(24), setup TEXT);
        CREATE TABLE plannerConfigs (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) NOT NULL, settings TEXT);
        CREATE TABLE enums (name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY (name, value));
        CREATE TABLE runs (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
            FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
            FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
        CREATE TABLE progress (runid INTEGER, time REAL, PRIMARY KEY (runid, time),
            FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
    """)


def _fill(con: sqlite3.Connection, log: BenchmarkLog) -> None:
    c = con.cursor()
    for name, values in log.enums.items():
        c.executemany("INSERT OR IGNORE INTO enums VALUES (?, ?, ?)", [(name, i, v) for i, v in enumerate(values)])
    exp_cols = {_column(n): (kind, v) for n, (kind, v) in log.properties.items()}
    have = _columns(c, "experiments")
    for col, (kind, _) in exp_cols.items():
        if col not in have:
            c.execute(f"ALTER TABLE experiments ADD {col} {kind}")
    cols = ["name", "totaltime", "timelimit", "memorylimit", "runcount", "version", "hostname", "cpuinfo", "date",
            "seed", "setup", *exp_cols]
    vals = [log.experiment, log.total_time_s, log.time_limit_s, log.memory_limit_mb, log.runs_per_planner,
            f"{log.library} {log.version}", log.host, _block_text(log.cpuinfo),
            log.date.strftime("%Y-%b-%d %H:%M:%S"), str(log.seed), _block_text(log.setup),
            *(_sql_value(v, kind) for kind, v in exp_cols.values())]
    c.execute(f"INSERT INTO experiments ({', '.join(cols)}) VALUES ({', '.join('?' * len(vals))})", vals)
    experiment_id = c.lastrowid
    run_cols, progress_cols = _columns(c, "runs"), _columns(c, "progress")
    for p in log.planners:
        settings = "".join(f"{k} = {v}\n;" for k, v in sorted(p.common.items()))
        found = c.execute("SELECT id FROM plannerConfigs WHERE name = ? AND settings = ?",
                          (p.name, settings)).fetchone()
        if found:
            planner_id = found[0]
        else:
            c.execute("INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)", (p.name, settings))
            planner_id = c.lastrowid
        for name, kind in p.run_properties:
            if _column(name) not in run_cols:
                c.execute(f"ALTER TABLE runs ADD {_column(name)} {kind}")
                run_cols.add(_column(name))
        for name, kind in p.progress_properties:
            if _column(name) not in progress_cols:
                c.execute(f"ALTER TABLE progress ADD {_column(name)} {kind}")
                progress_cols.add(_column(name))
        names = [_column(n) for n, _ in p.run_properties]
        pnames = [_column(n) for n, _ in p.progress_properties]
        for i, run in enumerate(p.runs):
            row = [experiment_id, planner_id, *(_sql_value(run.get(n), k) for n, k in p.run_properties)]
            c.execute(f"INSERT INTO runs (experimentid, plannerid{''.join(', ' + n for n in names)}) "
                      f"VALUES ({', '.join('?' * len(row))})", row)
            run_id = c.lastrowid
            for s in (p.progress[i] if p.progress else []):
                prow = [run_id, *(_sql_value(s.get(n), k) for n, k in p.progress_properties)]
                c.execute(f"INSERT OR IGNORE INTO progress (runid{''.join(', ' + n for n in pnames)}) "
                          f"VALUES ({', '.join('?' * len(prow))})", prow)


def _views(con: sqlite3.Connection) -> None:
    """Planner Arena's two views: per experiment and overall, each planner's best configuration (highest
    solved rate, then lowest mean time)."""
    c = con.cursor()
    run_cols = _columns(c, "runs")
    per_config = """SELECT runs.plannerid AS plannerid, plannerConfigs.name AS plannerName,
        runs.experimentid AS experimentid, AVG(runs.solved) AS avg_solved, AVG(runs.time) AS avg_total_time
        FROM runs JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid"""
    if "solved" in run_cols and "time" in run_cols:
        c.execute(f"""CREATE VIEW bestPlannerConfigsPerExperiment AS SELECT plannerid, experimentid,
            MIN(avg_solved) AS avg_solved, avg_total_time FROM ({per_config} GROUP BY runs.plannerid,
            runs.experimentid) GROUP BY plannerName, experimentid ORDER BY avg_solved DESC, avg_total_time ASC""")
        c.execute(f"""CREATE VIEW bestPlannerConfigs AS SELECT plannerid, MIN(avg_solved) AS avg_solved,
            avg_total_time FROM ({per_config} GROUP BY runs.plannerid) GROUP BY plannerName
            ORDER BY avg_solved DESC, avg_total_time ASC""")
