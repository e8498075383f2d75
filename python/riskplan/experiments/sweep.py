"""The risk–cost trade-off: plan one scenario over a list of AO-RRT risk
weights and seeds, validate each plan by Monte Carlo, and tabulate control
cost against joint collision risk and collision rate.

    result = run_sweep(SweepConfig("paper", risk_weights=(0, 5, 20, 50)), "out/sweep")

Writes ``sweep.json`` (format ``riskplan.sweep/1``; rewritten after every
finished plan, so an interrupted sweep keeps what finished), ``sweep.md``
(one row per weight: median [min, max] over seeds). The Pareto figure
(``pareto.png``) is drawn from the returned :class:`SweepResult` by
:func:`riskplan.viz.experiment_plot.save_sweep_figure` (the CLI does).
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

from riskplan.errors import RiskplanError
from riskplan.experiments import summary
from riskplan.experiments.case import BatchSettings, run_case
from riskplan.files import write_json_atomic, write_text_atomic
from riskplan.experiments.executors import output_folder, run_tasks
from riskplan.experiments.settings import AORRT_BUDGET, RISK_AWARE

FORMAT = "riskplan.sweep/1"


@dataclass(frozen=True)
class SweepConfig(BatchSettings):
    """scenario: bundled name or YAML path; risk_weights: AO-RRT w_risk values
    (1/(m s)); seeds: AO-RRT seeds (each weight uses all of them, and one
    seed's plans share their Monte Carlo draws); alpha: CVaR tail probability
    of AO-RRT; aorrt: further AoRrtOptions (an iteration budget keeps the
    sweep machine-independent); refiner and refine as in ``riskplan plan``;
    mc_runs: Monte Carlo runs per plan (0 = none)."""

    scenario: str = "paper"
    risk_weights: tuple = (0.0, 5.0, 20.0, 50.0)
    seeds: tuple = (1, 2, 3)
    alpha: float = RISK_AWARE["alpha"]
    aorrt: dict = field(default_factory=lambda: dict(AORRT_BUDGET))

    def __post_init__(self):
        if not self.risk_weights:
            raise RiskplanError("sweep: give at least one risk weight")
        if any(not w >= 0 for w in self.risk_weights):
            raise RiskplanError(f"sweep: risk weights must be >= 0, got {list(self.risk_weights)}")
        if not self.seeds:
            raise RiskplanError("sweep: at least one seed is needed")

    def cases(self, scenario) -> list:
        d = scenario.to_dict()
        return [self.case(f"w={w:g}", s, d, {"risk_weight": float(w), "alpha": self.alpha}, {"risk_weight": float(w)})
                for w in self.risk_weights for s in self.seeds]

    def to_dict(self) -> dict:
        d = asdict(self)
        d["risk_weights"], d["seeds"] = list(self.risk_weights), list(self.seeds)
        return d


@dataclass(frozen=True)
class SweepResult:
    points: list       # one per finished plan (see pareto_points)
    rows: list         # one per weight, final stage
    interrupted: bool
    errors: dict
    files: dict


def pareto_points(records: list) -> list:
    """One point per finished plan: its final stage's cost, risk and Monte Carlo rate."""
    pts = []
    for r in records:
        if r is None or not r["final_stage"]:
            continue
        s = r["stages"][r["final_stage"]]
        mc = s.get("montecarlo")
        pts.append({"risk_weight": r["tag"]["risk_weight"], "seed": r["seed"], "stage": r["final_stage"],
                    "control_cost": s["metrics"]["control_cost"],
                    "joint_collision_risk": s["metrics"]["joint_collision_risk"],
                    "collision_probability": s["metrics"].get("collision_probability"),
                    "min_clearance": s["metrics"]["min_clearance"],
                    "mc_collision_rate": mc["collision_rate"] if mc else None,
                    "mc_ci95": mc["ci95"] if mc else None})
    return pts


def _rows(points: list, weights) -> list:
    out = []
    for w in weights:
        mine = [p for p in points if p["risk_weight"] == float(w)]
        out.append({"risk_weight": float(w), "plans": len(mine),
                    **{k: summary.stat(p[k] for p in mine)
                       for k in ("control_cost", "joint_collision_risk", "collision_probability", "min_clearance",
                                 "mc_collision_rate")}})
    return out


def _markdown(scenario_name: str, config: SweepConfig, rows: list, interrupted: bool) -> str:
    lines = [f"# Risk-weight sweep on `{scenario_name}`", "",
             f"AO-RRT alpha {config.alpha:g}, refiner {config.refiner}, seeds {list(config.seeds)}; "
             "median [min, max] over seeds of the final stage.", ""]
    if interrupted:
        lines += ["**Interrupted**: only the plans finished before Ctrl-C are here.", ""]
    lines += ["| w_risk | plans | control cost | R_traj | P(collision) | min clearance (m) | MC collision rate |",
              "|---|---|---|---|---|---|---|"]
    for r in rows:
        cells = [summary.cell(r[k], f) for k, f in (("control_cost", ".3f"), ("joint_collision_risk", ".3g"),
                                                     ("collision_probability", ".3g"), ("min_clearance", ".3f"),
                                                     ("mc_collision_rate", ".3f"))]
        lines.append(f"| {r['risk_weight']:g} | {r['plans']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _write_json(path: Path, doc: dict):
    write_json_atomic(path, doc)


def run_sweep(config: SweepConfig, out, executor: str = "process", workers: int | None = None,
              address: str | None = None, progress: bool = True, log=None) -> SweepResult:
    from riskplan.scenario import load_scenario

    out = output_folder(out)
    scenario = load_scenario(config.scenario)
    log = log or (lambda line: print(line, file=sys.stderr, flush=True))
    cases = config.cases(scenario)
    records = [None] * len(cases)
    files = {"results": out / "sweep.json", "table": out / "sweep.md"}

    def document(interrupted: bool, errors: dict) -> dict:
        pts = pareto_points(records)
        return {"format": FORMAT, "scenario": scenario.name, "config": config.to_dict(),
                "finished": len(pts), "total": len(cases), "interrupted": interrupted,
                "errors": {str(k): v for k, v in errors.items()}, "points": pts,
                "rows": _rows(pts, config.risk_weights)}

    def on_result(i, r):
        records[i] = r
        _write_json(files["results"], document(False, {}))
        final = r["stages"].get(r["final_stage"], {}).get("metrics", {})
        log(f"w_risk {r['tag']['risk_weight']:g} seed {r['seed']}: "
            + (f"R_traj {final['joint_collision_risk']:.3g} cost {final['control_cost']:.3f}" if final else r["status"])
            + f" ({r['time_s']:.0f} s)")

    run = run_tasks(run_case, cases, executor=executor, workers=workers, address=address, progress=progress,
                    desc="sweep", on_result=on_result)
    for i, e in run.errors.items():
        log(f"w_risk {cases[i].tag['risk_weight']:g} seed {cases[i].seed} failed: {e}")
    doc = document(run.interrupted, run.errors)
    _write_json(files["results"], doc)
    write_text_atomic(files["table"], _markdown(scenario.name, config, doc["rows"], run.interrupted))
    return SweepResult(doc["points"], doc["rows"], run.interrupted, dict(run.errors), files)
