# Template port: compiled and linked natively as a check that the core
# builds against nothing but the board/ headers and that the HAL contract is
# complete (a missing board function fails the link). Never run: its
# functions are empty templates for a new chip.
add_executable(ogm-fw-template ${OGM_FW_CORE_SOURCES} port.c main.c)
target_include_directories(ogm-fw-template PRIVATE ${OGM_FW_INCLUDE_DIR})
target_compile_definitions(ogm-fw-template PRIVATE ${OGM_FW_DEFINITIONS})
target_link_libraries(ogm-fw-template PRIVATE ogm_protocol m)
