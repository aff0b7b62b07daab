# The simulator port: the unchanged core plus sim_port.c, as a library the
# HIL harness (hil/) and the firmware tests link. Only sim_port.h is public;
# the core's own headers stay private to it (tests add them explicitly).
add_library(ogm_fw_sim STATIC ${OGM_FW_CORE_SOURCES} sim_port.c)
target_include_directories(ogm_fw_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
				      PRIVATE ${OGM_FW_INCLUDE_DIR})
target_compile_definitions(ogm_fw_sim PRIVATE ${OGM_FW_DEFINITIONS})
target_link_libraries(ogm_fw_sim PUBLIC ogm_protocol m)
