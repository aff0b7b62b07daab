# ogm-sim: the HIL harness. It links protocol/, common/ and the firmware
# core, never ogm_host (tests/hil checks the binary with ldd).

# Camera model, samples with known truth, sensor, `ogm-sim truth`:
# pure functions, no sockets; truth.c writes EXR through common/exr.h.
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
# ogm_simcam_core needs no host code; ogm_simcam adds the truth writer.
add_library(ogm_simcam_core STATIC sample.c sensor.c simcam.c)
target_include_directories(ogm_simcam_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ogm_simcam_core PUBLIC ogm_protocol ogm_common m)
add_library(ogm_simcam STATIC truth.c)
target_link_libraries(ogm_simcam PUBLIC ogm_simcam_core
	PRIVATE ogm_common PkgConfig::JANSSON)

# Bayer DNG writer (libtiff): the simulated DSLR's files, and the RAW
# decoder's test images.
pkg_check_modules(LIBTIFF REQUIRED IMPORTED_TARGET libtiff-4)
add_library(ogm_dng STATIC dng.c)
target_include_directories(ogm_dng PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ogm_dng PUBLIC ogm_common ogm_protocol
	PRIVATE PkgConfig::LIBTIFF)

# The harness: plant, camera device, fault injection, trace, the rig
# in one process (simrig), its socket server, the in-process host and the
# scenario runner. The firmware core comes in unchanged as ogm_fw_sim.
# benchpins.c is the same plant on real GPIO lines (libgpiod v2).
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod>=2)
find_package(Threads REQUIRED) # usb_gadget.c bridges FunctionFS with threads
add_library(ogm_hil STATIC plant.c vcd.c faultscript.c camctl.c simrig.c
	serve.c simhost.c scenario.c benchpins.c usb_gadget.c gvcam.c ptpcam.c ptpip.c ptpusb.c
	rxbuf.c
	usbip.c uvcdev.c)
# The firmware root only for "board/pins.h" (and sim_port.h's use of it):
# as -iquote, so its sched.h cannot shadow <sched.h> (pthread.h).
target_include_directories(ogm_hil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(ogm_hil PUBLIC -iquote ${OGM_FW_INCLUDE_DIR})
pkg_check_modules(LIBJPEG REQUIRED IMPORTED_TARGET libjpeg) # ptpcam.c
target_link_libraries(ogm_hil PUBLIC ogm_fw_sim ogm_simcam ogm_protocol
	ogm_common m PRIVATE PkgConfig::GPIOD Threads::Threads ogm_dng
	PkgConfig::LIBJPEG)
# gvcam.c: Aravis' headers only; the library is dlopen'ed at run time so
# ogm-sim links no camera library (nor the libusb Aravis brings).
pkg_check_modules(ARAVIS REQUIRED aravis-0.8)
target_include_directories(ogm_hil SYSTEM PRIVATE ${ARAVIS_INCLUDE_DIRS})
target_link_libraries(ogm_hil PRIVATE ${CMAKE_DL_LIBS})

add_executable(ogm-sim main.c)
target_link_libraries(ogm-sim PRIVATE ogm_hil)
