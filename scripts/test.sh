#!/usr/bin/env bash
# Set-up (scripts/setup.sh), then every test: the C++ tests through ctest on
# the default (portable) build and on the host-tuned build (RISKPLAN_NATIVE,
# build/cpp-native, the on-board option), then the Python tests through
# pytest on the installed package.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
t0=$SECONDS
bash scripts/setup.sh
echo "[test] set-up took $((SECONDS - t0)) s"
export PATH="$(pwd)/.venv/bin:$PATH"
echo "== ctest (portable build) =="
ctest --test-dir build/cpp --output-on-failure -j2
echo "== ctest (host-tuned build, -DRISKPLAN_NATIVE=ON) =="
t0=$SECONDS
if [ ! -f build/cpp-native/CMakeCache.txt ]; then
  cmake -S . -B build/cpp-native -G Ninja -DRISKPLAN_BUILD_TESTS=ON -DRISKPLAN_NATIVE=ON >/dev/null
fi
cmake --build build/cpp-native -- -j2 >/dev/null || cmake --build build/cpp-native -- -j1
ctest --test-dir build/cpp-native --output-on-failure -j2
echo "[test] host-tuned build and ctest took $((SECONDS - t0)) s"
echo "== pytest =="
# -rs lists every skip, and RISKPLAN_NO_SKIPS makes one fail the run: the test extra installs every optional
# dependency, so a skip means a check did not run (tests/python/conftest.py). Two workers (pytest-xdist), one
# test file each at a time: the files' module fixtures are built once, and the machine's two cores both work.
t0=$SECONDS
RISKPLAN_NO_SKIPS=1 python -m pytest tests/python -q -rs -n "${RISKPLAN_TEST_WORKERS:-2}" --dist loadfile "$@"
echo "[test] pytest took $((SECONDS - t0)) s"
