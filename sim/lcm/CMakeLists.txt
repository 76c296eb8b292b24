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

# Java types for lcm-spy (where a JDK is there: ./trunk setup installs one): lcm-gen --java, compiled
# against the wheel's lcm.jar into TRUNK_LCM_JAR; `./trunk lcm-spy` puts it on lcm-spy's class path.
# A test checks with lcm-spy's own type database (java/SpyTypesCheck.java) that it finds every type.
find_package(Java 1.8 COMPONENTS Development QUIET)
file(GLOB _lcm_jars "${TRUNK_VENV}/lib/python3*/site-packages/share/java/lcm.jar")
list(GET _lcm_jars 0 _lcm_jar)
if(NOT Java_FOUND OR NOT _lcm_jar)
  message(STATUS "No JDK or no lcm.jar in the lcm wheel: the Java LCM types (for lcm-spy) are not built")
  return()
endif()
get_filename_component(_java_share "${_lcm_jar}" DIRECTORY)
# lcm-spy's own class path, as the wheel's lcm-spy script builds it (its charts need jchart2d and co.)
set(spy_cp "${_lcm_jar}:${_java_share}/jchart2d-3.2.2.jar:${_java_share}/xmlgraphics-commons-1.3.1.jar:${_java_share}/jide-oss-2.9.7.jar")
set(java_dir "${CMAKE_CURRENT_BINARY_DIR}/java")
set(jar "${CMAKE_CURRENT_BINARY_DIR}/trunk_lcm.jar")
set(check_dir "${CMAKE_CURRENT_BINARY_DIR}/java_check")
set(java_classes "")
foreach(f ${TRUNK_LCM_TYPES})
  get_filename_component(name "${f}" NAME_WE)
  list(APPEND java_classes "trunk_lcm.${name}")
endforeach()
add_custom_command(
  OUTPUT "${jar}"
  COMMAND ${CMAKE_COMMAND} -E rm -rf "${java_dir}"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${java_dir}/src" "${java_dir}/classes"
  COMMAND ${TRUNK_LCM_GEN} --java --jpath "${java_dir}/src" ${TRUNK_LCM_TYPES}
  COMMAND ${CMAKE_COMMAND} -DJAVAC=${Java_JAVAC_EXECUTABLE} -DJAR=${Java_JAR_EXECUTABLE} -DLCM_JAR=${_lcm_jar}
          -DSRC=${java_dir}/src -DCLASSES=${java_dir}/classes -DOUT=${jar} -P "${CMAKE_CURRENT_SOURCE_DIR}/java/jar.cmake"
  DEPENDS ${TRUNK_LCM_TYPES} "${CMAKE_CURRENT_SOURCE_DIR}/java/jar.cmake"
  COMMENT "lcm-gen: Java LCM types from sim/lcm/*.lcm into trunk_lcm.jar (for lcm-spy)"
  VERBATIM)
add_custom_command(
  OUTPUT "${check_dir}/SpyTypesCheck.class"
  COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -cp "${_lcm_jar}:${jar}" -d "${check_dir}"
          "${CMAKE_CURRENT_SOURCE_DIR}/java/SpyTypesCheck.java"
  DEPENDS "${jar}" "${CMAKE_CURRENT_SOURCE_DIR}/java/SpyTypesCheck.java"
  COMMENT "javac SpyTypesCheck (lcm-spy's type discovery check)"
  VERBATIM)
add_custom_target(trunk_lcm_java ALL DEPENDS "${jar}" "${check_dir}/SpyTypesCheck.class")
set(TRUNK_LCM_JAR "${jar}" CACHE INTERNAL "Generated Java LCM types (for lcm-spy)")
# The check runs without CLASSPATH from the environment: lcm-spy's discoverer reads it too.
add_test(NAME lcm_spy_discovers_the_java_types
         COMMAND ${CMAKE_COMMAND} -E env --unset=CLASSPATH
                 ${Java_JAVA_EXECUTABLE} -Djava.awt.headless=true -cp "${spy_cp}:${jar}:${check_dir}"
                 SpyTypesCheck ${java_classes})
set_tests_properties(lcm_spy_discovers_the_java_types PROPERTIES LABELS sim)
