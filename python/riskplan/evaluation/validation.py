"""Validating a plan: the Monte Carlo record every caller writes.

    record = validate_plan(scenario, plan.final.dense, runs=1000, seed=0)
    record["collision_rate"], record["ci95"]

``riskplan plan --validate`` writes it under ``validation`` in trajectory.json,
the experiments under each stage's ``montecarlo``, the perception benchmark
per plan. Keys: ``runs``, ``collisions``, ``collision_rate``, ``ci95`` (the
95% Wilson interval, [lo, hi]), ``rms_tracking_error_m`` and
``max_tracking_error_m`` (m), ``upper95`` (the exact one-sided 95% bound of the rate,
a bound with no collisions too), ``seed``, and ``world`` (True when the runs
were in one drawn world, ``displacement`` given, else False), and ``method``
("plain").

With ``rare`` (``riskplan plan --validate N --rare``) the runs are importance
sampled (riskplan.evaluation.montecarlo.importance_monte_carlo) and the
record holds ``method: "importance"``, ``runs``, ``estimate``,
``relative_std_error``, ``upper95`` (a one-sided 95% bound, with no hits too:
riskplan.evaluation.montecarlo.importance_upper95), ``hits`` (runs
that collided under the proposal), ``shifted`` (the obstacles the proposal
moves toward the plan), ``rms_tracking_error_m`` and ``seed``.
"""

from __future__ import annotations

from riskplan.evaluation.montecarlo import importance_monte_carlo, monte_carlo


def validate_plan(scenario, dense, runs: int, seed: int, model=None, displacement=None, progress: bool = False,
                  rare: bool = False, **options) -> dict:
    """Monte Carlo validation of a dense plan (T, 6) on the ground-truth simulator
    (:func:`riskplan.evaluation.monte_carlo`, which ``options`` reach: terrain, control, sub_steps); the record
    of the module docstring. ``rare``: importance sampled (not in a fixed world)."""
    if rare:
        if displacement is not None:
            raise ValueError("validate_plan: rare-event sampling draws the boundaries; it takes no fixed world")
        r = importance_monte_carlo(scenario, dense, runs=runs, seed=seed, model=model, progress=progress, **options)
        return {"method": "importance", "runs": r.runs, "estimate": r.estimate,
                "relative_std_error": r.relative_std_error if r.estimate > 0 else None, "upper95": r.upper95,
                "hits": r.hits, "shifted": list(r.shifted), "defensive": r.defensive,
                "rms_tracking_error_m": r.rms_tracking_error_m, "seed": r.seed}
    mc = monte_carlo(scenario, dense, runs=runs, seed=seed, model=model, progress=progress,
                     displacement=displacement, **options)
    return {"runs": mc.runs, "collisions": mc.collisions, "collision_rate": mc.collision_rate,
            "ci95": list(mc.ci95), "upper95": mc.upper95, "rms_tracking_error_m": mc.rms_tracking_error_m,
            "max_tracking_error_m": mc.max_tracking_error_m, "seed": mc.seed, "world": displacement is not None,
            "method": "plain"}
