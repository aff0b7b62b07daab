# OGM rig software: one CMake project for protocol, firmware, host and HIL.
#
#   protocol/   wire protocol library, used unchanged by the three parts below
#   firmware/   controller core + ports (stm32f4/ on the MCU, sim/ on a PC)
#   common/     ogm_common: EXR I/O, messages, output dirs, sim endpoint format
#   hil/        ogm-sim: the firmware core (sim port) against a simulated rig
#   host/       ogm: the lab program (rig control, capture, HDR, separation)
#   tests/      mirrors the tree; fuzz targets under tests/fuzz
#
# Presets (CMakePresets.json): native, asan, fuzz, release, firmware-stm32f4.
cmake_minimum_required(VERSION 3.25)
project(ogm VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(OGM_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(OGM_SANITIZE "Build with AddressSanitizer and UBSan" OFF)

# Build id for the firmware's identify reply and `ogm --version`.
execute_process(COMMAND git rev-parse --short=8 HEAD
		WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
		OUTPUT_VARIABLE OGM_GIT_REV OUTPUT_STRIP_TRAILING_WHITESPACE
		ERROR_QUIET)
if(NOT OGM_GIT_REV)
  set(OGM_GIT_REV "00000000")
endif()

set(OGM_WARNINGS -Wall -Wextra -Werror -Wshadow -Wformat=2 -Wundef
		 -Wno-missing-field-initializers)

if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  # Cross build for the controller MCU: protocol + firmware only.
  add_compile_options(${OGM_WARNINGS})
  add_subdirectory(protocol)
  add_subdirectory(firmware)
  return()
endif()

enable_language(CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
add_compile_options(${OGM_WARNINGS})
add_compile_definitions(_GNU_SOURCE)

if(OGM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
		      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

enable_testing()
add_subdirectory(protocol)
add_subdirectory(firmware)
add_subdirectory(common)
add_subdirectory(hil)
add_subdirectory(host)
add_subdirectory(tests)
add_subdirectory(packaging)
