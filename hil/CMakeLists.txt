# ogm-sim: the HIL harness. (Filled by the HIL work.)

# Camera model, samples with known truth, sensor, `ogm-sim truth` (D2):
# pure functions, no sockets; truth.c writes EXR through host/exr.h.
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
add_library(ogm_simcam STATIC sample.c sensor.c simcam.c truth.c)
target_include_directories(ogm_simcam PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ogm_simcam PUBLIC ogm_protocol m
	PRIVATE ogm_host PkgConfig::JANSSON)
