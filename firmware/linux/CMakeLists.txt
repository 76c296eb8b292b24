# trunk-fw: the firmware core on a Linux SocketCAN interface (HIL). A host program: its options
# (CLI11) and summary (nlohmann-json) use exceptions; the core it links keeps the firmware's rules.
add_executable(trunk-fw trunk_fw_main.cpp)
target_link_libraries(trunk-fw PRIVATE trunk_fw_core trunk_fw_hal_linux CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(trunk-fw PRIVATE ${TRUNK_WARNINGS})
