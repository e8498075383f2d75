#!/usr/bin/env bash
# Set-up (scripts/setup.sh), then the main job on the bundled default
# scenario: validate it and draw its risk map into out/.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
mkdir -p out
.venv/bin/riskplan check paper
.venv/bin/riskplan show paper --out out/paper_risk.png
