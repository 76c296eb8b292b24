# trunk-fw: the firmware core on a Linux SocketCAN interface (HIL), built in the firmware's style
# (no exceptions, no RTTI). Not part of the MCU core.
add_executable(trunk-fw trunk_fw_main.cpp)
target_link_libraries(trunk-fw PRIVATE trunk_fw_core trunk_fw_hal_linux)
target_compile_options(trunk-fw PRIVATE ${TRUNK_WARNINGS} ${TRUNK_FIRMWARE_FLAGS})
