"""Rover dynamics (paper, "Dynamics"): the nominal first-order velocity model,
the learned residual Phi(v)u, the ground-truth slip simulator that stands in
for motion-capture logs, training, and the conformal disturbance set M."""

from riskplan.dynamics.model_file import RoverModelFile, load_model, default_model_path
from riskplan.dynamics.conformal import ConformalSet, load_conformal, default_conformal_path

__all__ = [
    "ConformalSet",
    "RoverModelFile",
    "default_conformal_path",
    "default_model_path",
    "load_conformal",
    "load_model",
]
