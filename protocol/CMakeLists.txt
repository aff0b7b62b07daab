# The wire protocol library: freestanding C (no heap, no stdio), linked
# unchanged into the firmware, the host and the HIL harness.
add_library(ogm_protocol STATIC ogm_err.c ogm_frame.c ogm_msg.c ogm_link.c)
target_include_directories(ogm_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
