# LCM types of the twin's host-side interface (*.lcm here), compiled by lcm-gen for C++ and Python.
#
#   trunk_lcm_types     INTERFACE target: the generated C++ headers (#include "trunk_lcm/lcmt_*.hpp")
#                       and liblcm (the `lcm` target of the wheel's CMake package)
#   TRUNK_LCM_PYTHON_DIR  folder holding the generated Python package trunk_lcm (host tools add it to
#                       sys.path; the build writes it, nothing is committed)
#
# The PyPI lcm wheel in the venv carries lcm-gen, the headers, liblcm and the CMake package
# (site-packages/lib/lcm/cmake); TRUNK_LCM_FOUND tells the parts that need it whether it was there.

file(GLOB _lcm_cmake_dirs "${TRUNK_VENV}/lib/python3*/site-packages/lib/lcm/cmake")
find_package(lcm CONFIG QUIET HINTS ${_lcm_cmake_dirs})
find_program(TRUNK_LCM_GEN lcm-gen HINTS "${TRUNK_VENV}/bin" NO_DEFAULT_PATH)
if(NOT lcm_FOUND OR NOT TRUNK_LCM_GEN)
  message(WARNING "LCM (the lcm wheel in ${TRUNK_VENV}) not found: trunk-twin is not built; run ./trunk setup")
  set(TRUNK_LCM_FOUND OFF CACHE INTERNAL "")
  return()
endif()
set(TRUNK_LCM_FOUND ON CACHE INTERNAL "")

file(GLOB TRUNK_LCM_TYPES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.lcm")
set(cpp_dir "${CMAKE_CURRENT_BINARY_DIR}/cpp")
set(py_dir "${CMAKE_CURRENT_BINARY_DIR}/python")
set(TRUNK_LCM_PYTHON_DIR "${py_dir}" CACHE INTERNAL "Generated Python LCM types (package trunk_lcm)")
set(outputs "${py_dir}/trunk_lcm/__init__.py")
foreach(f ${TRUNK_LCM_TYPES})
  get_filename_component(name "${f}" NAME_WE)
  list(APPEND outputs "${cpp_dir}/trunk_lcm/${name}.hpp" "${py_dir}/trunk_lcm/${name}.py")
endforeach()

add_custom_command(
  OUTPUT ${outputs}
  COMMAND ${CMAKE_COMMAND} -E rm -rf "${cpp_dir}" "${py_dir}"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${cpp_dir}" "${py_dir}"
  COMMAND ${TRUNK_LCM_GEN} --cpp --cpp-hpath "${cpp_dir}" --python --ppath "${py_dir}" ${TRUNK_LCM_TYPES}
  DEPENDS ${TRUNK_LCM_TYPES}
  COMMENT "lcm-gen: C++ and Python LCM types from sim/lcm/*.lcm"
  VERBATIM)
add_custom_target(trunk_lcm_generate ALL DEPENDS ${outputs})

add_library(trunk_lcm_types INTERFACE)
target_include_directories(trunk_lcm_types SYSTEM INTERFACE "${cpp_dir}")  # generated: exempt from TRUNK_WARNINGS
target_link_libraries(trunk_lcm_types INTERFACE lcm)
add_dependencies(trunk_lcm_types trunk_lcm_generate)
