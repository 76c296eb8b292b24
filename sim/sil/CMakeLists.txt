# SIL: the firmware core and the twin in one process over the in-memory CAN bus.
add_library(trunk_sil STATIC sil_runner.cpp sil_session.cpp host_command.cpp host_authenticator.cpp twin_cycle.cpp
            sil_result_json.cpp candump_log.cpp)
target_include_directories(trunk_sil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(trunk_sil PUBLIC trunk_sim trunk_robot_nodes trunk_fw_core trunk_fw_hal)
target_compile_options(trunk_sil PRIVATE ${TRUNK_WARNINGS})

if(TRUNK_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(trunk_sil_bench sil_bench.cpp)
  target_link_libraries(trunk_sil_bench PRIVATE trunk_sil benchmark::benchmark)
  target_compile_options(trunk_sil_bench PRIVATE ${TRUNK_WARNINGS})
endif()
