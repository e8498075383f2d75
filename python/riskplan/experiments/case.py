"""One unit of experimental work: plan a scenario end to end with given
options and seed, then validate every stage by Monte Carlo on the
ground-truth slip simulator. Runs in a worker process; returns plain data.

Every stage of one case is validated with the same Monte Carlo seed, and so
are the cases of one seed: common random numbers (the same obstacle
displacements and noise streams), so differences between plans are not
sampling noise of the validation.
"""

from __future__ import annotations

import functools
import json
import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np


@dataclass(frozen=True)
class PlanCase:
    """label: the planner's name in tables ("risk-aware"); seed: AO-RRT seed;
    scenario: ``Scenario.to_dict()`` (rebuilt in the worker); aorrt: AoRrtOptions
    overrides (its seed is ``seed``); refiner: "scp", "ipopt" or "none"; refine:
    RefineOptions overrides (nested); mc_runs: Monte Carlo runs per stage (0 = none);
    mc_seed: their seed; model / conformal: files (None = bundled)."""

    label: str
    seed: int
    scenario: dict
    aorrt: dict = field(default_factory=dict)
    refiner: str = "scp"
    refine: dict = field(default_factory=dict)
    mc_runs: int = 1000
    mc_seed: int = 0
    model: str | None = None
    conformal: str | None = None
    tag: dict = field(default_factory=dict)  # caller's bookkeeping (e.g. the sweep's risk weight), copied to the record
    paper_step: bool = False  # also refine the AO-RRT plan with the paper's step (PAPER_STEP_STAGE)


@dataclass(frozen=True)
class BatchSettings:
    """What every case of a batch (experiment or sweep) shares: aorrt (AoRrtOptions
    overrides; an iteration budget keeps a batch machine-independent), refiner,
    refine (RefineOptions overrides, nested), mc_runs (Monte Carlo runs per stage, 0 = none),
    model / conformal files (None = bundled); paper_step: with the SCP refiner, also refine each AO-RRT plan
    with the paper's step (curvature "none", eqs. 7-8 as written) and report it as the stage
    ``PAPER_STEP_STAGE`` beside the default step's ``scp``."""

    aorrt: dict = field(default_factory=dict)
    refiner: str = "scp"
    refine: dict = field(default_factory=dict)
    mc_runs: int = 1000
    model: str | None = None
    conformal: str | None = None
    paper_step: bool = False

    def case(self, label: str, seed: int, scenario: dict, aorrt: dict, tag: dict | None = None) -> PlanCase:
        """One case of this batch; ``aorrt`` overrides the shared AO-RRT options; Monte Carlo seed = ``seed``."""
        return PlanCase(label=label, seed=int(seed), scenario=scenario, aorrt={**self.aorrt, **aorrt},
                        refiner=self.refiner, refine=dict(self.refine), mc_runs=self.mc_runs, mc_seed=int(seed),
                        model=self.model, conformal=self.conformal, tag=dict(tag or {}),
                        paper_step=self.paper_step and self.refiner == "scp")


#: the stage name of the paper's step beside the default one (BatchSettings.paper_step)
PAPER_STEP_STAGE = "scp_paper_step"


def paper_step_options(refine: dict):
    """The refinement options of ``refine`` (nested overrides) with the paper's step: curvature "none"."""
    from riskplan.refine.stage import refine_options

    return refine_options({**refine, "progress": False, "step": {**refine.get("step", {}), "curvature": "none"}})


@functools.lru_cache(maxsize=4)
def _model(path):
    from riskplan.dynamics import load_model

    return load_model(path)


@functools.lru_cache(maxsize=4)
def _conformal(path):
    from riskplan.dynamics import load_conformal

    return load_conformal(path)


@functools.lru_cache(maxsize=8)
def _scenario(text: str, source: str):
    """One Scenario object per distinct scenario in a worker, so the SCP's compiled functions are reused."""
    from riskplan.scenario import scenario_from_dict

    return scenario_from_dict(json.loads(text), source=source)


def run_case(case: PlanCase) -> dict:
    """Plan and validate one case (and, with ``paper_step``, the paper's step beside the default one); a JSON-able
    record (see ``PlanCase``)::

        {"label", "seed", "tag", "status", "final_stage", "refiner_error", "time_s",
         "stages": {name: {"status", "metrics", "montecarlo", "trajectory"}}}
    """
    from riskplan.end_to_end import plan
    from riskplan.refine.stage import refine_plan
    from riskplan.evaluation import validate_plan

    t0 = time.perf_counter()
    scenario = _scenario(json.dumps(case.scenario, sort_keys=True), f"scenario of case {case.label}")
    model, conformal = _model(case.model), _conformal(case.conformal)
    aorrt = dict(case.aorrt, seed=case.seed)
    result = plan(scenario, case.refiner, model, conformal, aorrt=aorrt, refine=dict(case.refine, progress=False))
    def record(stage) -> dict:
        rec = {"status": stage.status, "metrics": dict(stage.metrics)}
        if stage.metrics:
            rec["trajectory"] = stage.trajectory.to_lists()
            if case.mc_runs > 0:
                rec["montecarlo"] = validate_plan(scenario, stage.dense, case.mc_runs, case.mc_seed, model)
        return rec

    stages = {name: record(stage) for name, stage in result.stages.items()}
    first = result.stages["aorrt"]
    if case.paper_step and first.has_solution:
        refined, note = refine_plan(scenario, first, "scp", model, conformal, paper_step_options(case.refine))
        stages[PAPER_STEP_STAGE] = record(refined) if refined is not None else {"status": "failed", "error": note,
                                                                                 "metrics": {}}
    return {"label": case.label, "seed": case.seed, "tag": dict(case.tag), "status": result.status,
            "final_stage": result.final_stage, "refiner_error": result.refiner_error,
            "time_s": time.perf_counter() - t0, "stages": stages}


def stage_view(stage_record: dict) -> SimpleNamespace:
    """A stage of a ``run_case`` record as an object with status, metrics and the trajectory's arrays (states,
    controls, durations, substeps, dense), what riskplan.planning.trajectory_io and the figures take."""
    t = stage_record["trajectory"]
    return SimpleNamespace(status=stage_record["status"], metrics=stage_record["metrics"],
                           **{k: np.asarray(v) for k, v in t.items()})
