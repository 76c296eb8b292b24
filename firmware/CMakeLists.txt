# The firmware, written as for a Cortex-M4F: controllers (pure control math), hal (CAN port and
# clock interfaces with Linux and in-memory implementations), app (the node: state machine,
# watchdog, CAN wiring). trunk_fw_core is what cross-compiles (arm/).

# Firmware code is built without exceptions and RTTI on the host as on the MCU, and without contracting
# a*b+c into fused multiply-adds (the M4F has them, x86-64 may): the same float operations on both, so
# that PIL on the emulated M4F reproduces SIL bit for bit (the ARM toolchain file sets the same).
set(TRUNK_FIRMWARE_FP_FLAGS -ffp-contract=off)
set(TRUNK_FIRMWARE_FLAGS -fno-exceptions -fno-rtti ${TRUNK_FIRMWARE_FP_FLAGS})
# The generated codec scales every signal with a*b+c: the same rule.
target_compile_options(trunk_can_codec PRIVATE ${TRUNK_FIRMWARE_FP_FLAGS})

add_subdirectory(controllers)
add_subdirectory(crypto)  # AES-128-CMAC of the authenticated host commands (mbedTLS's AES)
add_subdirectory(hal)
add_subdirectory(app)
add_subdirectory(linux)  # trunk-fw, the HIL firmware program
add_subdirectory(fuzz)   # the node's fuzz target and its regression corpus

