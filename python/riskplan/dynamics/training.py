"""Training the residual network in plain JAX + optax (float64), with a
seeded block split, early stopping on validation loss and a progress bar.

Why plain JAX + optax rather than equinox or flax: the network is three
small dense layers whose weights must be written to a file the C++ side reads
(weights as lists, spectral normalisation applied before saving). A pytree of
arrays is all that needs; optax supplies Adam. See third_party_notes.md.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from riskplan.jax_config import jax
import jax.numpy as jnp
import optax

from riskplan import _core
from riskplan.dynamics import network as nn
from riskplan.dynamics.model_file import RoverModelFile
from riskplan.option_table import OptionTable, option
from riskplan.dynamics.targets import ResidualData, split_blocks


@dataclass(frozen=True)
class TrainOptions(OptionTable):
    """Training options (defaults documented; ``seed`` fixes init and split)."""

    hidden: tuple = option((16, 16), "[1, 4096]", "-", "hidden widths (16 x 16 fits as well as 32 x 32 and is ~4x "
                                                       "cheaper in C++)")
    layer_lipschitz: float = option(1.5, "(0, inf)", "-", "spectral cap c per layer (normalised input)")
    learning_rate: float = option(3e-3, "(0, inf)", "-", "Adam step")
    max_steps: int = option(3000, "[1, 100000000]", "-", "Adam steps")
    batch_size: int = option(2048, "[1, 100000000]", "-", "samples per step (drawn with replacement, seeded)")
    eval_every: int = option(25, "[1, 100000000]", "-", "steps between validation checks")
    patience: int = option(20, "[1, 100000000]", "-", "validation checks without improvement before stopping")
    block_s: float = option(2.0, "(0, inf)", "s", "time blocks for the split (keeps correlated samples together)")
    split: tuple = option((0.6, 0.15, 0.25), "(0, 1)", "-", "train, validation, hold-out (calibration + test) "
                                                           "fractions", length=3)
    seed: int = option(0, "[0, inf)", "-", "seed of the initialisation and the split")
    progress: bool = option(True, "", "-", "a progress bar on a terminal")

    def cross_checks(self):
        return [] if abs(sum(self.split) - 1.0) < 1e-9 else [f"split must sum to 1, got {self.split}"]


@dataclass(frozen=True)
class TrainResult:
    model: RoverModelFile
    summary: dict


def file_sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def predict_residual(weights, mean, std, output_scale, v, u):
    """Phi(v) u for batches v, u (N, 2) -> (N, 2)."""
    f = lambda vi, ui: nn.phi_from_weights(weights, mean, std, output_scale, vi) @ ui
    return jax.vmap(f)(v, u)


def model_errors(model: RoverModelFile, data: ResidualData) -> np.ndarray:
    """e = d_target - Phi(v)u, (N, 2)."""
    w = tuple((jnp.asarray(W), jnp.asarray(b)) for W, b in model.weights)
    pred = jax.jit(predict_residual)(w, model.mean, model.std, model.output_scale, data.v, data.u)
    return np.asarray(data.d - pred)


def _fit(loss_fn, params, train_rows: "ResidualData", validation_rows: "ResidualData", options: TrainOptions):
    """Adam on random mini-batches of the training rows, early-stopped on the validation loss:
    ((best validation loss, best params, best step), steps taken)."""
    opt = optax.adam(options.learning_rate)
    state = opt.init(params)
    tv, tu, td = jnp.asarray(train_rows.v), jnp.asarray(train_rows.u), jnp.asarray(train_rows.d)
    batch = min(options.batch_size, len(train_rows))
    va = validation_rows

    @jax.jit
    def update(params, state, key):
        idx = jax.random.randint(key, (batch,), 0, tv.shape[0])
        loss, g = jax.value_and_grad(loss_fn)(params, tv[idx], tu[idx], td[idx])
        upd, state = opt.update(g, state, params)
        return optax.apply_updates(params, upd), state, loss

    val_loss = jax.jit(lambda p: loss_fn(p, va.v, va.u, va.d))
    best = (float(val_loss(params)), params, 0)
    bad = 0
    bar = None
    if options.progress:
        from tqdm import tqdm
        bar = tqdm(total=options.max_steps, desc="training", unit="step", leave=False, mininterval=1.0, disable=None)
    step = 0
    key = jax.random.PRNGKey(options.seed + 1)
    for step in range(1, options.max_steps + 1):
        key, sub = jax.random.split(key)
        params, state, loss = update(params, state, sub)
        if bar is not None:
            bar.update(1)
        if step % options.eval_every == 0:
            vl = float(val_loss(params))
            if bar is not None:
                bar.set_postfix(train=f"{float(loss):.4f}", val=f"{vl:.4f}")
            if vl < best[0] - 1e-6:
                best, bad = (vl, params, step), 0
            else:
                bad += 1
                if bad >= options.patience:
                    break
    if bar is not None:
        bar.close()
    return best, step


def train(data: ResidualData, rover: "_core.RoverParams", options: TrainOptions = TrainOptions(),
          log_sha256: str = "") -> TrainResult:
    """Fit Phi on the training blocks; stop on the validation blocks; leave the hold-out untouched."""
    i_train, i_val, i_hold = split_blocks(data.t, options.block_s, options.split, options.seed)
    if min(len(i_train), len(i_val)) < 10:
        from riskplan.errors import RiskplanError
        raise RiskplanError(f"log too short to train: {len(data)} usable rows "
                            f"({len(i_train)} train, {len(i_val)} validation)")
    tr, va = data.take(i_train), data.take(i_val)
    mean, std = tr.v.mean(axis=0), tr.v.std(axis=0) + 1e-6
    spec = nn.NetworkSpec(hidden=tuple(options.hidden), layer_lipschitz=options.layer_lipschitz,
                          output_scale=float(np.max(np.abs(tr.d).std(axis=0) / (np.abs(tr.u).mean(axis=0) + 1e-3))))
    scale = tr.d.std(axis=0) + 1e-9

    def loss_fn(params, v, u, d):
        w = nn.normalised_weights(params, spec)
        pred = predict_residual(w, mean, std, spec.output_scale, v, u)
        return jnp.mean(((d - pred) / scale) ** 2)

    t0 = time.perf_counter()
    best, step = _fit(loss_fn, nn.init_params(jax.random.PRNGKey(options.seed), spec), tr, va, options)
    train_time = time.perf_counter() - t0

    weights = tuple((np.asarray(W), np.asarray(b)) for W, b in nn.normalised_weights(best[1], spec))
    bound = nn.lipschitz_bound(weights, std, spec.output_scale)
    provisional = RoverModelFile(rover=rover, weights=weights, mean=mean, std=std, output_scale=spec.output_scale,
                                 lipschitz_bound=bound * (1 + 1e-12), hidden=spec.hidden)
    e_val = model_errors(provisional, va)
    rmse_nominal = np.sqrt(np.mean(va.d ** 2, axis=0))
    rmse_residual = np.sqrt(np.mean(e_val ** 2, axis=0))
    summary = {
        "train_rows": int(len(tr)), "validation_rows": int(len(va)), "holdout_rows": int(len(i_hold)),
        "steps": int(step), "best_step": int(best[2]), "train_time_s": round(train_time, 3),
        "validation_rmse_nominal": rmse_nominal.tolist(),
        "validation_rmse_nominal_plus_residual": rmse_residual.tolist(),
        "lipschitz_bound": bound,
    }
    metadata = {
        "training": summary,
        "options": {k: (list(v) if isinstance(v, tuple) else v) for k, v in options.__dict__.items() if k != "progress"},
        "split": {"log_sha256": log_sha256, "block_s": options.block_s, "fractions": list(options.split),
                  "seed": options.seed},
        "error_center": np.median(e_val, axis=0).tolist(),
    }
    model = RoverModelFile(rover=rover, weights=weights, mean=mean, std=std, output_scale=spec.output_scale,
                           lipschitz_bound=bound * (1 + 1e-12), hidden=spec.hidden, metadata=metadata)
    return TrainResult(model, summary)
