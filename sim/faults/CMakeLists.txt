# Fault injection: the one vocabulary (fault_spec), the bus fault layer in front of the firmware's port
# (bus_fault_injector; SIL and the HIL gateway) and the gateway program between two SocketCAN buses.
add_library(trunk_faults STATIC fault_spec.cpp bus_fault_injector.cpp)
target_include_directories(trunk_faults PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(trunk_faults PUBLIC trunk_fw_hal_api trunk_can_meta nlohmann_json::nlohmann_json)
target_compile_options(trunk_faults PRIVATE ${TRUNK_WARNINGS})
target_compile_features(trunk_faults PUBLIC cxx_std_17)

add_executable(trunk_faults_test fault_spec_test.cpp bus_fault_injector_test.cpp)
target_link_libraries(trunk_faults_test PRIVATE trunk_faults trunk_fw_hal GTest::gtest_main)
target_compile_options(trunk_faults_test PRIVATE ${TRUNK_WARNINGS})
# The grammar's edges, one list for the C++ and the Python parser (host_tools/tests/test_faults.py).
target_compile_definitions(trunk_faults_test PRIVATE TRUNK_FAULT_SPEC_EDGES="${CMAKE_CURRENT_SOURCE_DIR}/fault_spec_edges.json")
gtest_discover_tests(trunk_faults_test PROPERTIES LABELS sim)

# The HIL gateway: its logic (testable on in-memory ports) and the program around two SocketCAN buses.
add_library(trunk_fault_gateway STATIC fault_gateway.cpp)
target_link_libraries(trunk_fault_gateway PUBLIC trunk_faults trunk_fw_core trunk_can_codec)
target_compile_options(trunk_fault_gateway PRIVATE ${TRUNK_WARNINGS})
add_executable(trunk-fault-gateway fault_gateway_main.cpp)
target_link_libraries(trunk-fault-gateway PRIVATE trunk_fault_gateway trunk_fw_hal_linux CLI11::CLI11)
target_compile_options(trunk-fault-gateway PRIVATE ${TRUNK_WARNINGS})
add_executable(trunk_fault_gateway_test fault_gateway_test.cpp)
target_link_libraries(trunk_fault_gateway_test PRIVATE trunk_fault_gateway trunk_fw_hal GTest::gtest_main)
target_compile_options(trunk_fault_gateway_test PRIVATE ${TRUNK_WARNINGS})
gtest_discover_tests(trunk_fault_gateway_test PROPERTIES LABELS sim)
