# Tests of ogm_common, the library both programs link.
foreach(t digest number outdir text)
  add_executable(test_common_${t} test_${t}.c)
  target_link_libraries(test_common_${t} PRIVATE ogm_common)
  add_test(NAME common.${t} COMMAND test_common_${t})
endforeach()
