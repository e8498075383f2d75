find_package(GTest REQUIRED)
include(GoogleTest)

function(riskplan_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE riskplan_core GTest::gtest_main ${ARGN})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

riskplan_test(test_shapes)
riskplan_test(test_risk_fields)
riskplan_test(test_footprint_checker fcl)
riskplan_test(test_dynamics)
target_compile_definitions(test_dynamics PRIVATE RISKPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
