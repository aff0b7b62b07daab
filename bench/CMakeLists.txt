# bench/: the benchmark tools bench/run drives (docs/performance.md).
# Added from tests/bench/CMakeLists.txt, so every build that has the tests
# has the tools and the bench.smoke test can run them.
add_executable(bench_gen gen.c)
target_link_libraries(bench_gen PRIVATE ogm_simcam_core ogm_host m)
add_executable(bench_decode decode.c)
target_link_libraries(bench_decode PRIVATE ogm_host)
add_executable(bench_sepref sepref.c)
target_link_libraries(bench_sepref PRIVATE ogm_host m)
add_executable(bench_merge merge.c)
target_link_libraries(bench_merge PRIVATE ogm_simcam_core ogm_cvmerge m)
add_executable(bench_acq acq.c)
target_link_libraries(bench_acq PRIVATE ogm_host m)
add_executable(bench_rusage rusage.c)
add_executable(bench_encode encode.c)
target_link_libraries(bench_encode PRIVATE ogm_host)
add_executable(bench_filecost filecost.c)
target_link_libraries(bench_filecost PRIVATE ogm_host)
