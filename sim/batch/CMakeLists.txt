# Batch SIL runs for the sweep tools: a C++ library (points -> SilConfig, settle-once hook, batch loop)
# and its Python binding trunk_sil_native (pybind11 from the venv), which host_tools imports from this
# build folder.
add_library(trunk_sil_batch STATIC sweep_point.cpp settled_start.cpp batch_runner.cpp)
target_include_directories(trunk_sil_batch PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(trunk_sil_batch PUBLIC trunk_sil)
target_compile_options(trunk_sil_batch PRIVATE ${TRUNK_WARNINGS})

add_executable(trunk_sil_batch_tests batch_runner_test.cpp)
target_link_libraries(trunk_sil_batch_tests PRIVATE trunk_sil_batch GTest::gtest_main)
target_compile_options(trunk_sil_batch_tests PRIVATE ${TRUNK_WARNINGS})
gtest_discover_tests(trunk_sil_batch_tests PROPERTIES LABELS sim)

# The binding: pybind11's CMake package from the venv (python -m pybind11 --cmakedir), built against
# the venv's own Python. Without pybind11 (no ./trunk setup yet) the module is skipped, loudly.
execute_process(COMMAND "${TRUNK_PYTHON}" -m pybind11 --cmakedir
                OUTPUT_VARIABLE _trunk_pybind11_dir OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE _trunk_pybind11_rc ERROR_QUIET)
if(NOT _trunk_pybind11_rc EQUAL 0)
  message(WARNING "pybind11 not found in ${TRUNK_PYTHON} (run ./trunk setup): the sweep binding is not built")
  return()
endif()
set(pybind11_DIR "${_trunk_pybind11_dir}")
set(PYBIND11_FINDPYTHON ON)
set(Python_EXECUTABLE "${TRUNK_PYTHON}")
find_package(pybind11 CONFIG REQUIRED)

# A Python module is a shared object: every static library it links must be position independent.
# Walk trunk_sil_batch's link closure and mark our own static libraries (x86-64 PIC costs nothing
# measurable here; the physics is the same code, so results stay bit-identical to trunk-sim's).
function(trunk_mark_pic target)
  get_target_property(_type ${target} TYPE)
  get_target_property(_imported ${target} IMPORTED)
  if(_imported OR _type STREQUAL "INTERFACE_LIBRARY")
    return()
  endif()
  get_property(_done GLOBAL PROPERTY _trunk_pic_${target})
  if(_done)
    return()
  endif()
  set_property(GLOBAL PROPERTY _trunk_pic_${target} TRUE)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  get_target_property(_libs ${target} LINK_LIBRARIES)
  if(_libs)
    foreach(_lib IN LISTS _libs)
      if(TARGET ${_lib})
        trunk_mark_pic(${_lib})
      endif()
    endforeach()
  endif()
endfunction()
trunk_mark_pic(trunk_sil_batch)

pybind11_add_module(trunk_sil_native MODULE trunk_sil_py.cpp)
target_link_libraries(trunk_sil_native PRIVATE trunk_sil_batch)
