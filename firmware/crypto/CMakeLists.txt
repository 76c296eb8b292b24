# The firmware's crypto: AES-128-CMAC (aes_cmac.hpp) on mbedTLS's AES, compiled here from the source
# ./trunk setup fetched (Debian's source package, .deps/), with the firmware's own mbedTLS configuration.
# The same sources go into the M4F build (TRUNK_FW_CRYPTO_SOURCES, firmware/CMakeLists.txt).

set(TRUNK_MBEDTLS_DIR "${PROJECT_SOURCE_DIR}/.deps/mbedtls-2.28.3" CACHE PATH "mbedTLS source tree (./trunk setup)")
if(NOT EXISTS "${TRUNK_MBEDTLS_DIR}/library/aes.c")
  message(FATAL_ERROR "mbedTLS's source is not at ${TRUNK_MBEDTLS_DIR}: run ./trunk setup (it fetches Debian's "
                      "source package), or pass -DTRUNK_MBEDTLS_DIR=<an mbedtls 2.28 source tree>")
endif()

set(TRUNK_FW_CRYPTO_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/aes_cmac.cpp
  ${TRUNK_MBEDTLS_DIR}/library/aes.c
  ${TRUNK_MBEDTLS_DIR}/library/platform_util.c
  CACHE INTERNAL "Sources of trunk_fw_crypto (absolute), for the ARM cross build")
set(TRUNK_FW_CRYPTO_INCLUDE_DIRS ${TRUNK_MBEDTLS_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}
  CACHE INTERNAL "Include dirs of trunk_fw_crypto (mbedTLS's headers, its configuration)")
set(TRUNK_FW_CRYPTO_CONFIG "MBEDTLS_CONFIG_FILE=\"trunk_mbedtls_config.h\""
  CACHE INTERNAL "The compile definition that selects the firmware's mbedTLS configuration")

add_library(trunk_fw_crypto STATIC ${TRUNK_FW_CRYPTO_SOURCES})
target_include_directories(trunk_fw_crypto PUBLIC ${TRUNK_FW_CONTROLLERS_INCLUDE_DIR} ${TRUNK_FW_CRYPTO_INCLUDE_DIRS})
target_compile_definitions(trunk_fw_crypto PUBLIC ${TRUNK_FW_CRYPTO_CONFIG})
target_compile_features(trunk_fw_crypto PUBLIC cxx_std_17)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/aes_cmac.cpp PROPERTIES
  COMPILE_OPTIONS "${TRUNK_WARNINGS};${TRUNK_FIRMWARE_FLAGS}")

add_executable(trunk_fw_crypto_test aes_cmac_test.cpp)
target_link_libraries(trunk_fw_crypto_test PRIVATE trunk_fw_crypto GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_options(trunk_fw_crypto_test PRIVATE ${TRUNK_WARNINGS})
target_compile_definitions(trunk_fw_crypto_test PRIVATE
  TRUNK_AUTH_VECTORS="${PROJECT_SOURCE_DIR}/can_protocol/auth_vectors.json")
gtest_discover_tests(trunk_fw_crypto_test PROPERTIES LABELS unit)
