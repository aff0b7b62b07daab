# Host tests: one executable per module, test_<module>.c, ctest name
# host.<module>. Each helper adds its own lines.

# G: EXR I/O, dataset formats, separation, evaluation, analysis, report.
foreach(t exr manifest dataset)
  add_executable(test_${t} test_${t}.c)
  target_link_libraries(test_${t} PRIVATE ogm_host)
  add_test(NAME host.${t} COMMAND test_${t})
endforeach()
