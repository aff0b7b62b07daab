# The install rules, the .deb and the bash completion (packaging/), used as a
# user would: installed into a scratch root and run from there.
add_test(NAME packaging.install
	 COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install.sh ${CMAKE_BINARY_DIR}
	         ${CMAKE_SOURCE_DIR})
set_tests_properties(packaging.install PROPERTIES TIMEOUT 600 COST 16)
add_test(NAME packaging.completion
	 COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/completion.sh
	         ${CMAKE_SOURCE_DIR}/packaging/ogm.bash $<TARGET_FILE:ogm>
	         $<TARGET_FILE:ogm-sim>)
