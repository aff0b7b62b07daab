# Controller firmware: a portable core (the flat files here) plus one folder
# per port implementing board/ headers. Every port compiles OGM_FW_CORE_SOURCES
# unchanged, adds its own sources, and links ogm_protocol.
#
#   sim/       native simulator port (library ogm_fw_sim), used by hil/ and tests
#   stm32f4/   the MCU port (ogm-fw-stm32f4.elf), built by the firmware-stm32f4 preset
#   template/  a skeleton port for new chips; compiled natively as a check

set(OGM_FW_CORE_MODULES fw shutdown sched profile stepper motion homing machine
			bounds safety config shutter trigger command events)
set(OGM_FW_CORE_SOURCES "")
foreach(m ${OGM_FW_CORE_MODULES})
  list(APPEND OGM_FW_CORE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/${m}.c)
endforeach()
# The core's include root: "fw.h", "board/gpio.h", ...
set(OGM_FW_INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
# Build identity for identify_reply (hex git revision, project version).
set(OGM_FW_DEFINITIONS OGM_FW_BUILD_ID=0x${OGM_GIT_REV}u
		       OGM_FW_VERSION="${PROJECT_VERSION}")
# Visible to the parent (hil/, tests/) as well as to the ports below.
set(OGM_FW_CORE_SOURCES ${OGM_FW_CORE_SOURCES} PARENT_SCOPE)
set(OGM_FW_INCLUDE_DIR ${OGM_FW_INCLUDE_DIR} PARENT_SCOPE)
set(OGM_FW_DEFINITIONS ${OGM_FW_DEFINITIONS} PARENT_SCOPE)

if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/stm32f4/CMakeLists.txt)
    add_subdirectory(stm32f4)
  endif()
else()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sim/CMakeLists.txt)
    add_subdirectory(sim)
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/template/CMakeLists.txt)
    add_subdirectory(template)
  endif()
endif()
