# Native tests of the STM32F4 port's hardware-free parts: the standard
# request logic (usb_std.c) and the descriptors (usb_desc.c) exactly as the
# firmware compiles them. The register-level driver (usb.c) cannot run
# here: QEMU has no OTG FS model.
set(port ${CMAKE_SOURCE_DIR}/firmware/stm32f4)
add_executable(test_firmware_stm32f4_usb_std test_usb_std.c
	       ${port}/usb_std.c ${port}/usb_desc.c)
target_include_directories(test_firmware_stm32f4_usb_std PRIVATE
			   ${port} ${CMAKE_SOURCE_DIR}/protocol
			   ${CMAKE_SOURCE_DIR}/tests/protocol)
add_test(NAME firmware.stm32f4_usb_std COMMAND test_firmware_stm32f4_usb_std)

# The OTG FS driver itself against a register model (regmodel.c): usb.c
# built natively with STM32F4_MODEL, the test playing the USB core.
add_executable(test_firmware_stm32f4_usb test_usb.c regmodel.c
	       ${port}/usb.c ${port}/usb_std.c ${port}/usb_desc.c)
target_compile_definitions(test_firmware_stm32f4_usb PRIVATE STM32F4_MODEL)
target_include_directories(test_firmware_stm32f4_usb PRIVATE
			   ${port} ${CMAKE_SOURCE_DIR}/protocol
			   ${CMAKE_SOURCE_DIR}/tests/protocol)
add_test(NAME firmware.stm32f4_usb COMMAND test_firmware_stm32f4_usb)

# The TIM5 clock/step timer (tim5.c) against the same register model.
add_executable(test_firmware_stm32f4_tim5 test_tim5.c regmodel.c ${port}/tim5.c)
target_compile_definitions(test_firmware_stm32f4_tim5 PRIVATE STM32F4_MODEL)
target_include_directories(test_firmware_stm32f4_tim5 PRIVATE
			   ${port} ${CMAKE_SOURCE_DIR}/firmware
			   ${CMAKE_SOURCE_DIR}/protocol
			   ${CMAKE_SOURCE_DIR}/tests/protocol)
add_test(NAME firmware.stm32f4_tim5 COMMAND test_firmware_stm32f4_tim5)

# The pin map (gpio.c) against the register model and docs/stm32f4.md.
add_executable(test_firmware_stm32f4_gpio test_gpio.c regmodel.c ${port}/gpio.c)
target_compile_definitions(test_firmware_stm32f4_gpio PRIVATE STM32F4_MODEL)
target_include_directories(test_firmware_stm32f4_gpio PRIVATE
			   ${port} ${CMAKE_SOURCE_DIR}/firmware
			   ${CMAKE_SOURCE_DIR}/protocol
			   ${CMAKE_SOURCE_DIR}/tests/protocol)
add_test(NAME firmware.stm32f4_gpio
	 COMMAND test_firmware_stm32f4_gpio ${CMAKE_SOURCE_DIR}/docs/stm32f4.md)

# The IWDG setup and reset cause (watchdog.c) against the register model.
add_executable(test_firmware_stm32f4_watchdog test_watchdog.c regmodel.c
	       ${port}/watchdog.c)
target_compile_definitions(test_firmware_stm32f4_watchdog PRIVATE STM32F4_MODEL)
target_include_directories(test_firmware_stm32f4_watchdog PRIVATE
			   ${port} ${CMAKE_SOURCE_DIR}/firmware
			   ${CMAKE_SOURCE_DIR}/protocol
			   ${CMAKE_SOURCE_DIR}/tests/protocol)
add_test(NAME firmware.stm32f4_watchdog COMMAND test_firmware_stm32f4_watchdog)
