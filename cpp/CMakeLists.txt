# The Python-free core: a static, position-independent library linked by the
# pybind11 module, by the ctest executables and by the on-board tools.
add_library(riskplan_core STATIC
  src/base/option_domain.cpp
  src/base/json_file.cpp
  src/geometry/shapes.cpp
  src/risk/risk_fields.cpp
  src/collision/footprint_checker.cpp
  src/dynamics/rover_params.cpp
  src/dynamics/residual_network.cpp
  src/dynamics/rover_model.cpp
  src/risk/cvar.cpp
  src/planning/problem.cpp
  src/planning/unknown_space.cpp
  src/planning/edge_evaluator.cpp
  src/planning/state_cost_nearest.cpp
  src/planning/control_options.cpp
  src/planning/aorrt_options.cpp
  src/planning/thread_pool.cpp
  src/planning/chance.cpp
  src/planning/tree_records.cpp
  src/planning/risk_budget.cpp
  src/planning/aorrt.cpp
  src/planning/aorrt_replan.cpp
  src/planning/aorrt_views.cpp
  src/planning/path_score.cpp
  src/planning/trajectory_metrics.cpp
  src/planning/collision_probability.cpp
  src/planning/stage_metrics.cpp
  src/io/json_io.cpp
  src/service/plan_service.cpp
)
add_library(riskplan::core ALIAS riskplan_core)
target_include_directories(riskplan_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(Threads REQUIRED)
target_link_libraries(riskplan_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads PRIVATE fcl)
# -fno-trapping-math: floating-point exceptions are never enabled, so results
# are unchanged; it lets the compiler vectorise branch-free kernels such as
# the network's tanh (dynamics/tanh_kernel.hpp). -fno-math-errno: errno is
# never read after a math call, so results are unchanged; it lets the
# compiler fuse sin and cos of one angle into one sincos call.
target_compile_options(riskplan_core PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -fno-trapping-math -fno-math-errno>)

if(RISKPLAN_NATIVE)
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64|arm64|ARM64")
    target_compile_options(riskplan_core PUBLIC -mcpu=${RISKPLAN_CPU})
  else()
    target_compile_options(riskplan_core PUBLIC -march=${RISKPLAN_CPU})
  endif()
endif()
if(RISKPLAN_NO_DISPATCH)
  target_compile_definitions(riskplan_core PRIVATE RISKPLAN_NO_DISPATCH)
endif()

if(RISKPLAN_WITH_OMPL OR RISKPLAN_BUILD_PYTHON)
  # The OMPL bridge: AO-RRT as an ompl::base::Planner, and OMPL's SST and RRT on
  # the same problem (comparison peers). A separate library so the on-board
  # planner need not link OMPL.
  add_library(riskplan_ompl STATIC src/ompl_bridge/ompl_problem.cpp src/ompl_bridge/ompl_state.cpp
              src/ompl_bridge/aorrt_ompl_planner.cpp)
  add_library(riskplan::ompl ALIAS riskplan_ompl)
  target_include_directories(riskplan_ompl SYSTEM PUBLIC ${OMPL_INCLUDE_DIRS})
  target_link_libraries(riskplan_ompl PUBLIC riskplan_core ${OMPL_LIBRARIES})
  target_compile_options(riskplan_ompl PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
endif()

# The on-board planner: plans from JSON files, no Python.
add_executable(riskplan_plan tools/riskplan_plan.cpp)
target_link_libraries(riskplan_plan PRIVATE riskplan_core)
install(TARGETS riskplan_plan RUNTIME DESTINATION riskplan/bin)

if(RISKPLAN_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core
    bindings/module.cpp
    bindings/geometry_py.cpp
    bindings/risk_py.cpp
    bindings/collision_py.cpp
    bindings/dynamics_py.cpp
    bindings/control_py.cpp
    bindings/planning_py.cpp
    bindings/collision_probability_py.cpp
    bindings/ompl_py.cpp
    bindings/io_py.cpp
  )
  target_link_libraries(_core PRIVATE riskplan_core riskplan_ompl)
  install(TARGETS _core LIBRARY DESTINATION riskplan)
endif()
