"""Drive a planning service (``riskplan_plan --serve``, the command after ``--``) through every request kind
and a malformed one, and check each answer: the aarch64 check of scripts/cross_aarch64.sh (under QEMU), and a
quick look at any build. Exit status 0 when every answer is as the protocol says (service/plan_service.hpp)."""

from __future__ import annotations

import json
import subprocess
import sys


def main(argv) -> int:
    if "--" not in argv:
        print("usage: service_smoke.py -- COMMAND...", file=sys.stderr)
        return 2
    command = argv[argv.index("--") + 1:]
    proc = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)

    def ask(request: str) -> dict:
        proc.stdin.write(request + "\n")
        proc.stdin.flush()
        return json.loads(proc.stdout.readline())

    plan = ask('{"op": "plan", "iterations": 1500}')
    assert plan["ok"] and plan["stats"]["iterations"] == 1500, plan.get("status")
    # the risk budget's verdict (default 0.01): over it exactly when the plan's collision probability is
    over = plan["metrics"]["collision_probability"] > plan["risk_budget"]
    assert plan["status"] == ("over_risk_budget" if over else "solved"), plan["status"]
    assert plan["nav2_error_code"] == (208 if over else 0), plan["nav2_error_code"]
    dense = plan["dense"]
    row = dense[len(dense) // 4]
    advance = ask(json.dumps({"op": "advance", "state": row[1:], "time": row[0]}))
    assert advance["ok"] and advance["report"]["reconnected"], advance
    scenario = json.load(open(command[command.index("--scenario") + 1]))
    scenario["obstacles"].append({"circle": {"center": [row[1] + 1.0, row[2] + 0.6], "radius": 0.1}, "sigma": 0.05})
    update = ask(json.dumps({"op": "update", "scenario": scenario}))
    assert update["ok"] and update["report"]["kept"] >= 1, update
    again = ask('{"op": "plan", "iterations": 500, "risk_budget": 1.0}')
    # a request's own budget of 1 accepts any plan: solved, or no solution yet on the changed map
    assert again["ok"] and again["status"] in ("solved", "no_solution") and again["states"][0] == row[1:], \
        again.get("status")
    bad = ask('{"op": "fly"}')
    assert "error" in bad and "op" in bad["error"], bad
    stats = ask('{"op": "stats"}')
    assert stats["requests"] == 6 and stats["errors"] == 1, stats
    assert ask('{"op": "quit"}')["ok"]
    code = proc.wait(timeout=60)
    assert code == 0, code
    print(f"service: plan ({plan['metrics']['cost']:.3f}), advance (kept {advance['report']['kept']}), update "
          f"(dropped {update['report']['dropped']}), plan ({again['stats']['nodes']} nodes), stats, a malformed "
          f"request and quit answered; exit 0")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
