# STM32F4 port: the portable core (OGM_FW_CORE_SOURCES, unchanged) + the
# protocol library + this folder -> ogm-fw-stm32f4.elf/.bin/.map in
# ${CMAKE_BINARY_DIR}/firmware (scripts/firmware-size.sh reads it).
#
#   -DOGM_STM32_CHIP=F411  (default) STM32F411xE, 96 MHz, 512K/128K
#   -DOGM_STM32_CHIP=F401  STM32F401xC, 84 MHz, 256K/64K
#
# Size options come from the toolchain file (-Os via MinSizeRel, -flto,
# -ffunction-sections/-fdata-sections) plus --gc-sections here.
set(OGM_STM32_CHIP F411 CACHE STRING "STM32F4 variant: F411 or F401")
set_property(CACHE OGM_STM32_CHIP PROPERTY STRINGS F411 F401)

if(OGM_STM32_CHIP STREQUAL "F411")
  set(ld_script ${CMAKE_CURRENT_SOURCE_DIR}/stm32f411.ld)
  set(chip_defs "")
elseif(OGM_STM32_CHIP STREQUAL "F401")
  set(ld_script ${CMAKE_CURRENT_SOURCE_DIR}/stm32f401.ld)
  set(chip_defs OGM_STM32F401)
else()
  message(FATAL_ERROR "OGM_STM32_CHIP must be F411 or F401, not ${OGM_STM32_CHIP}")
endif()

set(port_sources startup.c rcc.c irq.c tim5.c gpio.c watchdog.c usb.c
		 usb_std.c usb_desc.c transport.c)
set(fw_out ${CMAKE_BINARY_DIR}/firmware)

# One firmware image: sources, linker script, map file and .bin.
function(ogm_stm32f4_image name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
			     ${OGM_FW_INCLUDE_DIR})
  target_compile_definitions(${name} PRIVATE ${OGM_FW_DEFINITIONS} ${chip_defs})
  # libm: the core's trajectory and collision maths (sinf, acosf, ...).
  target_link_libraries(${name} PRIVATE ogm_protocol m)
  target_link_options(${name} PRIVATE
		      -L${CMAKE_CURRENT_SOURCE_DIR} -T${ld_script}
		      -Wl,--gc-sections -Wl,-Map=${fw_out}/${name}.map
		      -Wl,--cref -Wl,--no-warn-rwx-segments)
  set_target_properties(${name} PROPERTIES
			SUFFIX .elf
			RUNTIME_OUTPUT_DIRECTORY ${fw_out}
			LINK_DEPENDS "${ld_script};${CMAKE_CURRENT_SOURCE_DIR}/stm32f4-sections.ld")
  add_custom_command(TARGET ${name} POST_BUILD
		     COMMAND ${CMAKE_OBJCOPY} -O binary $<TARGET_FILE:${name}>
			     ${fw_out}/${name}.bin
		     BYPRODUCTS ${fw_out}/${name}.bin
		     COMMENT "objcopy ${name}.bin")
endfunction()

# The rig firmware: the core exactly as firmware/CMakeLists.txt lists it.
ogm_stm32f4_image(ogm-fw-stm32f4 main.c ${port_sources} ${OGM_FW_CORE_SOURCES})
# Board bring-up image: LED blink + USB echo, no core (bringup.c).
ogm_stm32f4_image(ogm-fw-stm32f4-bringup main.c bringup.c ${port_sources})
