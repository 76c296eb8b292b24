# Tests that cross parts (SIL equivalence and behaviour; later HIL). Unit tests sit beside their code.
if(TARGET trunk_sil)
  add_executable(trunk_sil_test sil_test.cpp)
  target_link_libraries(trunk_sil_test PRIVATE trunk_sil GTest::gtest_main)
  target_compile_options(trunk_sil_test PRIVATE ${TRUNK_WARNINGS})
  gtest_discover_tests(trunk_sil_test PROPERTIES LABELS sil)
endif()
