# ogm: the host program. C11; C++17 only inside the libcamera and OpenCV
# adapters, each behind a small C header.
find_package(PkgConfig REQUIRED)

configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/version.h @ONLY)

# Everything but main.c is a static library, so tests link the real code.
add_library(ogm_host STATIC
	log.c
	clock.c simlink.c transport.c transport_serial.c transport_sock.c
	transport_usb.c yamldoc.c rig.c ctrl.c session.c rigcmd.c
	plan.c capture.c demo.c
	exr.c manifest.c dataset.c readpool.c separate.c outdir.c errmsg.c path.c
	evaluate.c analyze.c plot.c report.c
	camera.c camera_v4l2.c camera_sim.c camera_libcamera.cpp hdr.c normalize.c response.c hdrcmd.c
)
target_include_directories(ogm_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
	${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(ogm_host PUBLIC ogm_protocol m)
# EXR I/O (exr.c): OpenEXR 3.1 core C API.
pkg_check_modules(OPENEXR REQUIRED IMPORTED_TARGET OpenEXR)
target_link_libraries(ogm_host PUBLIC PkgConfig::OPENEXR)
# manifest.json / summary.json (manifest.c): jansson; SHA-256: OpenSSL.
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(LIBCRYPTO REQUIRED IMPORTED_TARGET libcrypto)
target_link_libraries(ogm_host PUBLIC PkgConfig::JANSSON PkgConfig::LIBCRYPTO)
# readpool.c, separate.c: decoder and writer threads.
find_package(Threads REQUIRED)
target_link_libraries(ogm_host PUBLIC Threads::Threads)
# plot.c: figures and PNG output with Cairo.
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo fontconfig)
target_link_libraries(ogm_host PUBLIC PkgConfig::CAIRO)

add_executable(ogm main.c)
target_link_libraries(ogm PRIVATE ogm_host)
# Controller link (E): libusb for the vendor bulk interface; rig config and
# plan files via libyaml; hil/sim_endpoint.h included as "hil/...".
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
target_link_libraries(ogm_host PUBLIC PkgConfig::LIBUSB PkgConfig::YAML)
target_include_directories(ogm_host PUBLIC ${CMAKE_SOURCE_DIR})
# Cameras and HDR (F): libcamera behind camera_libcamera.h. OpenCV only
# in ogm_cvmerge (MergeDebevec, the comparison for tests and bench/);
# Debian ships no opencv4.pc without libopencv-dev, so find it directly.
pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
target_link_libraries(ogm_host PUBLIC PkgConfig::LIBCAMERA)
find_path(OPENCV_INCLUDE opencv2/photo.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(OPENCV_CORE opencv_core REQUIRED)
find_library(OPENCV_IMGPROC opencv_imgproc REQUIRED)
find_library(OPENCV_PHOTO opencv_photo REQUIRED)
add_library(ogm_cvmerge STATIC cv_merge.cpp)
target_include_directories(ogm_cvmerge PRIVATE ${OPENCV_INCLUDE})
target_link_libraries(ogm_cvmerge PUBLIC ogm_host ${OPENCV_PHOTO}
	${OPENCV_IMGPROC} ${OPENCV_CORE})
