# trunk-fw: the firmware core on a Linux SocketCAN interface (HIL). A host program: its options
# (CLI11) and summary (nlohmann-json) use exceptions; the core it links keeps the firmware's rules.
# can_link: the interface's facts from ip and the refusal before the node goes on it.
add_library(trunk_fw_can_link STATIC can_link.cpp)
target_link_libraries(trunk_fw_can_link PUBLIC nlohmann_json::nlohmann_json)
target_compile_options(trunk_fw_can_link PRIVATE ${TRUNK_WARNINGS})

# key_file: the robot's key (owner-only file) and the boot nonce from the OS.
add_library(trunk_fw_key_file STATIC key_file.cpp)
target_link_libraries(trunk_fw_key_file PUBLIC trunk_fw_crypto)
target_compile_options(trunk_fw_key_file PRIVATE ${TRUNK_WARNINGS})

add_executable(trunk-fw trunk_fw_main.cpp)
target_link_libraries(trunk-fw PRIVATE trunk_fw_core trunk_fw_hal_linux trunk_fw_can_link trunk_fw_key_file CLI11::CLI11
                      nlohmann_json::nlohmann_json)
target_compile_options(trunk-fw PRIVATE ${TRUNK_WARNINGS})

# Against the `ip -details -json` outputs recorded for the host's check (host_tools/tests/data/ip_link).
add_executable(trunk_fw_can_link_test can_link_test.cpp)
target_link_libraries(trunk_fw_can_link_test PRIVATE trunk_fw_can_link GTest::gtest_main)
target_compile_options(trunk_fw_can_link_test PRIVATE ${TRUNK_WARNINGS})
target_compile_definitions(trunk_fw_can_link_test PRIVATE
  TRUNK_IP_LINK_RECORDINGS="${PROJECT_SOURCE_DIR}/host_tools/tests/data/ip_link")
gtest_discover_tests(trunk_fw_can_link_test PROPERTIES LABELS unit)

add_executable(trunk_fw_key_file_test key_file_test.cpp)
target_link_libraries(trunk_fw_key_file_test PRIVATE trunk_fw_key_file GTest::gtest_main)
target_compile_options(trunk_fw_key_file_test PRIVATE ${TRUNK_WARNINGS})
gtest_discover_tests(trunk_fw_key_file_test PROPERTIES LABELS unit)
