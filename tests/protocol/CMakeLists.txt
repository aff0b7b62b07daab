# Protocol library tests: ctest names protocol.<module>.
foreach(t frame msg link)
  add_executable(test_protocol_${t} test_${t}.c)
  target_link_libraries(test_protocol_${t} PRIVATE ogm_protocol)
  add_test(NAME protocol.${t} COMMAND test_protocol_${t})
endforeach()

# Host and controller ends through a simulated lossy channel (virtual time):
# 100 000 commands each at 1 % and 10 % per impairment and direction.
add_executable(test_protocol_link_lossy test_link_lossy.c)
target_link_libraries(test_protocol_link_lossy PRIVATE ogm_protocol)
add_test(NAME protocol.link_lossy_1pct COMMAND test_protocol_link_lossy 1 100000)
add_test(NAME protocol.link_lossy_10pct COMMAND test_protocol_link_lossy 10 100000)
# A harsher channel, fewer commands: recovery from repeated timeouts.
add_test(NAME protocol.link_lossy_25pct COMMAND test_protocol_link_lossy 25 30000)

# docs/protocol.md's message and error tables are generated from the code:
# protocol.doc fails when they differ; `cmake --build BUILD --target
# protocol-doc` rewrites them.
add_executable(protodoc protodoc.c)
target_link_libraries(protodoc PRIVATE ogm_protocol)
add_test(NAME protocol.doc
         COMMAND protodoc --check ${PROJECT_SOURCE_DIR}/docs/protocol.md)
add_custom_target(protocol-doc
                  COMMAND protodoc --write ${PROJECT_SOURCE_DIR}/docs/protocol.md
                  COMMENT "Regenerating the tables of docs/protocol.md")
