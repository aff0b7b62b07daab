# Firmware core tests, native, against the sim port: ctest firmware.<module>.
# fwtest.c is the bench (plant + host link); tests drive the core through
# real protocol frames. test_motion also reaches the core's own headers.
add_library(ogm_fwtest STATIC fwtest.c)
target_link_libraries(ogm_fwtest PUBLIC ogm_fw_sim)
target_include_directories(ogm_fwtest PUBLIC
			   ${CMAKE_SOURCE_DIR}/tests/protocol
			   ${CMAKE_CURRENT_SOURCE_DIR})
foreach(t motion bounds profile homing refusal safety trigger reset link)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.c)
    add_executable(test_firmware_${t} test_${t}.c)
    target_link_libraries(test_firmware_${t} PRIVATE ogm_fwtest)
    target_include_directories(test_firmware_${t} PRIVATE ${OGM_FW_INCLUDE_DIR})
    add_test(NAME firmware.${t} COMMAND test_firmware_${t})
  endif()
endforeach()
# The STM32F4 port's hardware-free parts (USB requests, descriptors).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/stm32f4/CMakeLists.txt)
  add_subdirectory(stm32f4)
endif()
