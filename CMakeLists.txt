cmake_minimum_required(VERSION 3.18)
project(riskplan VERSION 0.1.0 LANGUAGES CXX)

# Two ways in: scikit-build-core builds the Python extension (SKBUILD is set),
# and `cmake -S . -B build/cpp -DRISKPLAN_BUILD_TESTS=ON` builds the C++ core,
# its tests (ctest) and the on-board tools without Python.
option(RISKPLAN_BUILD_PYTHON "Build the pybind11 extension module (pyproject.toml turns it on)" OFF)
option(RISKPLAN_BUILD_TESTS "Build the C++ tests (ctest)" OFF)
# Host-tuned on-board builds: -march=native (x86-64: the host's AVX2/AVX-512 and
# FMA; aarch64, e.g. a Jetson Orin: -mcpu=native, its NEON and FMA). Off by
# default: the default build is portable and, on x86-64, still runs the
# network kernel with AVX2 + FMA where the CPU has them (load-time dispatch,
# cpp/src/dynamics/residual_network.cpp).
option(RISKPLAN_NATIVE "Tune the C++ core for the build host's CPU (not portable)" OFF)
# The CPU RISKPLAN_NATIVE tunes for: "native" (the build host) or a named CPU,
# e.g. cortex-a78ae for a Jetson Orin when cross-compiling (cmake/aarch64-linux-gnu.cmake).
set(RISKPLAN_CPU "native" CACHE STRING "CPU for RISKPLAN_NATIVE: native or a -mcpu/-march name")
# The OMPL bridge (AO-RRT as an OMPL planner, the SST/RRT peers) and the Python
# module need OMPL; the on-board planner and the core do not (the aarch64
# cross build turns it off).
option(RISKPLAN_WITH_OMPL "Build the OMPL bridge (riskplan_ompl)" ON)
option(RISKPLAN_NO_DISPATCH "x86-64: no load-time dispatch of the network kernel (baseline SSE2 only)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fcl REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)
# OMPL 1.5 (Debian 12) has no imported target: use its variables. The package name is lowercase.
if(RISKPLAN_WITH_OMPL OR RISKPLAN_BUILD_PYTHON)
  find_package(ompl REQUIRED)
endif()

add_subdirectory(cpp)

if(RISKPLAN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()

if(RISKPLAN_BUILD_TESTS)
  add_executable(bench_edge benchmarks/cpp/bench_edge.cpp)
  target_link_libraries(bench_edge PRIVATE riskplan_core)
endif()
