"""The paper's experiment ("Experiments and Results"): risk-neutral and
risk-aware AO-RRT, each before and after SCP, over several seeds, every plan
validated by Monte Carlo on the ground-truth slip simulator.

    config = ExperimentConfig(seeds=tuple(range(1, 11)))
    result = run_experiment(config, "out/experiment")

Writes into the output folder:

- ``results.json`` (format ``riskplan.experiment/1``): ``rows`` (one per
  planner and stage: median/min/max of joint_collision_risk, control_cost,
  min_clearance, mc_collision_rate, mc_rms_tracking_error_m), ``seeds``,
  ``config``, ``targets`` (the issue's targets, each with its measured value
  and whether it is met), ``cases`` (per plan metrics and Monte Carlo, no
  trajectories), ``errors``, ``interrupted``.
- ``results.md``: the table, the paper's numbers and the targets.
- ``plans/<planner>_seed<S>.json``: every plan as ``riskplan.trajectory/1``.
- ``checkpoints/<planner>_seed<S>.json``: each case's record, written as it
  finishes, so an interrupted run resumes with ``resume=True`` (CLI
  ``--resume``) and plans only the cases not yet done.

The figures (``trajectories.png``, both planners over the risk map as the
paper's figure pair; ``ensemble.png``, the tracked disturbance ensemble;
``montecarlo.png``, planned risk against collisions) are drawn from the
returned :class:`ExperimentResult` by
:func:`riskplan.viz.experiment_plot.save_experiment_figures` (the CLI
does), so this layer writes data and never imports matplotlib.

The AO-RRT budget is an iteration count, not wall time, so a run is the same
on any machine and under any load.
"""

from __future__ import annotations

import json
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from riskplan.errors import RiskplanError
from riskplan.experiments import summary
from riskplan.experiments.case import PAPER_STEP_STAGE, BatchSettings, run_case, stage_view
from riskplan.experiments.executors import output_folder, run_tasks
from riskplan.experiments.settings import AORRT_BUDGET, RISK_AWARE, RISK_NEUTRAL
from riskplan.files import dumps_json, read_json, write_json_atomic, write_text_atomic

FORMAT = "riskplan.experiment/1"
STAGES = ("aorrt", "scp", PAPER_STEP_STAGE)  # the last: the paper's step beside the default (ExperimentConfig)

# The paper's reported numbers (Experiments and Results).
PAPER = {
    ("risk-neutral", "aorrt"): {"joint_collision_risk": 0.94},
    ("risk-neutral", "scp"): {"joint_collision_risk": 0.29, "control_cost": 18.6},
    ("risk-aware", "scp"): {"joint_collision_risk": 6e-3, "control_cost": 18.4},
}

__all__ = ["AORRT_BUDGET", "RISK_AWARE", "RISK_NEUTRAL", "ExperimentConfig", "ExperimentResult", "PlannerSetup",
           "representative", "run_experiment"]


@dataclass(frozen=True)
class PlannerSetup:
    """label: row name; aorrt: AoRrtOptions overrides of this planner."""

    label: str
    aorrt: dict


@dataclass(frozen=True)
class ExperimentConfig(BatchSettings):
    """scenario: bundled name or YAML path; seeds: AO-RRT seeds (Monte Carlo
    uses the same seed for every plan of one seed). The AO-RRT budget
    ``aorrt`` (shared by both planners) is an iteration count; time_limit is
    only a guard. The risk-aware planner uses alpha = 0.01: RiskSDF's margin
    kappa(0.01) sigma = 2.67 sigma then covers the gap between the paper
    scenario's two sigma = 0.1 m obstacles (2.5 sigma of clearance), which
    alpha = 0.1 (1.75 sigma) would leave open. refine: RefineOptions overrides,
    the same for both planners (the paper's SCP is risk-aware in both rows). paper_step (on): each AO-RRT plan is
    also refined with the paper's step (curvature "none"), reported as the stage scp_paper_step beside the
    default step's scp; the targets are checked on the default step."""

    scenario: str = "paper"
    seeds: tuple = tuple(range(1, 11))
    planners: tuple = (PlannerSetup("risk-neutral", RISK_NEUTRAL), PlannerSetup("risk-aware", RISK_AWARE))
    aorrt: dict = field(default_factory=lambda: dict(AORRT_BUDGET))
    paper_step: bool = True

    def __post_init__(self):
        if not self.seeds:
            raise RiskplanError("experiment: at least one seed is needed")
        if len({p.label for p in self.planners}) != len(self.planners):
            raise RiskplanError("experiment: planner labels must be distinct")
        if self.mc_runs < 0:
            raise RiskplanError(f"experiment: mc_runs must be >= 0, got {self.mc_runs}")

    def cases(self, scenario) -> list:
        d = scenario.to_dict()
        return [self.case(p.label, s, d, p.aorrt) for s in self.seeds for p in self.planners]

    def to_dict(self) -> dict:
        d = asdict(self)
        d["seeds"] = list(self.seeds)
        return d


