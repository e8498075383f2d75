#!/usr/bin/env bash
# The C++ core, its tests and the Python extension built with AddressSanitizer
# and UndefinedBehaviorSanitizer (build/cpp-asan), then ctest, then a pytest
# smoke subset that drives the C++ boundaries through a sanitized extension;
# and the core and its tests built with ThreadSanitizer (build/cpp-tsan), then
# ctest, whose planners run on several threads (tests/cpp/test_replan.cpp).
# Any memory error, undefined behaviour or data race aborts the run. Runs the
# project's set-up first (scripts/setup.sh: the compilers, Debian's libraries, .venv).
#
#   bash scripts/sanitizers.sh          # about 8 minutes on 2 cores (first build)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
PY="$(pwd)/.venv/bin/python"
BUILD=build/cpp-asan
FLAGS="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O1"
if [ ! -f "$BUILD/CMakeCache.txt" ]; then
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRISKPLAN_BUILD_TESTS=ON \
    -DRISKPLAN_BUILD_PYTHON=ON -DPython_EXECUTABLE="$PY" \
    -Dpybind11_DIR="$("$PY" -c 'import pybind11; print(pybind11.get_cmake_dir())')" \
    -DCMAKE_CXX_FLAGS="$FLAGS" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
fi
cmake --build "$BUILD" -- -j2 >/dev/null || cmake --build "$BUILD" -- -j1
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1"   # CPython and JAX keep their arenas: leaks are not ours
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
echo "== ctest (AddressSanitizer + UndefinedBehaviorSanitizer) =="
ctest --test-dir "$BUILD" --output-on-failure -j2
echo "== pytest smoke on the sanitized extension =="
# the package from the source tree, with the sanitized _core in place of the installed one
SMOKE="$BUILD/python"
rm -rf "$SMOKE" && mkdir -p "$SMOKE"
cp -r python/riskplan "$SMOKE/riskplan"
cp "$BUILD"/cpp/_core*.so "$SMOKE/riskplan/"
LIBASAN="$(g++ -print-file-name=libasan.so)"
LIBUBSAN="$(g++ -print-file-name=libubsan.so)"
# The editable install's import hook would hand out the installed package: drop it, import from $SMOKE, and
# check that the sanitized module is the one loaded before running the tests.
PYTHONPATH="$(pwd)/$SMOKE" LD_PRELOAD="$LIBASAN:$LIBUBSAN" RISKPLAN_JAX_CACHE=0 "$PY" - <<EOF
import sys
sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in type(f).__module__]
import riskplan._core
assert riskplan._core.__file__.startswith("$(pwd)/$SMOKE"), riskplan._core.__file__
print("sanitized extension:", riskplan._core.__file__, flush=True)
import pytest
sys.exit(pytest.main(["-q", "-p", "no:cacheprovider", "tests/python/test_fuzz_inputs.py",
                      "tests/python/test_risk_fields.py", "tests/python/test_dynamics_parity.py",
                      "tests/python/test_bad_inputs.py::test_the_c_core_names_the_problem_of_a_model_document",
                      "tests/python/test_planning_entry_points.py::test_edge_evaluator_rejects_a_reference_without_substeps",
                      "tests/python/test_planning_entry_points.py::test_score_path_agrees_with_aorrt_cost"]))
EOF

echo "== ctest (ThreadSanitizer) =="
TSAN=build/cpp-tsan
TSAN_FLAGS="-fsanitize=thread -fno-omit-frame-pointer -g -O1"
if [ ! -f "$TSAN/CMakeCache.txt" ]; then
  cmake -S . -B "$TSAN" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRISKPLAN_BUILD_TESTS=ON \
    -DCMAKE_CXX_FLAGS="$TSAN_FLAGS" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" >/dev/null
fi
cmake --build "$TSAN" -- -j2 >/dev/null || cmake --build "$TSAN" -- -j1
# halt_on_error: a race fails the test that found it; the tests plan on 2 and 4 threads
TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1" ctest --test-dir "$TSAN" --output-on-failure -j2
