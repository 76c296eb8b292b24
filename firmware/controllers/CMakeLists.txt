# Pure control math of the firmware: no HAL, no CAN, no heap, no exceptions, no RTTI.
# Users include "controllers/<name>.hpp" (the include root is firmware/).

set(TRUNK_FW_CONTROLLERS_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/calibration_table.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/hip_pd_controller.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/hip_move_trajectory.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/hip_trajectory.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/stiffness_schedule.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tension_loop.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/trig.cpp
  CACHE INTERNAL "Sources of trunk_fw_controllers (absolute), for the ARM cross build")
set(TRUNK_FW_CONTROLLERS_INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/..
  CACHE INTERNAL "Include root of trunk_fw_controllers (firmware/)")

add_library(trunk_fw_controllers STATIC ${TRUNK_FW_CONTROLLERS_SOURCES})
target_include_directories(trunk_fw_controllers PUBLIC ${TRUNK_FW_CONTROLLERS_INCLUDE_DIR})
target_compile_features(trunk_fw_controllers PUBLIC cxx_std_17)
target_compile_options(trunk_fw_controllers PRIVATE ${TRUNK_WARNINGS} ${TRUNK_FIRMWARE_FLAGS})

add_executable(trunk_fw_controllers_test
  calibration_table_test.cpp
  duration_us_test.cpp
  hip_pd_controller_test.cpp
  hip_move_trajectory_test.cpp
  hip_trajectory_test.cpp
  stiffness_schedule_test.cpp
  tension_loop_test.cpp
  trig_test.cpp)
target_link_libraries(trunk_fw_controllers_test PRIVATE trunk_fw_controllers GTest::gtest_main)
target_compile_options(trunk_fw_controllers_test PRIVATE ${TRUNK_WARNINGS})
gtest_discover_tests(trunk_fw_controllers_test PROPERTIES LABELS unit)
