# The firmware's hardware abstraction: CAN port and clock interfaces (header-only, part of the MCU
# core), the in-memory bus (SIL and tests), and the Linux implementations (host runs only).

add_library(trunk_fw_hal_api INTERFACE)
target_include_directories(trunk_fw_hal_api INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/..)

# Host-side implementations: no exceptions, but with RTTI, because their classes have virtual
# functions defined here and host users (tests, the twin) built with RTTI and UBSan's vptr check
# need their type_info.
add_library(trunk_fw_hal STATIC in_memory_bus.cpp)
target_link_libraries(trunk_fw_hal PUBLIC trunk_fw_hal_api)
target_compile_options(trunk_fw_hal PRIVATE ${TRUNK_WARNINGS} -fno-exceptions)

# SLCAN (serial-line CAN) codec and the CanPort over a serial line: part of the MCU core (the target's
# UART port, firmware/arm) and used by the host's end of the line (sim/pil).
set(TRUNK_FW_HAL_SLCAN_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/slcan.cpp ${CMAKE_CURRENT_SOURCE_DIR}/slcan_port.cpp
  CACHE INTERNAL "Sources of trunk_fw_hal_slcan (absolute), for the ARM cross build")
add_library(trunk_fw_hal_slcan STATIC ${TRUNK_FW_HAL_SLCAN_SOURCES})
target_link_libraries(trunk_fw_hal_slcan PUBLIC trunk_fw_hal_api)
target_compile_options(trunk_fw_hal_slcan PRIVATE ${TRUNK_WARNINGS} -fno-exceptions ${TRUNK_FIRMWARE_FP_FLAGS})

add_library(trunk_fw_hal_linux STATIC socketcan_port.cpp linux_clock.cpp)
target_link_libraries(trunk_fw_hal_linux PUBLIC trunk_fw_hal_api)
target_compile_options(trunk_fw_hal_linux PRIVATE ${TRUNK_WARNINGS} -fno-exceptions)

add_executable(trunk_fw_hal_test
  in_memory_bus_test.cpp socketcan_port_test.cpp can_port_conformance_test.cpp clock_test.cpp slcan_port_test.cpp)
target_link_libraries(trunk_fw_hal_test PRIVATE trunk_fw_hal trunk_fw_hal_linux trunk_fw_hal_slcan GTest::gtest_main)
target_compile_options(trunk_fw_hal_test PRIVATE ${TRUNK_WARNINGS})
gtest_discover_tests(trunk_fw_hal_test PROPERTIES LABELS unit)
