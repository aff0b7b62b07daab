# HIL tests: plant, harness, camera model, samples, truth.

# Camera model, samples, sensor, truth (D2).
foreach(t camera sample sensor truth)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.c)
    add_executable(test_hil_${t} test_${t}.c)
    target_link_libraries(test_hil_${t} PRIVATE ogm_simcam ogm_host)
  endif()
endforeach()
foreach(c stats dark saturation response determinism check)
  add_test(NAME hil.camera_sensor_${c} COMMAND test_hil_sensor ${c})
endforeach()
foreach(c white_flat truth_sum polarization stage speed args)
  add_test(NAME hil.camera_${c} COMMAND test_hil_camera ${c})
endforeach()
