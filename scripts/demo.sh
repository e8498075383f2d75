#!/usr/bin/env bash
# Set-up (scripts/setup.sh), then the main job on the bundled default
# scenario: validate it, draw its risk map, and plan it end to end
# (risk-aware AO-RRT as in the experiment: w_risk 50, alpha 0.01, a
# 12000-iteration budget so the plan is the same on any machine; then SCP),
# writing out/paper_risk.png, out/paper/trajectory.json and out/paper/plan.png.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
mkdir -p out
.venv/bin/riskplan check paper
.venv/bin/riskplan show paper --out out/paper_risk.png
.venv/bin/riskplan plan paper --risk-weight 50 --alpha 0.01 --max-iterations 12000 --seed 1 --refiner scp \
    --out out/paper
