# Cross-compiling the C++ core, the on-board planner and the C++ tests for
# aarch64 Linux (a Jetson Orin, say) with Debian's cross toolchain
# (g++-aarch64-linux-gnu). The arm64 libraries come from a sysroot of
# downloaded Debian packages (scripts/cross_aarch64.sh builds it), passed as
# RISKPLAN_ARM64_SYSROOT; the compiler keeps its own libc
# (/usr/aarch64-linux-gnu). ctest runs the tests through qemu-aarch64.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES RISKPLAN_ARM64_SYSROOT)  # try_compile projects need it too
if(NOT RISKPLAN_ARM64_SYSROOT)
  message(FATAL_ERROR "set RISKPLAN_ARM64_SYSROOT to the arm64 package tree (scripts/cross_aarch64.sh makes it)")
endif()
set(CMAKE_FIND_ROOT_PATH "${RISKPLAN_ARM64_SYSROOT}" /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
# the arm64 shared libraries (FCL, libccd, octomap) link against each other
set(CMAKE_EXE_LINKER_FLAGS_INIT "-Wl,-rpath-link,${RISKPLAN_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu")
# run target binaries (gtest discovery, ctest) under QEMU user mode
set(CMAKE_CROSSCOMPILING_EMULATOR
    qemu-aarch64-static -L /usr/aarch64-linux-gnu -E LD_LIBRARY_PATH=${RISKPLAN_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu)
