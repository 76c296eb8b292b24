# The twin's robot in other engines, for ./trunk bench's side-by-side figures (trunk_compare_bench) and
# the check that they step the same robot (trunk_compare_tests): Bullet's stock btMultiBodyDynamicsWorld
# always, MuJoCo where the venv has the `mujoco` wheel (its C library and headers; pinned in
# host_tools/requirements.txt). Without it the MuJoCo parts are left out, with a message.
add_library(trunk_compare STATIC planar_loads.cpp bullet_world_robot.cpp)
target_link_libraries(trunk_compare PUBLIC trunk_sim)
target_include_directories(trunk_compare PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(trunk_compare PRIVATE ${TRUNK_WARNINGS})

# The wheel's folder, asked of the venv's Python without importing the package.
execute_process(
  COMMAND "${TRUNK_PYTHON}" -c
          "import importlib.util as u; s = u.find_spec('mujoco'); print(s.submodule_search_locations[0] if s else '')"
  OUTPUT_VARIABLE TRUNK_MUJOCO_DIR OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE _mj_rc)
set(TRUNK_HAVE_MUJOCO OFF)
if(_mj_rc EQUAL 0 AND TRUNK_MUJOCO_DIR)
  file(GLOB _mj_libs "${TRUNK_MUJOCO_DIR}/libmujoco.so*")
  find_path(TRUNK_MUJOCO_INCLUDE_DIR mujoco/mujoco.h HINTS "${TRUNK_MUJOCO_DIR}/include" NO_DEFAULT_PATH)
  if(_mj_libs AND TRUNK_MUJOCO_INCLUDE_DIR)
    list(GET _mj_libs 0 TRUNK_MUJOCO_LIBRARY)
    set(TRUNK_HAVE_MUJOCO ON)
  endif()
endif()
if(TRUNK_HAVE_MUJOCO)
  message(STATUS "MuJoCo for the side-by-side bench: ${TRUNK_MUJOCO_LIBRARY}")
  add_library(trunk_mujoco SHARED IMPORTED)
  set_target_properties(trunk_mujoco PROPERTIES IMPORTED_LOCATION "${TRUNK_MUJOCO_LIBRARY}"
                        IMPORTED_NO_SONAME FALSE INTERFACE_INCLUDE_DIRECTORIES "${TRUNK_MUJOCO_INCLUDE_DIR}")
  target_sources(trunk_compare PRIVATE mujoco_robot.cpp)
  target_link_libraries(trunk_compare PUBLIC trunk_mujoco)
  target_compile_definitions(trunk_compare PUBLIC TRUNK_HAVE_MUJOCO)
else()
  message(STATUS "MuJoCo not found in ${TRUNK_PYTHON} (the mujoco wheel; ./trunk setup installs it): "
                 "the side-by-side bench and its test leave MuJoCo out")
endif()

add_executable(trunk_compare_tests compare_test.cpp)
target_link_libraries(trunk_compare_tests PRIVATE trunk_compare GTest::gtest_main)
target_compile_options(trunk_compare_tests PRIVATE ${TRUNK_WARNINGS})
gtest_discover_tests(trunk_compare_tests PROPERTIES LABELS sim DISCOVERY_TIMEOUT 60)

if(TRUNK_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(trunk_compare_bench compare_bench.cpp)
  target_link_libraries(trunk_compare_bench PRIVATE trunk_compare trunk_sim_testing benchmark::benchmark)
  target_compile_options(trunk_compare_bench PRIVATE ${TRUNK_WARNINGS})
endif()
