# Benchmark tools (bench/) and the smoke test that runs bench/run --quick.
add_subdirectory(${CMAKE_SOURCE_DIR}/bench ${CMAKE_BINARY_DIR}/bench-tools)
