# The CAN protocol: codecs generated from trunk.dbc (the single source of truth) and the E2E library.
#
# Targets
#   trunk_can_codec   C static library of the cantools-generated codec; `#include "trunk_can.h"` and
#                     `#include "trunk_can_meta.hpp"` (both generated into the build dir).
#   trunk_can_meta    INTERFACE: only the generated header dir (trunk_can_meta.hpp, trunk_can_reflect.hpp).
#   trunk_can_e2e     C++ static library, firmware-safe (-fno-exceptions -fno-rtti, no heap):
#                     `#include "e2e/e2e.hpp"`, namespace trunk::can.
#   trunk_can_generate  custom target that brings the generated files up to date.
#
# For another CMake project compiling these sources again (the ARM cross build), cache variables:
#   TRUNK_CAN_GENERATED_DIR     dir of trunk_can.h, trunk_can.c, trunk_can_meta.hpp, trunk_can_reflect.hpp
#   TRUNK_CAN_CODEC_SOURCES     the generated trunk_can.c
#   TRUNK_CAN_E2E_SOURCES       can_protocol/e2e/e2e.cpp
#   TRUNK_CAN_E2E_INCLUDE_DIR   can_protocol/ (so that "e2e/e2e.hpp" resolves)
# Depend on the target trunk_can_generate so the generated files exist before such a build starts.
#
# Editing trunk.dbc regenerates everything (the custom commands DEPEND on it).

set(TRUNK_CAN_DBC "${CMAKE_CURRENT_SOURCE_DIR}/trunk.dbc")
set(gen_dir "${CMAKE_CURRENT_BINARY_DIR}/generated")
set(meta_script "${CMAKE_CURRENT_SOURCE_DIR}/gen_can_meta.py")
# The generator reads the DBC through the protocol's own Python package (python/trunk_can_protocol).
set(protocol_python "${CMAKE_CURRENT_SOURCE_DIR}/python")

set(TRUNK_CAN_GENERATED_DIR "${gen_dir}" CACHE INTERNAL "Generated CAN codec and meta headers")
set(TRUNK_CAN_CODEC_SOURCES "${gen_dir}/trunk_can.c" CACHE INTERNAL "Generated CAN codec sources")
set(TRUNK_CAN_E2E_SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/e2e/e2e.cpp" CACHE INTERNAL "E2E library sources")
set(TRUNK_CAN_E2E_INCLUDE_DIR "${CMAKE_CURRENT_SOURCE_DIR}" CACHE INTERNAL "Include dir of e2e/e2e.hpp")

add_custom_command(
  OUTPUT "${gen_dir}/trunk_can.h" "${gen_dir}/trunk_can.c"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${gen_dir}"
  COMMAND ${TRUNK_PYTHON} -m cantools generate_c_source --database-name trunk_can --use-float --use-round
          -o "${gen_dir}" "${TRUNK_CAN_DBC}"
  DEPENDS "${TRUNK_CAN_DBC}"
  COMMENT "cantools: generating the C codec from trunk.dbc"
  VERBATIM)

add_custom_command(
  OUTPUT "${gen_dir}/trunk_can_meta.hpp" "${gen_dir}/trunk_can_reflect.hpp"
  COMMAND ${CMAKE_COMMAND} -E env "PYTHONPATH=${protocol_python}"
          ${TRUNK_PYTHON} "${meta_script}" --dbc "${TRUNK_CAN_DBC}"
          --meta "${gen_dir}/trunk_can_meta.hpp" --reflect "${gen_dir}/trunk_can_reflect.hpp"
  DEPENDS "${TRUNK_CAN_DBC}" "${meta_script}" "${protocol_python}/trunk_can_protocol/__init__.py"
          "${protocol_python}/trunk_can_protocol/dbc.py"
  COMMENT "generating trunk_can_meta.hpp and trunk_can_reflect.hpp from trunk.dbc"
  VERBATIM)

add_custom_target(trunk_can_generate
  DEPENDS "${gen_dir}/trunk_can.h" "${gen_dir}/trunk_can.c"
          "${gen_dir}/trunk_can_meta.hpp" "${gen_dir}/trunk_can_reflect.hpp")

add_library(trunk_can_meta INTERFACE)
target_include_directories(trunk_can_meta INTERFACE "${gen_dir}")
add_dependencies(trunk_can_meta trunk_can_generate)

# Generated code is exempt from TRUNK_WARNINGS (it is cantools', not ours).
add_library(trunk_can_codec STATIC "${gen_dir}/trunk_can.c" "${gen_dir}/trunk_can.h" "${gen_dir}/trunk_can_meta.hpp")
target_include_directories(trunk_can_codec PUBLIC "${gen_dir}")
set_target_properties(trunk_can_codec PROPERTIES LINKER_LANGUAGE C POSITION_INDEPENDENT_CODE ON)
add_dependencies(trunk_can_codec trunk_can_generate)

add_library(trunk_can_e2e STATIC e2e/e2e.cpp e2e/e2e.hpp)
target_include_directories(trunk_can_e2e PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_options(trunk_can_e2e PRIVATE ${TRUNK_WARNINGS} -fno-exceptions -fno-rtti)
set_target_properties(trunk_can_e2e PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---- tests (label unit: also run under ASan+UBSan by tests/run_all.sh) ----
add_executable(e2e_test e2e/e2e_test.cpp)
target_link_libraries(e2e_test PRIVATE trunk_can_e2e GTest::gtest_main)
target_compile_options(e2e_test PRIVATE ${TRUNK_WARNINGS})
gtest_discover_tests(e2e_test PROPERTIES LABELS unit)

add_executable(codec_vectors_test codec_vectors_test.cpp codec_roundtrip_test.cpp)
target_link_libraries(codec_vectors_test PRIVATE trunk_can_codec trunk_can_e2e nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_options(codec_vectors_test PRIVATE ${TRUNK_WARNINGS})
target_compile_definitions(codec_vectors_test PRIVATE
  TRUNK_CAN_TEST_VECTORS="${CMAKE_CURRENT_SOURCE_DIR}/test_vectors.json")
gtest_discover_tests(codec_vectors_test PROPERTIES LABELS unit)

# Fuzz target of the E2E receiver (cmake/trunk_fuzz.cmake); e2e/fuzz_corpus holds its regression inputs.
trunk_add_fuzz_target(e2e_receiver SOURCE e2e/e2e_receiver_fuzzer.cpp
                      CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/fuzz_corpus LIBS trunk_can_e2e)
