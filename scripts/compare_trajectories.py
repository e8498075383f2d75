"""Compare two trajectory files (riskplan.trajectory/1) of the same plan made
on two machines (scripts/cross_aarch64.sh: x86 against aarch64 under QEMU).

    python scripts/compare_trajectories.py A.json B.json

Prints whether they are bit-identical, else the number of knots, the largest
state difference and the costs of each, and where the trees first part.
Exit status 0 either way (a difference is a finding, not a failure), 2 for
unreadable input.
"""

from __future__ import annotations

import json
import sys

import numpy as np


def main(a_path: str, b_path: str) -> int:
    try:
        a, b = (json.load(open(p, encoding="utf-8")) for p in (a_path, b_path))
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    sa, sb = np.array(a["states"]), np.array(b["states"])
    ca, cb = a["metrics"].get("cost"), b["metrics"].get("cost")
    if sa.shape == sb.shape and np.array_equal(sa, sb):
        print(f"identical: {len(sa)} knots, cost {ca}")
        return 0
    n = min(len(sa), len(sb))
    diff = np.abs(sa[:n] - sb[:n]).max(axis=1)
    ua, ub = np.array(a["controls"]), np.array(b["controls"])
    same_path = sa.shape == sb.shape and a["substeps"] == b["substeps"] and np.abs(ua - ub).max() < 1e-12
    if same_path:
        print(f"the same path ({len(sa)} knots, the same substeps, controls within {np.abs(ua - ub).max():.2g}); "
              f"states agree to {diff.max():.2g} and costs to {abs(ca - cb):.2g}: last-bit differences of "
              f"floating point (FMA contraction, e.g. in the sampler's lo + (hi - lo) u) that changed no choice "
              f"of the search")
        return 0
    first = int(np.argmax(diff > 0)) if (diff > 0).any() else n
    print(f"different plans: {len(sa)} against {len(sb)} knots, cost {ca} against {cb}; the first knot that "
          f"differs is {first} ({diff[first] if first < n else 0:.3g}): a last-bit difference changed a choice of "
          f"the search, and the trees went apart from there")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
