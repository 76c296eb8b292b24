# PIL: the firmware image on the emulated Cortex-M4F (QEMU) against the twin, over SLCAN (pil_runner.hpp).
add_library(trunk_pil STATIC pil_runner.cpp)
target_include_directories(trunk_pil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(trunk_pil PUBLIC trunk_sil trunk_fw_hal_slcan PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(trunk_pil PRIVATE ${TRUNK_WARNINGS})

add_executable(trunk-pil trunk_pil_main.cpp)
target_link_libraries(trunk-pil PRIVATE trunk_pil nlohmann_json::nlohmann_json)
target_compile_options(trunk-pil PRIVATE ${TRUNK_WARNINGS})
