# The firmware node (the transition core: state machine, watchdog, controllers; its CAN adapter; the
# cycle runner) and trunk_fw_core: everything the MCU runs — app + controllers + generated codec +
# E2E — without the Linux HAL. This is what cross-compiles (firmware/arm/).

set(TRUNK_FW_APP_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/arming.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/command_authenticator.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/cycle_runner.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/fault_monitor.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/fault_reaction.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/firmware_config.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/firmware_node.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/transition_core.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/transition_state_machine.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/watchdog.cpp
  CACHE INTERNAL "Sources of the firmware app (absolute), for the ARM cross build")

add_library(trunk_fw_core STATIC ${TRUNK_FW_APP_SOURCES})
target_link_libraries(trunk_fw_core PUBLIC trunk_fw_hal_api trunk_fw_controllers trunk_fw_crypto trunk_can_codec trunk_can_e2e)
target_compile_options(trunk_fw_core PRIVATE ${TRUNK_WARNINGS} ${TRUNK_FIRMWARE_FLAGS})

add_executable(trunk_fw_app_test
  alive_counter_check_test.cpp
  arming_test.cpp
  command_authenticator_test.cpp
  cycle_runner_test.cpp
  fault_monitor_test.cpp
  fault_reaction_test.cpp
  firmware_node_auth_test.cpp
  firmware_node_fault_test.cpp
  transition_core_test.cpp
  watchdog_test.cpp
  transition_state_machine_test.cpp
  firmware_config_test.cpp
  firmware_node_test.cpp
  firmware_node_fuzz_test.cpp)
target_link_libraries(trunk_fw_app_test PRIVATE trunk_fw_core trunk_fw_hal GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_options(trunk_fw_app_test PRIVATE ${TRUNK_WARNINGS})
target_compile_definitions(trunk_fw_app_test PRIVATE
  TRUNK_AUTH_VECTORS="${PROJECT_SOURCE_DIR}/can_protocol/auth_vectors.json")
gtest_discover_tests(trunk_fw_app_test PROPERTIES LABELS unit)

if(TRUNK_BUILD_BENCH)  # the control step's cost on the host (./trunk bench)
  find_package(benchmark REQUIRED)
  add_executable(trunk_fw_step_bench transition_core_bench.cpp)
  target_link_libraries(trunk_fw_step_bench PRIVATE trunk_fw_core benchmark::benchmark)
  target_compile_options(trunk_fw_step_bench PRIVATE ${TRUNK_WARNINGS})
endif()
