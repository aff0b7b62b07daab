# HIL tests: plant, harness, camera model, samples, truth.

# Camera model, samples, sensor, truth (D2).
foreach(t camera sample sensor)
  add_executable(test_hil_${t} test_${t}.c)
  target_link_libraries(test_hil_${t} PRIVATE ogm_simcam_core)
endforeach()
add_executable(test_hil_truth test_truth.c)
target_link_libraries(test_hil_truth PRIVATE ogm_simcam ogm_host)
add_test(NAME hil.truth COMMAND test_hil_truth)
foreach(c stats dark saturation response determinism check)
  add_test(NAME hil.camera_sensor_${c} COMMAND test_hil_sensor ${c})
endforeach()
foreach(c white_flat truth_sum polarization stage speed args)
  add_test(NAME hil.camera_${c} COMMAND test_hil_camera ${c})
endforeach()
foreach(c names white components seed energy table2)
  add_test(NAME hil.sample_${c} COMMAND test_hil_sample ${c})
endforeach()

# Harness (D1): plant, fault script, trace, the rig with the real firmware,
# faults, the endpoint server, scenarios. Each test is seconds, also ASan.
foreach(t plant faultscript vcd rig faults endpoint)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.c)
    add_executable(test_hil_${t} test_${t}.c)
    target_link_libraries(test_hil_${t} PRIVATE ogm_hil)
  endif()
endforeach()
foreach(c count dir_setup stall_rate stall_accel hard_stop backlash switch
	  index_flag shutter polarizer)
  add_test(NAME hil.plant_${c} COMMAND test_hil_plant ${c})
endforeach()
