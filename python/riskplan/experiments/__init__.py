"""Experiments over many plans: the paper's experiment, risk-weight sweeps,
and the executors that run their cases in parallel (local processes or Ray)."""

from riskplan.experiments.case import PlanCase, run_case
from riskplan.experiments.executors import EXECUTORS, TaskRun, run_tasks
from riskplan.experiments.experiment import ExperimentConfig, ExperimentResult, PlannerSetup, run_experiment
from riskplan.experiments.sweep import SweepConfig, SweepResult, run_sweep

__all__ = ["EXECUTORS", "ExperimentConfig", "ExperimentResult", "PlanCase", "PlannerSetup", "SweepConfig",
           "SweepResult", "TaskRun", "run_case", "run_experiment", "run_sweep", "run_tasks"]
