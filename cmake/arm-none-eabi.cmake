# Toolchain: bare-metal Cortex-M4F (arm-none-eabi-gcc, newlib), as the firmware's MCU would build it.
# Used by firmware/arm/ (driven from the main build with ExternalProject).

set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(TRUNK_ARM_PREFIX arm-none-eabi-)
find_program(CMAKE_C_COMPILER ${TRUNK_ARM_PREFIX}gcc REQUIRED)
find_program(CMAKE_CXX_COMPILER ${TRUNK_ARM_PREFIX}g++ REQUIRED)
find_program(CMAKE_AR ${TRUNK_ARM_PREFIX}ar REQUIRED)
find_program(CMAKE_RANLIB ${TRUNK_ARM_PREFIX}ranlib REQUIRED)
find_program(CMAKE_NM ${TRUNK_ARM_PREFIX}nm REQUIRED)
find_program(CMAKE_OBJCOPY ${TRUNK_ARM_PREFIX}objcopy REQUIRED)
find_program(TRUNK_ARM_SIZE ${TRUNK_ARM_PREFIX}size REQUIRED)

# No host executables can run: test compiles make static libraries, not programs.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(TRUNK_ARM_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
# (-ffp-contract=off, the numerical contract with the host build, is set by firmware/arm/CMakeLists.txt.)
set(TRUNK_ARM_COMMON_FLAGS "${TRUNK_ARM_CPU_FLAGS} -Os -ffunction-sections -fdata-sections")
set(CMAKE_C_FLAGS_INIT "${TRUNK_ARM_COMMON_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT "${TRUNK_ARM_COMMON_FLAGS} -fno-exceptions -fno-rtti")
# -Os whatever the build type (the build types' own flags would otherwise add -O2/-O3).
foreach(lang C CXX)
  foreach(config RELEASE MINSIZEREL RELWITHDEBINFO DEBUG)
    set(CMAKE_${lang}_FLAGS_${config}_INIT "")
  endforeach()
endforeach()
set(CMAKE_EXE_LINKER_FLAGS_INIT "${TRUNK_ARM_CPU_FLAGS} --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections")

# Look for libraries and headers in the toolchain only, programs on the host.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
