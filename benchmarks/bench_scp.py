"""SCP benchmark on the paper scenario (a risk-neutral AO-RRT start, M = 9):
riskplan's loop (JAX Jacobians + direct Clarabel assembly) against the same
loop with the subproblem built in CVXPY (rebuilt each iteration, and with
Parameters), and against Ipopt on the nonlinear problem. Per-iteration and
total time split into Jacobians, assembly (or modelling layer) and solve;
final cost, risk, max defect. After JAX compilation. Medians of repeats.

    .venv/bin/python benchmarks/bench_scp.py [--repeats 3] [--seed 1] [--no-ipopt]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).parent))

import riskplan  # noqa: E402
from riskplan.planning import plan_aorrt  # noqa: E402
from riskplan.refine import ScpOptions, refine_scp  # noqa: E402
from riskplan.refine.ipopt_ref import refine_ipopt  # noqa: E402


def row(name, runs):
    def med(f):
        return statistics.median(f(r) for r in runs)
    it = med(lambda r: max(1, len(r.log)))
    print(f"{name:22s} {med(lambda r: r.timings['total_s']):8.2f} {it:5.0f} "
          f"{med(lambda r: r.timings.get('jacobian_s', float('nan')) / max(1, len(r.log))) * 1e3:9.1f} "
          f"{med(lambda r: r.timings.get('assembly_s', float('nan')) / max(1, len(r.log))) * 1e3:9.1f} "
          f"{med(lambda r: (r.timings.get('solve_s', float('nan')) + r.timings.get('setup_s', 0.0)) / max(1, len(r.log))) * 1e3:9.1f} "
          f"{med(lambda r: r.cost):10.4f} {med(lambda r: r.metrics['riskmap_cvar_sum']):8.3f} "
          f"{med(lambda r: r.max_defect):9.1e}  {runs[0].status}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-ipopt", action="store_true")
    ap.add_argument("--ipopt-max-iter", type=int, default=500)
    args = ap.parse_args()
    import cvxpy_subproblem as cvx

    s = riskplan.load_scenario("paper")
    p = plan_aorrt(s, time_limit=2.0, risk_weight=0.0, seed=args.seed)
    opts = ScpOptions(progress=False)
    t0 = time.perf_counter()
    refine_scp(s, p.states, p.controls, p.substeps, options=ScpOptions(progress=False, max_iterations=1))
    print(f"paper scenario, K = {len(p.controls)} edges, M = 9; JAX compile + first iteration {time.perf_counter() - t0:.1f} s")
    print(f"{'loop':22s} {'total s':>8s} {'iters':>5s} {'jac ms/it':>9s} {'asm ms/it':>9s} {'solve ms/it':>9s} "
          f"{'final J':>10s} {'risk':>8s} {'defect':>9s}  status")
    ours = [refine_scp(s, p.states, p.controls, p.substeps, options=opts) for _ in range(args.repeats)]
    row("riskplan (Clarabel)", ours)
    row("CVXPY, Parameters", [refine_scp(s, p.states, p.controls, p.substeps, options=opts,
                                         subproblem=cvx.parametrised()) for _ in range(args.repeats)])
    row("CVXPY, rebuilt", [refine_scp(s, p.states, p.controls, p.substeps, options=opts, subproblem=cvx.rebuilt())
                           for _ in range(args.repeats)])
    if not args.no_ipopt:
        t0 = time.perf_counter()
        ip = refine_ipopt(s, p.states, p.controls, p.substeps, options=opts, max_iter=args.ipopt_max_iter)
        print(f"{'Ipopt (L-BFGS)':22s} {ip.timings['total_s']:8.2f} {'-':>5s} {'':9s} {'':9s} {'':9s} "
              f"{ip.cost:10.4f} {ip.metrics['riskmap_cvar_sum']:8.3f} {ip.max_defect:9.1e}  {ip.status}")
        gap = (statistics.median(r.cost for r in ours) - ip.cost) / abs(ip.cost)
        print(f"riskplan SCP final cost vs Ipopt: {100 * gap:+.2f}%")
    t = statistics.median(r.timings["total_s"] for r in ours)
    print(f"AO-RRT start: R_traj {p.metrics['joint_collision_risk']:.3f} -> SCP "
          f"{statistics.median(r.metrics['joint_collision_risk'] for r in ours):.3f}; SCP total {t:.2f} s")


if __name__ == "__main__":
    main()
