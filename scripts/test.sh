#!/usr/bin/env bash
# Set-up (scripts/setup.sh), then every test: the C++ tests through ctest,
# then the Python tests through pytest on the installed package.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
echo "== ctest =="
.venv/bin/ctest --test-dir build/cpp --output-on-failure
echo "== pytest =="
.venv/bin/python -m pytest tests/python -q "$@"
