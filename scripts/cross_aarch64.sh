#!/usr/bin/env bash
# The on-board planner proven on aarch64 without an aarch64 machine:
#   1. Debian's cross toolchain and QEMU user mode (installed when missing);
#   2. an arm64 sysroot of Debian packages (FCL, libccd, octomap, GoogleTest,
#      Eigen, nlohmann-json), downloaded with a private apt state under build/
#      and unpacked with dpkg -x: the host's packages and apt configuration
#      are left alone (installing libompl-dev:arm64 through multiarch would
#      remove the amd64 one); built once, then reused;
#   3. the C++ core, riskplan_plan and the C++ tests cross-compiled into
#      build/aarch64 (cmake/aarch64-linux-gnu.cmake; no OMPL: the on-board
#      planner does not link it), and the host-tuned variant for a Jetson Orin
#      (-mcpu=cortex-a78ae) into build/aarch64-orin;
#   4. ctest under qemu-aarch64: every test on the portable tree, all but the
#      search-scale ones on the Orin tree (it plans the paper scenario in 5);
#   5. the bundled paper scenario planned by both aarch64 riskplan_plan builds and
#      by the x86 one with the same seed and iteration budget, and compared;
#   6. the aarch64 planning service (riskplan_plan --serve) driven through a
#      plan, advance, update, stats and quit, and a malformed request.
# Idempotent; a second run rebuilds only what changed.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
bash scripts/setup.sh  # cmake and ninja, and the x86 build the aarch64 plan is compared with
SYSROOT="$ROOT/build/aarch64-sysroot"
ARM_PACKAGES=(libfcl-dev libfcl0.7 libccd-dev libccd2 liboctomap-dev liboctomap1.9 libgtest-dev googletest
              libeigen3-dev nlohmann-json3-dev)

source scripts/debian_packages.sh
ensure_debian_packages cross g++-aarch64-linux-gnu qemu-user-static

stamp=$(printf '%s\n' "${ARM_PACKAGES[@]}" | sha256sum | cut -c1-16)
if [ "$(cat "$SYSROOT/.stamp" 2>/dev/null)" != "$stamp" ]; then
  echo "[cross] building the arm64 sysroot in $SYSROOT"
  rm -rf "$SYSROOT"
  APT="$SYSROOT/apt"
  mkdir -p "$APT/lists/partial" "$APT/cache/archives/partial" "$SYSROOT/debs" "$SYSROOT/root"
  touch "$APT/status"
  apt_opts=(-o APT::Architecture=arm64 -o APT::Architectures=arm64 -o "Dir::State::Lists=$APT/lists"
            -o "Dir::State::status=$APT/status" -o "Dir::Cache=$APT/cache" -o Debug::NoLocking=1)
  apt-get "${apt_opts[@]}" update -qq
  (cd "$SYSROOT/debs" && apt-get "${apt_opts[@]}" download -qq "${ARM_PACKAGES[@]}" 2>&1 | grep -v "unsandboxed" || true)
  for deb in "$SYSROOT"/debs/*.deb; do dpkg-deb -x "$deb" "$SYSROOT/root"; done
  # libccd's CMake export names the target's libm by its absolute path on an arm64 machine; the cross
  # toolchain has its own libm: link it by name
  sed -i 's|"/usr/lib/aarch64-linux-gnu/libm.so"|"m"|' "$SYSROOT/root/usr/lib/aarch64-linux-gnu/ccd/ccd-targets-none.cmake"
  echo "$stamp" > "$SYSROOT/.stamp"
fi

export PATH="$ROOT/.venv/bin:$PATH"
configure() {  # build dir, extra cmake args
  local dir=$1; shift
  if [ ! -f "$dir/CMakeCache.txt" ]; then
    cmake -S . -B "$dir" -G Ninja -DCMAKE_TOOLCHAIN_FILE="$ROOT/cmake/aarch64-linux-gnu.cmake" \
      -DRISKPLAN_ARM64_SYSROOT="$SYSROOT/root" -DRISKPLAN_BUILD_TESTS=ON -DRISKPLAN_WITH_OMPL=OFF "$@" >/dev/null
  fi
  echo "[cross] building $dir"
  cmake --build "$dir" -- -j2 >/dev/null || cmake --build "$dir" -- -j1
}
configure build/aarch64
configure build/aarch64-orin -DRISKPLAN_NATIVE=ON -DRISKPLAN_CPU=cortex-a78ae
file build/aarch64/cpp/riskplan_plan | sed 's/^/[cross] /'

# QEMU emulates aarch64's floating point in software: a test runs 60-160x slower than natively, and the search
# tests are most of the emulated time (docs/setup.md). The portable tree, the build a rover gets by default, runs
# every test. The Orin tree differs only in -mcpu: it runs every test but the search-scale ones (which the portable
# aarch64 tree, the x86 trees and the sanitizers all run), and plans the paper scenario below, compared like the
# portable one.
SEARCH_TESTS='^(AoRrt|Replan|Chance|Guide|UnknownSpace|StateCostNearest|PlanService)\.'
echo "== ctest under qemu-aarch64 (build/aarch64, every test) =="
ctest --test-dir build/aarch64 --output-on-failure -j2   # two at a time: most tests are one emulated thread
echo "== ctest under qemu-aarch64 (build/aarch64-orin, all but the search tests: $SEARCH_TESTS) =="
ctest --test-dir build/aarch64-orin --output-on-failure -j2 -E "$SEARCH_TESTS"

echo "== the paper scenario on aarch64 and on x86, same seed, same iteration budget =="
QEMU=(qemu-aarch64-static -L /usr/aarch64-linux-gnu -E "LD_LIBRARY_PATH=$SYSROOT/root/usr/lib/aarch64-linux-gnu")
mkdir -p out/aarch64
.venv/bin/riskplan check paper --write-json out/aarch64/paper.json >/dev/null
plan_args=(--scenario out/aarch64/paper.json --model python/riskplan/models/default_model.json
           --conformal python/riskplan/models/default_conformal.json --risk-weight 50 --seed 1
           --max-iterations 3000 --time-limit 600)
options=out/aarch64/options.json
echo '{"alpha": 0.01}' > "$options"
"${QEMU[@]}" build/aarch64/cpp/riskplan_plan "${plan_args[@]}" --options "$options" --out out/aarch64/trajectory_aarch64.json
"${QEMU[@]}" build/aarch64-orin/cpp/riskplan_plan "${plan_args[@]}" --options "$options" \
  --out out/aarch64/trajectory_aarch64_orin.json
"${QEMU[@]}" build/aarch64/bench_edge python/riskplan/models/default_model.json | sed 's/^/[qemu, functional check only, not a speed] /'
build/cpp/cpp/riskplan_plan "${plan_args[@]}" --options "$options" --out out/aarch64/trajectory_x86.json
.venv/bin/python scripts/compare_trajectories.py out/aarch64/trajectory_x86.json out/aarch64/trajectory_aarch64.json
echo "== the Orin build's plan against the portable aarch64 one =="
.venv/bin/python scripts/compare_trajectories.py out/aarch64/trajectory_aarch64.json \
  out/aarch64/trajectory_aarch64_orin.json

echo "== the planning service on aarch64 (riskplan_plan --serve) =="
.venv/bin/python scripts/service_smoke.py -- "${QEMU[@]}" build/aarch64/cpp/riskplan_plan --serve \
  --scenario out/aarch64/paper.json --model python/riskplan/models/default_model.json \
  --conformal python/riskplan/models/default_conformal.json
