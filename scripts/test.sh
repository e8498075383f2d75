#!/usr/bin/env bash
# Set-up (scripts/setup.sh), then every test: the C++ tests through ctest on
# the default (portable) build and on the host-tuned build (RISKPLAN_NATIVE,
# build/cpp-native, the on-board option), then the Python tests through
# pytest on the installed package.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
export PATH="$(pwd)/.venv/bin:$PATH"
echo "== ctest (portable build) =="
ctest --test-dir build/cpp --output-on-failure
echo "== ctest (host-tuned build, -DRISKPLAN_NATIVE=ON) =="
if [ ! -f build/cpp-native/CMakeCache.txt ]; then
  cmake -S . -B build/cpp-native -G Ninja -DRISKPLAN_BUILD_TESTS=ON -DRISKPLAN_NATIVE=ON >/dev/null
fi
cmake --build build/cpp-native -- -j2 >/dev/null || cmake --build build/cpp-native -- -j1
ctest --test-dir build/cpp-native --output-on-failure
echo "== pytest =="
# -rs lists every skip, and RISKPLAN_NO_SKIPS makes one fail the run: the test extra installs every optional
# dependency, so a skip means a check did not run (tests/python/conftest.py)
RISKPLAN_NO_SKIPS=1 python -m pytest tests/python -q -rs "$@"
