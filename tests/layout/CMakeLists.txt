# The layout rules (docs/architecture.md): no call circles between files,
# ogm-sim independent of ogm's library, and the source checks of the format
# stage shown to fail on a violation. All of them read the real build or a
# copy of the real tree; nothing is mocked.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME layout.calls
	 COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check-calls.py
		 ${PROJECT_BINARY_DIR})
add_test(NAME layout.ogm_sim_links
	 COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ogm_sim_links.sh
		 $<TARGET_FILE:ogm-sim> $<TARGET_FILE:ogm_host>
		 $<TARGET_FILE:ogm_common> $<TARGET_FILE:ogm_fw_sim>)
add_test(NAME layout.checks_fail
	 COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/checks_fail.sh
		 ${PROJECT_SOURCE_DIR})
set_tests_properties(layout.calls layout.ogm_sim_links layout.checks_fail
		     PROPERTIES LABELS layout)
# Long ones first (COST, about their seconds; tests/host/CMakeLists.txt says why).
set_tests_properties(layout.calls PROPERTIES COST 13)
set_tests_properties(layout.checks_fail PROPERTIES COST 10)
