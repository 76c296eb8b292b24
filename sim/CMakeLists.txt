# The Bullet twin of the robot (model.md): library trunk_sim, its tests, its benchmark.
find_package(PkgConfig REQUIRED)
# Debian's double-precision Bullet: -DBT_USE_DOUBLE_PRECISION and the *-float64 libraries.
pkg_check_modules(BULLET_F64 REQUIRED IMPORTED_TARGET bullet-float64)

add_library(trunk_sim STATIC
  calibration_table.cpp
  chain_mass_matrix.cpp
  contact_model.cpp
  implicit_contact_solver.cpp
  robot_multibody.cpp
  robot_parameters.cpp
  robot_spec.cpp
  run_monitor.cpp
  sha256.cpp
  trajectory_hash.cpp
  twin_build.cpp
  twin.cpp
  twin_observe.cpp
  twin_snapshot.cpp
  twin_config.cpp
  twin_cli_options.cpp
  run_result_json.cpp
)
# ../firmware: the include root of "controllers/article_constants.hpp" (header-only constants shared with
# the firmware; the twin does not link the firmware).
target_include_directories(trunk_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/../firmware)
target_link_libraries(trunk_sim PUBLIC PkgConfig::BULLET_F64)
# The twin programs' shared options (CLI11) and run JSON (nlohmann-json); SHA-256 for the trajectory hash.
target_link_libraries(trunk_sim PUBLIC CLI11::CLI11 nlohmann_json::nlohmann_json PRIVATE OpenSSL::Crypto)
target_compile_options(trunk_sim PRIVATE ${TRUNK_WARNINGS})
target_compile_features(trunk_sim PUBLIC cxx_std_17)
# The physics step's files without auto-vectorisation: its loops are a few values long and latency-bound,
# and GCC's paired loads of values stored one at a time just before stall on store forwarding (perf: the
# step's own code fell from ~30 % to ~20 % of its time). Vectorising or not never changes a result (no
# reassociation without -ffast-math): the trajectories are the same bits.
set_source_files_properties(chain_mass_matrix.cpp implicit_contact_solver.cpp contact_model.cpp twin.cpp
  twin_observe.cpp PROPERTIES COMPILE_OPTIONS -fno-tree-vectorize)

# Test-side reference controller (hip PD + schedules in double) for the physics tests and the benchmark.
# Not part of the library: in the SIL the commands come from the firmware.
add_library(trunk_sim_testing STATIC testing/reference_controller.cpp)
target_include_directories(trunk_sim_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/testing)
target_link_libraries(trunk_sim_testing PUBLIC trunk_sim)
target_compile_options(trunk_sim_testing PRIVATE ${TRUNK_WARNINGS})

find_package(Eigen3 REQUIRED NO_MODULE)
add_executable(trunk_sim_tests
  calibration_table_test.cpp
  chain_mass_matrix_test.cpp
  contact_model_test.cpp
  implicit_contact_solver_test.cpp
  rest_clock_test.cpp
  robot_parameters_test.cpp
  robot_spec_test.cpp
  run_monitor_test.cpp
  run_result_json_test.cpp
  sha256_test.cpp
  twin_config_test.cpp
  twin_test.cpp
  winch_lag_test.cpp
  physics_test.cpp
)
target_link_libraries(trunk_sim_tests PRIVATE trunk_sim trunk_sim_testing GTest::gtest_main Eigen3::Eigen)
target_compile_options(trunk_sim_tests PRIVATE ${TRUNK_WARNINGS})
gtest_discover_tests(trunk_sim_tests PROPERTIES LABELS sim DISCOVERY_TIMEOUT 60)

if(TRUNK_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(trunk_sim_bench bench/twin_bench.cpp)
  target_link_libraries(trunk_sim_bench PRIVATE trunk_sim trunk_sim_testing benchmark::benchmark)
  target_compile_options(trunk_sim_bench PRIVATE ${TRUNK_WARNINGS})
  # The integration-step study behind the dt defaults (README, performance and integration).
  add_executable(trunk_sim_dt_study bench/dt_study.cpp)
  target_link_libraries(trunk_sim_dt_study PRIVATE trunk_sim trunk_sim_testing)
  target_compile_options(trunk_sim_dt_study PRIVATE ${TRUNK_WARNINGS})
endif()
