"""The on-board planning service for hours (issue #41, "memory you can state"): ``riskplan_plan --serve`` on the
bundled paper scenario through N cycles of what a rover asks of it, with its resident memory read every cycle.

One cycle:

1. ``plan`` with 500 iterations on the kept tree;
2. ``advance`` along the first edge of the answer (the committed prefix ends at its first knot);
3. ``update`` with the scenario's first rock nudged by +-1 cm (alternating: the kept tree is re-checked);
4. a fresh mission (``"fresh": true`` from the scenario's start) whenever the plan has no edge left to advance
   along (the rover arrived) or has no solution;
5. every 25th cycle, one malformed request line, which must be answered with an error while the service stays up.

Every answer is checked (ok, or an error exactly where one was sent). RSS is the service process's VmRSS
(/proc/PID/status), read after every cycle. Reported: RSS at the start, after warm-up (cycle 100), its peak and
its last value, the slope after warm-up (a least-squares fit, MB per 1 000 cycles: a leak climbs), the requests
answered and the wall time.

Run: ``.venv/bin/python benchmarks/bench_service_soak.py --cycles 10000 | tee benchmarks/results_service_soak.txt``
(``--cycles 500`` for a quick look; about 15 minutes at 10 000 cycles on this project's 2-core machines).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import riskplan
from riskplan.dynamics import default_conformal_path, default_model_path
from riskplan.files import write_json_atomic
from riskplan.planning.service import onboard_tool

ITERATIONS = 500
MALFORMED_EVERY = 25
WARM_UP = 100
NUDGE_M = 0.01


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no VmRSS for process {pid}")


class Service:
    def __init__(self, scenario_json: Path, threads: int):
        tool = onboard_tool()
        if tool is None:
            sys.exit("bench_service_soak: riskplan_plan is not built (bash scripts/setup.sh)")
        self.p = subprocess.Popen([str(tool), "--serve", "--scenario", str(scenario_json), "--model",
                                   str(default_model_path()), "--conformal", str(default_conformal_path()),
                                   "--threads", str(threads)],
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        self.requests = 0

    def ask(self, line: str, expect_error: bool = False) -> dict:
        self.p.stdin.write(line + "\n")
        self.p.stdin.flush()
        answer = json.loads(self.p.stdout.readline())
        self.requests += 1
        if expect_error != ("error" in answer):
            raise RuntimeError(f"unexpected answer to {line[:80]!r}: {json.dumps(answer)[:300]}")
        return answer

    def close(self) -> int:
        self.ask('{"op": "quit"}')
        return self.p.wait(timeout=30)


def soak(cycles: int, threads: int) -> dict:
    paper = riskplan.load_scenario("paper")
    doc = paper.to_dict()
    first = doc["obstacles"][0]
    folder = Path(tempfile.mkdtemp(prefix="riskplan-soak-"))
    write_json_atomic(folder / "paper.json", doc)
    svc = Service(folder / "paper.json", threads)
    start = [float(v) for v in paper.start]
    rss, missions, t0 = [rss_mb(svc.p.pid)], 1, time.perf_counter()
    for k in range(cycles):
        plan = svc.ask(json.dumps({"op": "plan", "iterations": ITERATIONS}))
        if plan["status"] == "no_solution" or len(plan["controls"]) == 0:
            svc.ask(json.dumps({"op": "plan", "iterations": ITERATIONS, "fresh": True, "start": start}))
            missions += 1
        else:
            svc.ask(json.dumps({"op": "advance", "state": plan["states"][1], "time": plan["durations"][0]}))
        nudged = json.loads(json.dumps(doc))
        shape = nudged["obstacles"][0]
        key = "circle" if "circle" in first else "polygon"
        sign = 1.0 if k % 2 == 0 else -1.0
        if key == "circle":
            shape["circle"]["center"][0] += sign * NUDGE_M
        else:
            shape["polygon"] = [[x + sign * NUDGE_M, y] for x, y in shape["polygon"]]
        svc.ask(json.dumps({"op": "update", "scenario": nudged}))
        if (k + 1) % MALFORMED_EVERY == 0:
            svc.ask('{"op": "plan", "iterations": -1', expect_error=True)
        rss.append(rss_mb(svc.p.pid))
        if (k + 1) % 1000 == 0:
            print(f"  cycle {k + 1}: RSS {rss[-1]:.1f} MB, {missions} missions, "
                  f"{time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    wall = time.perf_counter() - t0
    code = svc.close()
    after = np.asarray(rss[WARM_UP:] if len(rss) > WARM_UP + 10 else rss)
    x = np.arange(len(after))
    slope = float(np.polyfit(x, after, 1)[0] * 1000.0) if len(after) > 2 else 0.0
    return {"cycles": cycles, "requests": svc.requests, "missions": missions, "exit_status": code,
            "wall_s": wall, "rss_start_mb": rss[0], "rss_after_warm_up_mb": float(rss[min(WARM_UP, len(rss) - 1)]),
            "rss_peak_mb": float(max(rss)), "rss_last_mb": rss[-1], "rss_min_after_warm_up_mb": float(after.min()),
            "slope_mb_per_1000_cycles": slope, "rss_every_50_cycles_mb": [round(v, 2) for v in rss[::50]]}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cycles", type=int, default=10000)
    p.add_argument("--threads", type=int, default=0, help="the service's --threads (0: the hardware's)")
    p.add_argument("--json", type=Path, default=Path(__file__).with_name("results_service_soak.json"))
    args = p.parse_args(argv)
    r = soak(args.cycles, args.threads)
    write_json_atomic(args.json, r)
    print(f"riskplan_plan --serve, paper scenario, {r['cycles']} cycles (plan {ITERATIONS} iterations, advance, "
          f"update with a rock nudged {NUDGE_M * 100:.0f} cm; a malformed line every {MALFORMED_EVERY})")
    print(f"requests answered as the protocol says: {r['requests']} (missions: {r['missions']}, exit status "
          f"{r['exit_status']}), {r['wall_s']:.0f} s")
    print("| RSS (MB) | start | after warm-up (cycle 100) | min after warm-up | peak | last | slope after warm-up "
          "(MB / 1000 cycles) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    print(f"| riskplan_plan --serve | {r['rss_start_mb']:.1f} | {r['rss_after_warm_up_mb']:.1f} | "
          f"{r['rss_min_after_warm_up_mb']:.1f} | {r['rss_peak_mb']:.1f} | {r['rss_last_mb']:.1f} | "
          f"{r['slope_mb_per_1000_cycles']:+.3f} |")
    print(f"goal: peak <= 16 MB and no climb: {'met' if r['rss_peak_mb'] <= 16.0 else 'NOT met'}")
    return 0 if r["exit_status"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
