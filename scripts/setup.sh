#!/usr/bin/env bash
# Everything riskplan needs on a Debian machine, idempotent and quick on a
# second run:
#   1. Debian packages (Eigen, OMPL, FCL, Ipopt and what their link lines need),
#      installed only when missing;
#   2. a virtual environment at .venv with riskplan installed editable and its
#      Python dependencies (reinstalled only when pyproject.toml changes);
#   3. the C++ extension and the C++ test tree, rebuilt incrementally in the
#      persistent build/ directory.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)

APT_PACKAGES=(
  g++ pkg-config python3 python3-venv python3-dev
  libeigen3-dev libfcl-dev libompl-dev libode-dev coinor-libipopt-dev
  libboost-serialization-dev libboost-filesystem-dev libboost-system-dev
  liblapack-dev libblas-dev nlohmann-json3-dev libgtest-dev
)

source scripts/debian_packages.sh
ensure_debian_packages setup "${APT_PACKAGES[@]}"

PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv with $($PYTHON --version)"
  $PYTHON -m venv .venv
fi
PIP=(.venv/bin/python -m pip --disable-pip-version-check -q)

hash_of() { cat "$@" 2>/dev/null | sha256sum | cut -c1-16; }
quiet_pip() { "${PIP[@]}" "$@" 2> >(grep -v "is ignored: it is neither a file nor a directory" >&2); }
build_stamp=$(find CMakeLists.txt cpp -type f \( -name '*.cpp' -o -name '*.hpp' -o -name 'CMakeLists.txt' \) -print0 \
  | sort -z | xargs -0 cat | sha256sum | cut -c1-16)

# Requirements have one home, pyproject.toml. Dependencies are installed *with*
# build isolation, so one that comes as a source distribution (cyipopt builds
# against Debian's Ipopt) gets the build requirements it declares (Cython,
# wheel, ...) whatever pip's cache holds; only riskplan itself is installed with
# --no-build-isolation, to reuse the persistent build/ folder. CMake and Ninja
# are also the tools of the ctest tree below.
deps_stamp=$(hash_of pyproject.toml scripts/setup.sh scripts/requirements_from_pyproject.py)
if [ "$(cat .venv/.riskplan-deps 2>/dev/null)" != "$deps_stamp" ]; then
  echo "[setup] installing build tools and Python dependencies (first run: a few minutes)"
  quiet_pip install --upgrade pip
  .venv/bin/python -c 'import tomllib' 2>/dev/null || quiet_pip install tomli
  mapfile -t build_reqs < <(.venv/bin/python scripts/requirements_from_pyproject.py build)
  mapfile -t run_reqs < <(.venv/bin/python scripts/requirements_from_pyproject.py run test)
  quiet_pip install "${build_reqs[@]}" "cmake>=3.18" ninja
  quiet_pip install "${run_reqs[@]}"
  quiet_pip install --no-build-isolation --no-deps -e .
  echo "$deps_stamp" > .venv/.riskplan-deps
  echo "$build_stamp" > .venv/.riskplan-build
fi

if [ "$(cat .venv/.riskplan-build 2>/dev/null)" != "$build_stamp" ]; then
  echo "[setup] building the C++ extension (incremental, build/)"
  quiet_pip install --no-build-isolation --no-deps -e .
  echo "$build_stamp" > .venv/.riskplan-build
fi

export PATH="$ROOT/.venv/bin:$PATH"
if [ ! -f build/cpp/CMakeCache.txt ]; then
  cmake -S . -B build/cpp -G Ninja -DRISKPLAN_BUILD_TESTS=ON >/dev/null
fi
cmake --build build/cpp -- -j2 >/dev/null || cmake --build build/cpp -- -j1
echo "[setup] ready: $ROOT/.venv/bin/riskplan"
