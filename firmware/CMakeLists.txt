# The firmware, written as for a Cortex-M4F: controllers (pure control math), hal (CAN port and
# clock interfaces with Linux and in-memory implementations), app (the node: state machine,
# watchdog, CAN wiring). trunk_fw_core is what cross-compiles (arm/).

# Firmware code is built without exceptions and RTTI on the host as on the MCU.
set(TRUNK_FIRMWARE_FLAGS -fno-exceptions -fno-rtti)

add_subdirectory(controllers)
add_subdirectory(hal)
add_subdirectory(app)
