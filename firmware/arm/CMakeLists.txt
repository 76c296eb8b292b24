# The firmware core cross-compiled for a Cortex-M4F (toolchain: cmake/arm-none-eabi.cmake):
#   trunk_fw_core_arm  static library of exactly the host core's sources (controllers + app +
#                      generated codec + E2E), given by the main build:
#                        -DTRUNK_ARM_SOURCES=a.cpp|b.c|...  -DTRUNK_ARM_INCLUDE_DIRS=dir|dir|...
#   trunk_fw_image     the firmware image (vector table, start-up, main() running a FirmwareNode with
#                      its CAN port over the UART speaking SLCAN), for the board QEMU emulates as
#                      mps2-an386; flash and RAM after --gc-sections are reported, and PIL runs it
#   trunk_fw_target_test  the core's target tests (target_test.cpp), run under QEMU with semihosting
#   forbidden_probe    a deliberately bad object (heap, exceptions) proving the symbol check bites
# firmware_arm_manifest.json lists the artefacts for host_tools/trunk_tools/firmware_size.py.
cmake_minimum_required(VERSION 3.25)
project(trunk_fw_arm LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 11)

if(NOT CMAKE_CROSSCOMPILING OR NOT CMAKE_CXX_COMPILER MATCHES "arm-none-eabi")
  message(FATAL_ERROR "firmware/arm is built with -DCMAKE_TOOLCHAIN_FILE=<repo>/cmake/arm-none-eabi.cmake")
endif()
if(NOT TRUNK_ARM_SOURCES OR NOT TRUNK_ARM_INCLUDE_DIRS)
  message(FATAL_ERROR "firmware/arm needs -DTRUNK_ARM_SOURCES and -DTRUNK_ARM_INCLUDE_DIRS "
                      "(the main build passes them; see firmware/CMakeLists.txt)")
endif()
foreach(src IN LISTS TRUNK_ARM_SOURCES)
  if(NOT IS_ABSOLUTE "${src}")
    message(FATAL_ERROR "firmware/arm: source paths must be absolute: ${src}")
  endif()
  set_source_files_properties("${src}" PROPERTIES GENERATED TRUE)  # the codec may be generated later
endforeach()

# No fused multiply-adds, so the float results equal the host build's (firmware/CMakeLists.txt). Set here,
# not only in the toolchain's *_FLAGS_INIT, which a build directory configured before keeps in its cache.
add_compile_options(-ffp-contract=off)

set(warnings -Wall -Wextra)
add_library(trunk_fw_core_arm STATIC ${TRUNK_ARM_SOURCES})
target_include_directories(trunk_fw_core_arm PUBLIC ${TRUNK_ARM_INCLUDE_DIRS} ${CMAKE_CURRENT_SOURCE_DIR})
# mbedTLS's AES with the firmware's configuration (firmware/crypto/trunk_mbedtls_config.h), as on the host.
target_compile_definitions(trunk_fw_core_arm PUBLIC "MBEDTLS_CONFIG_FILE=\"trunk_mbedtls_config.h\"")
# Per-function stack frames (.su files next to the objects), reported by firmware_size.py.
target_compile_options(trunk_fw_core_arm PRIVATE -fstack-usage $<$<COMPILE_LANGUAGE:CXX>:${warnings}>)

add_executable(trunk_fw_image main.cpp startup.cpp)
target_link_libraries(trunk_fw_image PRIVATE trunk_fw_core_arm m)
target_compile_options(trunk_fw_image PRIVATE -fstack-usage ${warnings})
set(linker_script ${CMAKE_CURRENT_SOURCE_DIR}/cortex_m4f.ld)
target_link_options(trunk_fw_image PRIVATE -nostartfiles -T${linker_script}
  -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/trunk_fw_image.map -Wl,--print-memory-usage)
set_target_properties(trunk_fw_image PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${linker_script})

add_executable(trunk_fw_target_test target_test.cpp startup.cpp)
target_link_libraries(trunk_fw_target_test PRIVATE trunk_fw_core_arm m)
target_compile_options(trunk_fw_target_test PRIVATE ${warnings})
target_link_options(trunk_fw_target_test PRIVATE -nostartfiles -T${linker_script})
set_target_properties(trunk_fw_target_test PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${linker_script})

add_library(forbidden_probe OBJECT forbidden_probe.cpp)
target_compile_options(forbidden_probe PRIVATE -fexceptions)  # after the toolchain's -fno-exceptions

file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/firmware_arm_manifest.json CONTENT
"{
  \"compiler\": \"${CMAKE_CXX_COMPILER}\",
  \"compiler_version\": \"${CMAKE_CXX_COMPILER_VERSION}\",
  \"cxx_flags\": \"${CMAKE_CXX_FLAGS} -ffp-contract=off\",
  \"size\": \"${TRUNK_ARM_SIZE}\",
  \"nm\": \"${CMAKE_NM}\",
  \"library\": \"$<TARGET_FILE:trunk_fw_core_arm>\",
  \"image\": \"$<TARGET_FILE:trunk_fw_image>\",
  \"image_objects\": [\"$<JOIN:$<TARGET_OBJECTS:trunk_fw_image>,\", \">\"],
  \"probe_objects\": [\"$<JOIN:$<TARGET_OBJECTS:forbidden_probe>,\", \">\"],
  \"build_dir\": \"${CMAKE_CURRENT_BINARY_DIR}\",
  \"flash_bytes\": 1048576,
  \"ram_bytes\": 131072
}
")
