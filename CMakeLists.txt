cmake_minimum_required(VERSION 3.25)
project(trunk_transition LANGUAGES C CXX)

# One build for all C++ parts: the CAN protocol codecs (generated from the DBC), the firmware,
# the Bullet twin and the SIL runner. ./trunk setup configures it into build/.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 11)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(TRUNK_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(TRUNK_BUILD_SIM "Build the Bullet twin and the SIL runner" ON)
option(TRUNK_BUILD_ARM "Cross-compile the firmware core for Cortex-M4F (needs arm-none-eabi-gcc)" ON)
option(TRUNK_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(TRUNK_FUZZ "Build the libFuzzer targets (clang; ./trunk fuzz configures build-fuzz/)" OFF)
set(TRUNK_VENV "${CMAKE_SOURCE_DIR}/.venv" CACHE PATH "Python environment made by ./trunk setup")
set(TRUNK_PYTHON "${TRUNK_VENV}/bin/python" CACHE FILEPATH "Python with cantools (for code generation)")

if(TRUNK_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Warnings for our own code only (generated code and third-party headers are exempt where they live).
set(TRUNK_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

find_package(GTest REQUIRED)
# Host-side programs only (never the firmware core): option parsing, JSON, SHA-256.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
include(GoogleTest)
include(cmake/trunk_fuzz.cmake)  # trunk_add_fuzz_target
enable_testing()

add_subdirectory(can_protocol)
add_subdirectory(firmware)
if(TRUNK_BUILD_SIM)
  add_subdirectory(sim)
  add_subdirectory(sim/compare)  # the same robot in MuJoCo and in Bullet's stock world (./trunk bench)
  # The twin's CAN nodes, the SIL runner and the command line sit on the twin and the firmware core.
  if(TARGET trunk_fw_core)
    add_subdirectory(sim/faults)
    add_subdirectory(sim/nodes)
    add_subdirectory(sim/sil)
    add_subdirectory(sim/apps)
    add_subdirectory(sim/lcm)  # HIL: LCM types (lcm-gen) and trunk-twin
    add_subdirectory(sim/hil)
    add_subdirectory(sim/batch)
    add_subdirectory(sim/pil)   # PIL: the firmware image under QEMU against the twin
  endif()
elseif(TRUNK_FUZZ)
  add_subdirectory(sim/faults)  # the robot nodes play the plant faults
  add_subdirectory(sim/nodes)   # the robot nodes' fuzz target needs no Bullet
endif()
add_subdirectory(tests)
