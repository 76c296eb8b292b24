# Fuzz targets (issue 9, section 4). A target is one source that defines LLVMFuzzerTestOneInput and
# checks the part's invariants on every input (abort() on a violation), plus a corpus directory of
# regression inputs beside it (seeds, and every crash a fuzz run found: ./trunk fuzz writes them there).
#
#   trunk_add_fuzz_target(<name> SOURCE <file> CORPUS <dir> LIBS <targets...>)
#
# Every build (gcc or clang): <name>_replay = the target + cmake/fuzz_replay_main.cpp, and the CTest
#   test fuzz.<name>.replays_regression_corpus (label unit, so also under ASan+UBSan in build-asan/),
#   which runs every file of the corpus once and fails on the first violated invariant.
# TRUNK_FUZZ=ON (clang, the build-fuzz/ tree that `./trunk fuzz` configures): <name>_fuzzer, linked
#   with libFuzzer; the whole tree is then compiled with coverage instrumentation and ASan+UBSan.

set(TRUNK_FUZZ_SUPPORT_DIR "${CMAKE_CURRENT_LIST_DIR}")  # fuzz_input.hpp
set(TRUNK_FUZZ_REPLAY_MAIN "${CMAKE_CURRENT_LIST_DIR}/fuzz_replay_main.cpp")

function(trunk_add_fuzz_target name)
  cmake_parse_arguments(arg "" "SOURCE;CORPUS" "LIBS" ${ARGN})
  add_executable(${name}_replay ${arg_SOURCE} ${TRUNK_FUZZ_REPLAY_MAIN})
  target_link_libraries(${name}_replay PRIVATE ${arg_LIBS})
  target_include_directories(${name}_replay PRIVATE "${TRUNK_FUZZ_SUPPORT_DIR}")
  target_compile_options(${name}_replay PRIVATE ${TRUNK_WARNINGS})
  add_test(NAME fuzz.${name}.replays_regression_corpus COMMAND ${name}_replay ${arg_CORPUS})
  set_tests_properties(fuzz.${name}.replays_regression_corpus PROPERTIES LABELS unit)
  if(TRUNK_FUZZ)
    add_executable(${name}_fuzzer ${arg_SOURCE})
    target_link_libraries(${name}_fuzzer PRIVATE ${arg_LIBS})
    target_include_directories(${name}_fuzzer PRIVATE "${TRUNK_FUZZ_SUPPORT_DIR}")
    target_link_options(${name}_fuzzer PRIVATE -fsanitize=fuzzer)
    # For ./trunk fuzz: each target's name, program and corpus directory.
    file(APPEND "${CMAKE_BINARY_DIR}/fuzz_targets.txt" "${name} ${CMAKE_CURRENT_BINARY_DIR}/${name}_fuzzer ${arg_CORPUS}\n")
  endif()
endfunction()

if(TRUNK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TRUNK_FUZZ needs clang (libFuzzer): configure with CC=clang CXX=clang++ (./trunk fuzz does)")
  endif()
  file(WRITE "${CMAKE_BINARY_DIR}/fuzz_targets.txt" "")
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
