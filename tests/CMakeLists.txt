# Tests mirror the tree: tests/<part>/test_<module>.c. Each part's folder
# registers its own ctest tests; tests/fuzz builds only with OGM_FUZZ.
foreach(part protocol firmware common hil host bench vm layout packaging)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
if(OGM_FUZZ)
  add_subdirectory(fuzz)
endif()
