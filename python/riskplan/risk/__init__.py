"""Risk fields of the uncertain obstacle space (C++ core, with a JAX twin in
:mod:`riskplan.risk.fields_jax` for differentiation)."""

from riskplan.risk.trajectory import cvar_kappa, trajectory_risk

__all__ = ["cvar_kappa", "trajectory_risk"]
