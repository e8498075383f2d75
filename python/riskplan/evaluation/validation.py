"""Validating a plan: the Monte Carlo record every caller writes.

    record = validate_plan(scenario, plan.final.dense, runs=1000, seed=0)
    record["collision_rate"], record["ci95"]

``riskplan plan --validate`` writes it under ``validation`` in trajectory.json,
the experiments under each stage's ``montecarlo``, the perception benchmark
per plan. Keys: ``runs``, ``collisions``, ``collision_rate``, ``ci95`` (the
95% Wilson interval, [lo, hi]), ``rms_tracking_error_m`` and
``max_tracking_error_m`` (m), ``seed``, and ``world`` (True when the runs
were in one drawn world, ``displacement`` given, else False).
"""

from __future__ import annotations

from riskplan.evaluation.montecarlo import monte_carlo


def validate_plan(scenario, dense, runs: int, seed: int, model=None, displacement=None, progress: bool = False,
                  **options) -> dict:
    """Monte Carlo validation of a dense plan (T, 6) on the ground-truth simulator
    (:func:`riskplan.evaluation.monte_carlo`, which ``options`` reach: terrain, control, sub_steps); the record
    of the module docstring."""
    mc = monte_carlo(scenario, dense, runs=runs, seed=seed, model=model, progress=progress,
                     displacement=displacement, **options)
    return {"runs": mc.runs, "collisions": mc.collisions, "collision_rate": mc.collision_rate,
            "ci95": list(mc.ci95), "rms_tracking_error_m": mc.rms_tracking_error_m,
            "max_tracking_error_m": mc.max_tracking_error_m, "seed": mc.seed, "world": displacement is not None}
