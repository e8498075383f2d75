"""The SCP convergence curves of bench_scp.py as a figure: per case, the
relative gap of J to its final value and the max defect of each iteration's
candidate, coloured by case type; the default step (curvature 'bfgs') solid,
the paper's step (curvature 'none') dashed. Case names are
``type/w<w_risk>/s<seed>/<step>``.

    .venv/bin/python benchmarks/plot_scp_convergence.py \
        [benchmarks/results_scp_convergence.csv] [docs/figures/scp_convergence.png]
"""

from __future__ import annotations

import csv
import sys
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).parent


def main():
    src = Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "results_scp_convergence.csv"
    out = Path(sys.argv[2]) if len(sys.argv) > 2 else HERE.parent / "docs" / "figures" / "scp_convergence.png"
    cases = defaultdict(list)
    with open(src) as fh:
        for row in csv.DictReader(fh):
            cases[row["case"]].append(row)
    def kind_and_step(case: str) -> tuple[str, str]:
        parts = case.split("/")
        return "/".join(parts[:2]), (parts[3] if len(parts) > 3 else "paper")

    kinds = sorted({kind_and_step(c)[0] for c in cases})
    style = {"default": "-", "paper": "--"}
    colour = {k: plt.cm.tab10(i) for i, k in enumerate(kinds)}
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for case, rows in cases.items():
        it = np.array([int(r["iteration"]) for r in rows])
        J = np.array([float(r["J"]) for r in rows])
        defect = np.array([float(r["max_defect"]) for r in rows])
        kind, step = kind_and_step(case)
        ls = style.get(step, ":")
        a.semilogy(it, np.maximum(J / J[-1] - 1.0, 1e-6), color=colour[kind], ls=ls, lw=1, alpha=0.8)
        b.semilogy(it, np.maximum(defect, 1e-12), color=colour[kind], ls=ls, lw=1, alpha=0.8)
    for k in kinds:
        a.plot([], [], color=colour[k], label=k)
    a.plot([], [], color="0.3", ls="-", label="default step (bfgs)")
    a.plot([], [], color="0.3", ls="--", label="the paper's step")
    a.axhline(0.01, color="k", ls=":", lw=0.8)
    a.axhline(0.005, color="k", ls="--", lw=0.8)
    a.set(xlabel="iteration", ylabel="J / J_final - 1 (accepted iterate)", title="cost: 1% (dotted), 0.5% (dashed)")
    b.axhline(1e-6, color="k", ls="--", lw=0.8)
    b.set(xlabel="iteration", ylabel="max defect of the candidate (state units)",
          title="defect: the stopping rule's 1e-6 (dashed)")
    a.legend(fontsize=8)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
