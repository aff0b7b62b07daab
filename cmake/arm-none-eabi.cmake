# Toolchain for the STM32F4 controller (Cortex-M4F) with Debian's arm-none-eabi-gcc.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR cortex-m4)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
set(CMAKE_OBJCOPY arm-none-eabi-objcopy)
# LTO objects in static libraries (ogm_protocol) need the plugin-aware ar.
set(CMAKE_AR arm-none-eabi-gcc-ar)
set(CMAKE_RANLIB arm-none-eabi-gcc-ranlib)
set(CMAKE_SIZE arm-none-eabi-size)
# No OS to link a test program against.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
set(OGM_MCU_FLAGS "-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16")
# -flto on every object (core, protocol, port): the link inlines across
# modules and drops what is unused; the flags are repeated at link time
# because CMake passes CMAKE_C_FLAGS to the link of C executables.
# Not -ffreestanding: it implies -fno-builtin, which turns fabsf/sqrtf into
# library calls and stops memcpy/memset from being inlined. The code is
# freestanding by construction (no stdio, no heap: the image check fails
# on malloc/printf). -fno-math-errno lets sqrtf be the VSQRT instruction;
# nothing in the firmware reads errno.
set(CMAKE_C_FLAGS_INIT "${OGM_MCU_FLAGS} -ffunction-sections -fdata-sections -fno-math-errno -flto")
set(CMAKE_ASM_FLAGS_INIT "${OGM_MCU_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${OGM_MCU_FLAGS} -nostartfiles -Wl,--gc-sections --specs=nano.specs --specs=nosys.specs")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
