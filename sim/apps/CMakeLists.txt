# Command-line programs of the twin.
add_executable(trunk-sim trunk_sim_main.cpp)
target_link_libraries(trunk-sim PRIVATE trunk_sil)
target_compile_options(trunk-sim PRIVATE ${TRUNK_WARNINGS})
