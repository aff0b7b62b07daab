# HIL tests: plant, harness, camera model, samples, truth.

# Camera model, samples, sensor, truth.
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
foreach(c names white components seed energy table2 paper_method)
  add_test(NAME hil.sample_${c} COMMAND test_hil_sample ${c})
endforeach()

# Harness: plant, fault script, trace, the rig with the real firmware,
# faults, the endpoint server, scenarios. Each test is seconds, also ASan.
foreach(t plant faultscript rig endpoint bench)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.c)
    add_executable(test_hil_${t} test_${t}.c)
    target_link_libraries(test_hil_${t} PRIVATE ogm_hil)
  endif()
endforeach()
foreach(c count dir_setup stall_rate stall_accel hard_stop backlash switch
	  index_flag shutter polarizer)
  add_test(NAME hil.plant_${c} COMMAND test_hil_plant ${c})
endforeach()
foreach(c parse errors schedule)
  add_test(NAME hil.faultscript_${c} COMMAND test_hil_faultscript ${c})
endforeach()
foreach(c home moves stall stall_fault vcd)
  add_test(NAME hil.rig_${c} COMMAND test_hil_rig ${c})
endforeach()
# A reduced measurement pass (36 directions x 6 exposures) in the suite;
# the full 648 x 6 pass: `test_hil_rig pass 648 64` (docs/hil.md).
add_test(NAME hil.rig_pass COMMAND test_hil_rig pass 36 32)
# Regression scenarios through `ogm-sim scenario` (one ctest each).
file(GLOB hil_scenarios ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/*.scn)
foreach(f ${hil_scenarios})
  get_filename_component(n ${f} NAME_WE)
  add_test(NAME hil.scenario_${n} COMMAND ogm-sim scenario -q ${f})
endforeach()
# The runner itself: failures are reported with file, line and reason.
add_test(NAME hil.scenario_reports_failure
	 COMMAND ogm-sim scenario -q ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/bad/wrong_state.scn)
set_tests_properties(hil.scenario_reports_failure PROPERTIES
	PASS_REGULAR_EXPRESSION "wrong_state.scn:3: status: state homing required")
add_test(NAME hil.scenario_reports_parse_error
	 COMMAND ogm-sim scenario -q ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/bad/syntax.scn)
set_tests_properties(hil.scenario_reports_parse_error PROPERTIES
	PASS_REGULAR_EXPRESSION "syntax.scn:3: fault: line 1: bad time unit 'parsec'")
foreach(c clock frame realtime)
  add_test(NAME hil.endpoint_${c} COMMAND test_hil_endpoint ${c})
endforeach()
add_test(NAME hil.bench_wiring COMMAND test_hil_bench)
# The ogm-sim command line.
add_test(NAME hil.cli_help COMMAND ogm-sim --help)
set_tests_properties(hil.cli_help PROPERTIES
	PASS_REGULAR_EXPRESSION "serve +run the rig.*scenario.*truth.*bench")
add_test(NAME hil.cli_version COMMAND ogm-sim --version)
set_tests_properties(hil.cli_version PROPERTIES
	PASS_REGULAR_EXPRESSION "^ogm-sim [0-9]+\\.[0-9]+\\.[0-9]+ \\(protocol 1, endpoint 1")
add_test(NAME hil.cli_unknown COMMAND ogm-sim frobnicate)
set_tests_properties(hil.cli_unknown PROPERTIES WILL_FAIL TRUE)
add_test(NAME hil.cli_serve_needs_sockets COMMAND ogm-sim serve)
set_tests_properties(hil.cli_serve_needs_sockets PROPERTIES
	PASS_REGULAR_EXPRESSION "--link and --socket are required")
add_test(NAME hil.cli_bad_sample COMMAND ogm-sim serve --link /tmp/x.l --socket /tmp/x.s --sample velvet)
set_tests_properties(hil.cli_bad_sample PROPERTIES
	PASS_REGULAR_EXPRESSION "unknown sample 'velvet'")
# A name from the user reaches the terminal encoded: an OSC sequence in a
# sample name shows as \x1b...\x07 and cannot retitle the window
add_test(NAME hil.cli_encoded COMMAND sh -c "$<TARGET_FILE:ogm-sim> serve --link /tmp/x.l --socket /tmp/x.s --sample \"$(printf 'v\\033]0;t\\007')\"")
set_tests_properties(hil.cli_encoded PROPERTIES
	PASS_REGULAR_EXPRESSION "unknown sample 'v\\\\x1b\\]0;t\\\\x07'")
add_test(NAME hil.cli_bad_faults COMMAND ogm-sim serve --link /tmp/x.l --socket /tmp/x.s
	 --faults ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/bad/syntax.scn)
set_tests_properties(hil.cli_bad_faults PROPERTIES
	PASS_REGULAR_EXPRESSION "syntax.scn: line 2: unknown action 'config'")
# A number option is its whole argument (atoi took "64x" as 64, "abc" as 0)
foreach(a "--size;64x" "--size;0" "--seed;1x" "--seed;-5")
  string(REPLACE ";" "_" n "${a}")
  string(REPLACE "--" "" n "${n}")
  add_test(NAME hil.cli_scenario_bad_${n} COMMAND ogm-sim scenario ${a}
	${CMAKE_CURRENT_SOURCE_DIR}/scenarios/home_move.scn)
  set_tests_properties(hil.cli_scenario_bad_${n} PROPERTIES
	PASS_REGULAR_EXPRESSION "ogm-sim scenario: bad --")
endforeach()
foreach(a "--size;64x64x" "--size;99999x2" "--stage;nan" "--light;nan,3")
  string(REPLACE ";" "_" n "${a}")
  string(REGEX REPLACE "[-,]" "" n "${n}")
  add_test(NAME hil.cli_truth_bad_${n} COMMAND ogm-sim truth ${a} -o
	${CMAKE_CURRENT_BINARY_DIR}/never)
  set_tests_properties(hil.cli_truth_bad_${n} PROPERTIES
	PASS_REGULAR_EXPRESSION "ogm-sim truth: bad --")
endforeach()
# Backlash (a plant option, not a fault): what the firmware does not see.
add_test(NAME hil.scenario_backlash_homing
	 COMMAND ogm-sim scenario -q --backlash 20
		 ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/backlash/homing.scn)
add_test(NAME hil.scenario_bounce_option
	 COMMAND ogm-sim scenario -q --bounce 2000:4
		 ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/home_move.scn)

# ogm-sim's UVC camera over its USB/IP wire, driven by a Python USB/IP
# client (our code on both ends; the kernel's uvcvideo is the VM tier's).
add_test(NAME hil.uvc_usbip
	 COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/uvc_usbip.py
	         $<TARGET_FILE:ogm-sim> $<TARGET_FILE:ogm>)
set_tests_properties(hil.uvc_usbip PROPERTIES TIMEOUT 60)
# ogm-sim's PTP camera over USB on the same wire (our code on both ends;
# libgphoto2 over the kernel's vhci_hcd is the VM tier's).
add_test(NAME hil.ptp_usbip
	 COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/ptp_usbip.py
	         $<TARGET_FILE:ogm-sim> $<TARGET_FILE:ogm>)
set_tests_properties(hil.ptp_usbip PROPERTIES TIMEOUT 60)