@dataclass(frozen=True)
class ExperimentResult:
    """rows, targets: the table; records: run_case records (None where unfinished), in case order; labels: the
    planners in config order; ensemble: the first planner's representative AO-RRT plan tracked under all of M
    ({"seed", "edges": [EdgeEnsemble], "riskiest_edge"}) or None; files: what was written (the figures add to
    it)."""

    rows: list
    records: list
    targets: list
    errors: dict
    interrupted: bool
    files: dict
    labels: tuple = ()
    ensemble: dict | None = None


def representative(records: list, label: str):
    """The case whose final R_traj is the (lower) median of its planner."""
    mine = [r for r in records if r is not None and r["label"] == label and r["final_stage"]]
    if not mine:
        return None
    key = [r["stages"][r["final_stage"]]["metrics"]["joint_collision_risk"] for r in mine]
    return mine[int(np.argsort(key)[(len(key) - 1) // 2])]


def check_targets(rows: list) -> list:
    """The issue's targets on the paper scenario, each with its measured value and whether it holds."""
    def med(planner, stage, key):
        r = summary.find_row(rows, planner, stage)
        return r[key]["median"] if r and r[key]["n"] else float("nan")

    rn_a, rn_s = med("risk-neutral", "aorrt", "joint_collision_risk"), med("risk-neutral", "scp", "joint_collision_risk")
    ra_s = med("risk-aware", "scp", "joint_collision_risk")
    c_rn, c_ra = med("risk-neutral", "scp", "control_cost"), med("risk-aware", "scp", "control_cost")
    cut = 1.0 - rn_s / rn_a if rn_a > 0 else float("nan")
    ratio = c_ra / c_rn if c_rn > 0 else float("nan")
    t = [("risk-neutral AO-RRT R_traj >= 0.9", rn_a, rn_a >= 0.9),
         ("SCP cuts risk-neutral R_traj by >= 60%", cut, cut >= 0.6),
         ("risk-aware + SCP R_traj <= 0.01", ra_s, ra_s <= 0.01),
         ("risk-aware + SCP cost within 10% of risk-neutral + SCP (ratio <= 1.10)", ratio, ratio <= 1.10)]
    return [{"target": name, "measured": float(v), "met": bool(ok)} for name, v, ok in t]


def markdown_report(scenario_name: str, config: ExperimentConfig, rows: list, targets: list, interrupted: bool) -> str:
    seeds = ", ".join(str(s) for s in config.seeds)
    lines = [f"# Experiment on `{scenario_name}`", "",
             f"Seeds {seeds}; median [min, max] over seeds. R_traj is the paper's joint collision risk over the knots; "
             f"control cost is the effort integral sum (R_v v^2 + R_w w^2) dt; the Monte Carlo (MC) columns track "
             f"each plan {config.mc_runs} times on the ground-truth slip simulator with obstacle boundaries drawn "
             "from their uncertainty.", ""]
    if interrupted:
        lines += ["**Interrupted**: only the cases finished before Ctrl-C are in this table.", ""]
    lines += [summary.markdown_table(rows), "", "## The paper's numbers", "",
              "| planner | stage | R_traj | control cost |", "|---|---|---|---|"]
    for (planner, stage), v in PAPER.items():
        lines.append(f"| {planner} | {stage} | {v['joint_collision_risk']:g} | {v.get('control_cost', '–')} |")
    lines += ["", "Control costs are not comparable across the two: the paper's units, weights and durations are not "
              "given.", "", "## Targets", "", "| target | measured | met |", "|---|---|---|"]
    for t in targets:
        lines.append(f"| {t['target']} | {t['measured']:.4g} | {'yes' if t['met'] else '**no**'} |")
    lines += ["", "Planners: " + "; ".join(f"{p.label}: {p.aorrt}" for p in config.planners)
              + f"; shared AO-RRT budget {config.aorrt}; refinement overrides {config.refine or 'none (defaults)'}.", ""]
    return "\n".join(lines)


def _case_summary(r: dict) -> dict:
    return {"label": r["label"], "seed": r["seed"], "status": r["status"], "final_stage": r["final_stage"],
            "refiner_error": r["refiner_error"], "time_s": r["time_s"],
            "stages": {k: {kk: vv for kk, vv in v.items() if kk != "trajectory"} for k, v in r["stages"].items()}}


def _write_plan(path: Path, scenario_name: str, record: dict):
    from riskplan.planning.trajectory_io import trajectory_document, write_trajectory

    final = record["final_stage"]
    if not final:
        return
    stages = {k: {"status": v["status"], "metrics": v["metrics"], **({"montecarlo": v["montecarlo"]}
                                                                     if "montecarlo" in v else {})}
              for k, v in record["stages"].items()}
    write_trajectory(path, trajectory_document(scenario_name, stage_view(record["stages"][final]), stages,
                                               record["status"]))


def write_outputs(scenario, config: ExperimentConfig, records: list, errors: dict, interrupted: bool, out: Path,
                  ensemble: bool = True) -> ExperimentResult:
    labels = [p.label for p in config.planners]
    rows = [r for r in summary.rows(records, labels, list(STAGES)) if r["cases"] or r["stage"] != PAPER_STEP_STAGE]
    targets = check_targets(rows)
    done = [r for r in records if r is not None]
    doc = {"format": FORMAT, "scenario": scenario.name, "seeds": list(config.seeds), "rows": rows,
           "targets": targets, "config": config.to_dict(), "interrupted": interrupted,
           "errors": {str(k): v for k, v in errors.items()}, "cases": [_case_summary(r) for r in done]}
    files = {"results": out / "results.json", "table": out / "results.md"}
    write_json_atomic(files["results"], doc)
    write_text_atomic(files["table"], markdown_report(scenario.name, config, rows, targets, interrupted))
    (out / "plans").mkdir(exist_ok=True)
    for r in done:
        _write_plan(out / "plans" / f"{r['label']}_seed{r['seed']}.json", scenario.name, r)
    return ExperimentResult(rows, records, targets, dict(errors), interrupted, files, tuple(labels),
                            representative_ensemble(scenario, config, done, labels[0]) if ensemble else None)


def representative_ensemble(scenario, config: ExperimentConfig, done: list, label: str):
    """The representative AO-RRT plan of ``label`` tracked under all of M, with the planner's gains and alpha."""
    from riskplan.dynamics import load_conformal, load_model
    from riskplan.planning import aorrt_options, build_problem
    from riskplan.planning.ensemble import edge_ensembles, riskiest_edge

    rep = representative(done, label)
    if rep is None or "aorrt" not in rep["stages"] or not rep["stages"]["aorrt"]["metrics"]:
        return None
    v = stage_view(rep["stages"]["aorrt"])
    planner = next(p for p in config.planners if p.label == label)
    options = aorrt_options(**{k: v_ for k, v_ in planner.aorrt.items() if k != "seed"})
    problem = build_problem(scenario, load_model(config.model), load_conformal(config.conformal))
    edges = edge_ensembles(problem, v.states, v.controls, v.substeps, options.control, options.alpha)
    return {"seed": rep["seed"], "label": label, "edges": edges, "riskiest_edge": riskiest_edge(scenario, v.dense,
                                                                                               v.substeps)}


def case_line(r: dict) -> str:
    parts = []
    for name, s in r["stages"].items():
        if s["metrics"]:
            mc = s.get("montecarlo")
            parts.append(f"{name} R_traj {s['metrics']['joint_collision_risk']:.3g} cost "
                         f"{s['metrics']['control_cost']:.3f}" + (f" MC {mc['collision_rate']:.3f}" if mc else ""))
    return f"{r['label']} seed {r['seed']}: " + "; ".join(parts or [r["status"]]) + f" ({r['time_s']:.0f} s)"


def checkpoint_path(out: Path, case) -> Path:
    """Where a finished case's record is kept (``OUT/checkpoints/LABEL_seedN.json``)."""
    label = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in case.label)
    return out / "checkpoints" / f"{label}_seed{case.seed}.json"


def _write_checkpoint(out: Path, case, record: dict) -> None:
    path = checkpoint_path(out, case)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, {"case": asdict(case), "record": record}, indent=None)


def _read_checkpoint(out: Path, case):
    """The record of ``case`` from an earlier run, or None (absent, unreadable, or of a different case)."""
    path = checkpoint_path(out, case)
    if not path.exists():
        return None
    try:
        doc = read_json(path, "checkpoint")
    except RiskplanError:
        return None
    same = isinstance(doc, dict) and doc.get("case") == json.loads(dumps_json(asdict(case), indent=None))
    return doc.get("record") if same else None


def run_experiment(config: ExperimentConfig, out, executor: str = "process", workers: int | None = None,
                   address: str | None = None, progress: bool = True, log=None, resume: bool = False
                   ) -> ExperimentResult:
    """Run every (seed, planner) case and write the outputs (see the module docstring).
    ``log(line)`` receives one line per finished case (default: stderr). Each finished case is checkpointed
    at once (``checkpoint_path``); with ``resume``, cases whose checkpoint matches exactly (same scenario,
    options, seed, model files) are taken from it instead of being planned again."""
    from riskplan.scenario import load_scenario

    out = output_folder(out)
    scenario = load_scenario(config.scenario)
    log = log or (lambda line: print(line, file=sys.stderr, flush=True))
    cases = config.cases(scenario)
    records = [_read_checkpoint(out, c) if resume else None for c in cases]
    todo = [i for i, r in enumerate(records) if r is None]
    if resume:
        log(f"resuming: {len(cases) - len(todo)} of {len(cases)} cases from {out / 'checkpoints'}")

    def finished(j, record):
        _write_checkpoint(out, cases[todo[j]], record)
        log(case_line(record))

    run = run_tasks(run_case, [cases[i] for i in todo], executor=executor, workers=workers, address=address,
                    progress=progress, desc="experiment", on_result=finished)
    errors = {}
    for j, record in enumerate(run.results):
        records[todo[j]] = record
    for j, e in run.errors.items():
        errors[todo[j]] = e
        log(f"{cases[todo[j]].label} seed {cases[todo[j]].seed} failed: {e}")
    return write_outputs(scenario, config, records, errors, run.interrupted, out)
