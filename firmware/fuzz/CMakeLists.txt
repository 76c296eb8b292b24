# Fuzz target of the firmware node (cmake/trunk_fuzz.cmake): corpus/ holds its regression inputs.
trunk_add_fuzz_target(firmware_node SOURCE firmware_node_fuzzer.cpp
                      CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus LIBS trunk_fw_core)
