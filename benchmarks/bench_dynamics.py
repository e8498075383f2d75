"""Dynamics: training time and validation error, and one RK4 step / a 10-step
rollout over the disturbance set M in C++ (Eigen) against JAX (jit + vmap,
CPU). Medians of repeated runs; the ratio is what to read."""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from timing import median_time  # noqa: E402

from riskplan import _core
from riskplan.dynamics import load_conformal, load_model
from riskplan.dynamics import model_jax as mj
from riskplan.dynamics.simulator import simulate_logs
from riskplan.dynamics.targets import residual_targets
from riskplan.dynamics.training import TrainOptions, train
from riskplan.jax_config import jax




def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--train-duration", type=float, default=300.0, help="seconds of simulated logs to train on")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    model, cset = load_model(), load_conformal()
    W = np.asarray(cset.grid)
    M = len(W)
    cpp = model.rover_model()
    jr = mj.JaxRover.from_model(model)
    x0 = np.array([1.0, 2.0, 0.3, 0.2, 0.1])
    u = np.array([0.4, 0.3])
    U10 = np.tile(u, (10, 1))

    step_j = jax.jit(jax.vmap(lambda w: mj.step(jr, x0, u, w)))
    roll_j = mj.ensemble_rollout(jr)
    step_j(W).block_until_ready()
    roll_j(x0, U10, W).block_until_ready()
    U1 = U10[:1]

    rows = []
    t_c = median_time(lambda: cpp.rollout_controls(x0, U1, W), args.repeats, 200)
    t_j = median_time(lambda: step_j(W).block_until_ready(), args.repeats, 200)
    rows.append((f"1 step x M={M}", t_c, t_j))
    t_c = median_time(lambda: cpp.rollout_controls(x0, U10, W), args.repeats, 200)
    t_j = median_time(lambda: roll_j(x0, U10, W).block_until_ready(), args.repeats, 200)
    rows.append((f"10 steps x M={M}", t_c, t_j))
    print(f"{'rollout':18s} {'C++ (us)':>10s} {'JAX (us)':>10s} {'JAX/C++':>8s}")
    for name, tc, tj in rows:
        print(f"{name:18s} {tc * 1e6:10.1f} {tj * 1e6:10.1f} {tj / tc:8.1f}")

    data = residual_targets(simulate_logs(args.train_duration, args.seed), model.rover)
    times, errs = [], []
    for r in range(3):
        t0 = time.perf_counter()
        res = train(data, _core.RoverParams(), TrainOptions(seed=args.seed + r, progress=False))
        times.append(time.perf_counter() - t0)
        errs.append(res.summary["validation_rmse_nominal_plus_residual"])
    nominal = res.summary["validation_rmse_nominal"]
    print(f"\ntraining on {len(data)} rows ({args.train_duration:g} s of logs), 3 seeds:")
    print(f"  wall time median {statistics.median(times):.1f} s (including JIT compile)")
    e = np.median(np.array(errs), axis=0)
    print(f"  validation RMSE v_x_dot: nominal {nominal[0]:.4f} -> residual {e[0]:.4f} m/s^2 ({nominal[0] / e[0]:.1f}x)")
    print(f"  validation RMSE omega_dot: nominal {nominal[1]:.4f} -> residual {e[1]:.4f} rad/s^2 ({nominal[1] / e[1]:.1f}x)")


if __name__ == "__main__":
    main()