# ---- Cross build for the Cortex-M4F (firmware/arm, toolchain cmake/arm-none-eabi.cmake) ----
# The same core sources as trunk_fw_core, compiled by arm-none-eabi-gcc into a static library and a
# linked image; `./trunk firmware-size` reports their flash and RAM, and the tests labelled `arm`
# fail if the core references the heap or exception machinery.
if(TRUNK_BUILD_ARM)
  find_program(TRUNK_ARM_CXX arm-none-eabi-g++)
  find_program(TRUNK_ARM_SIZE_TOOL arm-none-eabi-size)
  find_program(TRUNK_ARM_NM_TOOL arm-none-eabi-nm)
  if(NOT TRUNK_ARM_CXX OR NOT TRUNK_ARM_SIZE_TOOL OR NOT TRUNK_ARM_NM_TOOL)
    message(FATAL_ERROR
      "TRUNK_BUILD_ARM is ON but the arm-none-eabi toolchain (g++, size, nm) was not found. "
      "Install the Debian packages gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib "
      "(./trunk setup does), or configure with -DTRUNK_BUILD_ARM=OFF.")
  endif()

  # The core's sources, from the variables each part exports, checked against the host targets
  # so that the two builds cannot drift apart.
  set(arm_sources ${TRUNK_FW_CONTROLLERS_SOURCES} ${TRUNK_FW_APP_SOURCES} ${TRUNK_CAN_CODEC_SOURCES}
                  ${TRUNK_CAN_E2E_SOURCES} ${TRUNK_FW_HAL_SLCAN_SOURCES} ${TRUNK_FW_CRYPTO_SOURCES})
  foreach(tgt trunk_fw_controllers trunk_fw_core trunk_can_codec trunk_can_e2e trunk_fw_hal_slcan trunk_fw_crypto)
    get_target_property(tgt_sources ${tgt} SOURCES)
    get_target_property(tgt_dir ${tgt} SOURCE_DIR)
    foreach(src IN LISTS tgt_sources)
      if(src MATCHES "\\.(c|cc|cpp)$")
        cmake_path(ABSOLUTE_PATH src BASE_DIRECTORY "${tgt_dir}" NORMALIZE OUTPUT_VARIABLE abs_src)
        if(NOT abs_src IN_LIST arm_sources)
          message(FATAL_ERROR "firmware/arm: ${tgt} compiles ${abs_src}, which is missing from the exported "
                              "source variables (TRUNK_FW_*_SOURCES, TRUNK_CAN_*_SOURCES)")
        endif()
      endif()
    endforeach()
  endforeach()
  set(arm_includes ${CMAKE_CURRENT_SOURCE_DIR} ${TRUNK_CAN_GENERATED_DIR} ${TRUNK_CAN_E2E_INCLUDE_DIR}
                   ${TRUNK_FW_CRYPTO_INCLUDE_DIRS})
  list(JOIN arm_sources "|" arm_sources_arg)
  list(JOIN arm_includes "|" arm_includes_arg)

  include(ExternalProject)
  set(arm_dir ${CMAKE_CURRENT_BINARY_DIR}/arm)
  ExternalProject_Add(trunk_fw_arm
    SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/arm
    BINARY_DIR ${arm_dir}
    PREFIX ${CMAKE_CURRENT_BINARY_DIR}/arm-ep
    LIST_SEPARATOR |
    CMAKE_ARGS
      -DCMAKE_TOOLCHAIN_FILE=${PROJECT_SOURCE_DIR}/cmake/arm-none-eabi.cmake
      -DCMAKE_BUILD_TYPE=MinSizeRel
      -DTRUNK_ARM_SOURCES=${arm_sources_arg}
      -DTRUNK_ARM_INCLUDE_DIRS=${arm_includes_arg}
    BUILD_ALWAYS ON  # the inner build tracks the sources itself; a no-op build is quick
    INSTALL_COMMAND ""
    DEPENDS trunk_can_generate
    BUILD_BYPRODUCTS ${arm_dir}/libtrunk_fw_core_arm.a ${arm_dir}/trunk_fw_image.elf
                     ${arm_dir}/trunk_fw_target_test.elf)

  set(size_cmd ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_SOURCE_DIR}/host_tools
               ${TRUNK_PYTHON} -m trunk_tools.firmware_size --build ${CMAKE_BINARY_DIR})
  add_test(NAME firmware_arm.core_and_image_use_no_heap_and_no_exceptions COMMAND ${size_cmd} --check-symbols)
  add_test(NAME firmware_arm.symbol_check_catches_a_bad_object COMMAND ${size_cmd} --check-probe)
  add_test(NAME firmware_arm.size_report COMMAND ${size_cmd})
  set_tests_properties(firmware_arm.core_and_image_use_no_heap_and_no_exceptions
                       firmware_arm.symbol_check_catches_a_bad_object firmware_arm.size_report
                       PROPERTIES LABELS arm)

  # The core's target tests (arm/target_test.cpp) on the emulated Cortex-M4F (QEMU mps2-an386) and the
  # same file built for the host: both must pass, with the same digest of every float computed.
  add_executable(trunk_fw_target_test_host arm/target_test.cpp)
  target_link_libraries(trunk_fw_target_test_host PRIVATE trunk_fw_core trunk_fw_hal_slcan)
  target_compile_options(trunk_fw_target_test_host PRIVATE ${TRUNK_WARNINGS} ${TRUNK_FIRMWARE_FLAGS})
  find_program(TRUNK_QEMU_ARM qemu-system-arm)
  if(NOT TRUNK_QEMU_ARM)
    message(WARNING "qemu-system-arm not found: the target tests will fail (./trunk setup installs it)")
    set(TRUNK_QEMU_ARM qemu-system-arm)
  endif()
  set(pil_py ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_SOURCE_DIR}/host_tools ${TRUNK_PYTHON} -m)
  add_test(NAME firmware_arm.target_tests_on_emulated_m4f_match_the_host
           COMMAND ${pil_py} trunk_tools.pil.target_tests --qemu ${TRUNK_QEMU_ARM}
                   --image ${arm_dir}/trunk_fw_target_test.elf --host $<TARGET_FILE:trunk_fw_target_test_host>)
  set_tests_properties(firmware_arm.target_tests_on_emulated_m4f_match_the_host PROPERTIES LABELS "arm;target"
                       TIMEOUT 300)
endif()
