# Benchmark tools (bench/) and the smoke test that runs bench/run --quick
# on this build's tools, so the benchmark cannot rot.
add_subdirectory(${CMAKE_SOURCE_DIR}/bench ${CMAKE_BINARY_DIR}/bench-tools)
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME bench.smoke
	COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/smoke.py
		${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/smoke)
set_tests_properties(bench.smoke PROPERTIES TIMEOUT 300 COST 21)
