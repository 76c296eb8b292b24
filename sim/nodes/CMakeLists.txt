# The robot's CAN nodes played by the twin (hip drive, winch + tension sensor, posture sensors).
add_library(trunk_robot_nodes STATIC robot_nodes.cpp stand_operator.cpp)
target_include_directories(trunk_robot_nodes PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(trunk_robot_nodes PUBLIC trunk_fw_hal_api trunk_can_codec trunk_can_meta trunk_can_e2e trunk_faults)
target_compile_options(trunk_robot_nodes PRIVATE ${TRUNK_WARNINGS})

add_executable(trunk_robot_nodes_test robot_nodes_test.cpp)
target_link_libraries(trunk_robot_nodes_test PRIVATE trunk_robot_nodes trunk_fw_hal GTest::gtest_main)
target_compile_options(trunk_robot_nodes_test PRIVATE ${TRUNK_WARNINGS})
gtest_discover_tests(trunk_robot_nodes_test PROPERTIES LABELS sim)

# Fuzz target (cmake/trunk_fuzz.cmake); fuzz_corpus holds its regression inputs.
trunk_add_fuzz_target(robot_nodes SOURCE robot_nodes_fuzzer.cpp
                      CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_corpus LIBS trunk_robot_nodes)
