# HIL: trunk-twin, the twin as the robot's CAN nodes on SocketCAN, with LCM (sim/lcm).
if(NOT TRUNK_LCM_FOUND)
  return()
endif()

# The process's stop request on SIGTERM/SIGINT/SIGHUP, shared by the HIL programs.
add_library(trunk_stop_signal STATIC stop_signal.cpp)
target_include_directories(trunk_stop_signal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_options(trunk_stop_signal PRIVATE ${TRUNK_WARNINGS})

add_library(trunk_hil_twin STATIC
  bus_listen.cpp
  bus_observer.cpp
  firmware_status_names.cpp
  hil_report.cpp
  hil_run.cpp
  lcm_link.cpp
  lockstep_runner.cpp
  realtime_runner.cpp
  sim_control_server.cpp
  twin_options.cpp
  twin_session.cpp
)
target_include_directories(trunk_hil_twin PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(trunk_hil_twin PUBLIC trunk_sil trunk_fw_hal_linux trunk_lcm_types trunk_stop_signal
                      PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(trunk_hil_twin PRIVATE ${TRUNK_WARNINGS})

add_executable(trunk-twin trunk_twin_main.cpp)
target_link_libraries(trunk-twin PRIVATE trunk_hil_twin)
target_compile_options(trunk-twin PRIVATE ${TRUNK_WARNINGS})

# The HIL session's LCM recorder (lcm-logger's format, an unbounded queue: nothing lost to a slow writer).
add_executable(trunk-lcm-record lcm_record_main.cpp)
target_link_libraries(trunk-lcm-record PRIVATE trunk_lcm_types trunk_stop_signal CLI11::CLI11)
target_compile_options(trunk-lcm-record PRIVATE ${TRUNK_WARNINGS})

add_executable(trunk_hil_twin_test bus_listen_test.cpp bus_observer_test.cpp hil_report_test.cpp lcm_link_test.cpp twin_options_test.cpp)
target_link_libraries(trunk_hil_twin_test PRIVATE trunk_hil_twin nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_options(trunk_hil_twin_test PRIVATE ${TRUNK_WARNINGS})
gtest_discover_tests(trunk_hil_twin_test PROPERTIES LABELS sim)
