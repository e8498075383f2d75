"""The dynamics workflow as functions the CLI and tests share:
simulate logs -> train -> calibrate, and the reproducible default build."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from riskplan import _core
from riskplan.dynamics.conformal import DEFAULT_RESOLUTION, DEFAULT_SUSTAINED_WINDOW_S, ConformalSet, calibrate, min_calibration_size
from riskplan.dynamics.logs import LogError, read_log, write_log
from riskplan.dynamics.model_file import RoverModelFile
from riskplan.dynamics.simulator import SlipTerrain, simulate_logs
from riskplan.dynamics.targets import residual_targets, split_blocks
from riskplan.dynamics.training import TrainOptions, file_sha256, model_errors, train
from riskplan.files import dumps_json, write_files_atomic

# The one documented command that makes the bundled model:
#   riskplan model build-default --out-dir python/riskplan/models
DEFAULT_BUILD = {"duration_s": 600.0, "seed": 0, "calibration_seed": 1}


def simulate_to_csv(out, duration: float, seed: int, progress: bool = True) -> Path:
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=int(duration * SlipTerrain().sample_rate), desc="simulating", unit="sample", leave=False,
                   mininterval=1.0, disable=None)
    log = simulate_logs(duration, seed, progress=bar.update if bar else None)
    if bar:
        bar.close()
    return write_log(out, log)


def train_from_csv(log_path, options: TrainOptions = TrainOptions(), rover=None):
    log = read_log(log_path, min_rows=50)
    rover = rover if rover is not None else _core.RoverParams()
    data = residual_targets(log, rover)
    return train(data, rover, options, log_sha256=file_sha256(log_path))


def calibrate_from_csv(log_path, model: RoverModelFile, confidence: float = 0.95,
                       resolution=DEFAULT_RESOLUTION, seed: int = 1,
                       window_s: float = DEFAULT_SUSTAINED_WINDOW_S) -> ConformalSet:
    """Split conformal on data disjoint from training.

    If ``log_path`` is the very log the model was trained on (same SHA-256),
    only its hold-out blocks are used; otherwise the whole log is. The
    chosen rows are split by time blocks into calibration (60%) and test (40%).
    The sustained set (riskplan.dynamics.conformal) uses windows of ``window_s`` s of the calibration rows.
    """
    log = read_log(log_path, min_rows=2)
    data = residual_targets(log, model.rover)
    split = model.metadata.get("split", {})
    block_s = float(split.get("block_s", 2.0))
    if split.get("log_sha256") and split["log_sha256"] == file_sha256(log_path):
        groups = split_blocks(data.t, block_s, split["fractions"], split["seed"])
        rows = groups[-1]
    else:
        rows = np.arange(len(data))
    sub = data.take(rows)
    i_cal, i_test = split_blocks(sub.t, block_s, (0.6, 0.4), seed)
    need = min_calibration_size(confidence)
    if len(i_cal) < need:
        raise LogError(f"{log_path}: too few rows for confidence {confidence:g}: the calibration split has "
                       f"{len(i_cal)} samples, at least {need} are needed")
    errors = model_errors(model, sub)
    center = model.metadata.get("error_center", (0.0, 0.0))
    return calibrate(errors[i_cal], errors[i_test], confidence, center, resolution, t_cal=sub.t[i_cal],
                     window_s=window_s)


def build_default(out_dir, duration_s: float = DEFAULT_BUILD["duration_s"], seed: int = DEFAULT_BUILD["seed"],
                  options: TrainOptions | None = None, progress: bool = True, keep_log: bool = False) -> dict:
    """Simulate, train and calibrate from fixed seeds; writes default_model.json and default_conformal.json."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    log_path = out_dir / "default_logs.csv"
    simulate_to_csv(log_path, duration_s, seed, progress)
    options = options or TrainOptions(seed=seed, progress=progress)
    result = train_from_csv(log_path, options)
    model = result.model
    model = replace(model, metadata={**model.metadata, "build": {"command": "riskplan model build-default",
                                                                 "duration_s": duration_s, "seed": seed}})
    cset = calibrate_from_csv(log_path, model, seed=DEFAULT_BUILD["calibration_seed"])
    # the pair belongs together: both files are replaced, or (on an error) neither
    model_path, conformal_path = write_files_atomic({
        out_dir / "default_model.json": dumps_json(model.to_document()) + "\n",
        out_dir / "default_conformal.json": dumps_json(cset.to_document()) + "\n"})
    if not keep_log:
        log_path.unlink()
    return {"model": model_path, "conformal": conformal_path, "summary": result.summary,
            "conformal_set": cset}


def summary_lines(summary: dict) -> list[str]:
    n, r = summary["validation_rmse_nominal"], summary["validation_rmse_nominal_plus_residual"]
    return [
        f"rows: {summary['train_rows']} train, {summary['validation_rows']} validation, "
        f"{summary['holdout_rows']} held out for calibration",
        f"steps: {summary['steps']} (best at {summary['best_step']}), {summary['train_time_s']:.1f} s",
        "validation RMSE             v_x_dot (m/s^2)  omega_dot (rad/s^2)",
        f"  nominal                   {n[0]:15.4f}  {n[1]:19.4f}",
        f"  nominal + residual        {r[0]:15.4f}  {r[1]:19.4f}",
        f"Lipschitz bound of Phi: {summary['lipschitz_bound']:.3f} (per unit of ||v||, certified by spectral normalisation)",
    ]


def conformal_lines(c: ConformalSet) -> list[str]:
    lines = [
        f"confidence {c.confidence:g}, {c.n_calibration} calibration samples",
        f"linear  [l_min, l_max] = [{c.linear[0]:+.4f}, {c.linear[1]:+.4f}] m/s^2",
        f"angular [e_min, e_max] = [{c.angular[0]:+.4f}, {c.angular[1]:+.4f}] rad/s^2",
        f"grid M: {len(c.grid)} points ({c.resolution[0]} x {c.resolution[1]})",
    ]
    if c.coverage:
        cv = c.coverage
        lines.append(f"test coverage ({cv['n_test']} samples): linear {cv['linear']:.3f}, angular {cv['angular']:.3f}, "
                     f"joint {cv['joint']:.3f}")
    if c.sustained:
        sv = c.sustained
        lines.append(f"sustained ({sv['window_s']:g} s means, {sv['n_windows']} windows): "
                     f"linear [{sv['linear'][0]:+.4f}, {sv['linear'][1]:+.4f}] m/s^2, "
                     f"angular [{sv['angular'][0]:+.4f}, {sv['angular'][1]:+.4f}] rad/s^2")
    else:
        lines.append("sustained set: none (collision_probability then takes its tracking spread from M)")
    return lines


