/* mbedTLS's configuration for the firmware: AES only (the CMAC is ours, aes_cmac.hpp, since mbedTLS's
   CMAC runs on its cipher layer, which allocates its contexts on the heap). The tables are const, in
   flash, and the small ones (MBEDTLS_AES_FEWER_TABLES: 2 KiB per direction instead of 8). Selected by
   MBEDTLS_CONFIG_FILE wherever mbedTLS is compiled or its headers included (firmware/crypto/CMakeLists.txt,
   firmware/arm/CMakeLists.txt). */
#ifndef TRUNK_MBEDTLS_CONFIG_H
#define TRUNK_MBEDTLS_CONFIG_H

#define MBEDTLS_AES_C
#define MBEDTLS_AES_ROM_TABLES
#define MBEDTLS_AES_FEWER_TABLES

#include "mbedtls/check_config.h"

#endif
