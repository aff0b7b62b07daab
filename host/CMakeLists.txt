# ogm: the host program. C11; C++17 only inside the libcamera and OpenCV
# adapters, each behind a small C header. One folder per concern
# (docs/architecture.md); headers are included from the host/ root as
# "folder/name.h".
find_package(PkgConfig REQUIRED)

# Everything but cli/main.c is a static library, so tests link the real code.
add_library(ogm_host STATIC
	util/log.c util/path.c
	link/clock.c link/simlink.c link/transport.c link/transport_fd.c
	link/transport_serial.c link/transport_sock.c link/transport_usb.c
	link/ctrl.c link/session.c link/rigmove.c
	rig/yamldoc.c rig/rig.c rig/plan.c
	camera/camera.c camera/pixfmt.c camera/camera_v4l2.c camera/v4l2ctl.c
	camera/camera_sim.c
	camera/camera_libcamera.cpp camera/camera_genicam.c camera/rawdecode.c
	camera/camera_gphoto2.c
	radiometry/hdr.c radiometry/normalize.c radiometry/response.c
	radiometry/rawfile.c radiometry/hdrfile.c radiometry/characterize.c
	radiometry/profile.c radiometry/colour.c radiometry/bracketfile.c
	radiometry/fpnmap.c
	files/manifest.c files/dataset.c files/readpool.c files/lock.c
	acquire/capture.c acquire/claim.c acquire/dark.c acquire/bracket.c
	acquire/reflectance.c acquire/expose.c acquire/journal.c acquire/store.c
	acquire/devcheck.c acquire/calib.c
	cli/cmd_capture.c cli/cmd_remerge.c
	process/separate.c process/sepmath.c process/envelope.c process/evaluate.c process/analyze.c process/plot.c
	process/report.c process/report_data.c process/report_images.c
	process/remerge.c
	${CMAKE_CURRENT_BINARY_DIR}/report_assets.c
	cli/cmd_rig.c cli/cmd_camera.c cli/cmd_args.c cli/cmd_merge.c cli/cmd_normalize.c
	cli/cmd_calibrate.c cli/cmd_characterize.c cli/demo.c cli/cmd_demo.c cli/cmd_separate.c
	cli/cmd_evaluate.c cli/cmd_analyze.c cli/cmd_report.c cli/cmd_verify.c
)
target_include_directories(ogm_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# process/report.c: the page's script and style sheet (process/report/),
# compiled in so `ogm report` needs no files beside the binary.
set(OGM_REPORT_ASSETS ${CMAKE_CURRENT_SOURCE_DIR}/process/report/report.js
	${CMAKE_CURRENT_SOURCE_DIR}/process/report/report.css)
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/report_assets.c
	COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/report_assets.c
		-DPREFIX=report_assets "-DFILES=${OGM_REPORT_ASSETS}"
		-P ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
	DEPENDS ${OGM_REPORT_ASSETS} ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
	COMMENT "embedding the report's script and style sheet" VERBATIM)
target_link_libraries(ogm_host PUBLIC ogm_common ogm_protocol m)
# manifest.json / summary.json (files/manifest.c): jansson.
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
target_link_libraries(ogm_host PUBLIC PkgConfig::JANSSON)
# files/readpool.c, process/separate.c: decoder and writer threads.
find_package(Threads REQUIRED)
target_link_libraries(ogm_host PUBLIC Threads::Threads)
# process/separate.c: its per-pixel loops select between candidates
# (branch-free); without trapping math the compiler may evaluate the
# comparisons of every lane and vectorise them. No value changes (no
# reassociation, no contraction): the floating-point exception flags,
# which nothing reads, are all it gives up.
set_source_files_properties(process/separate.c PROPERTIES
	COMPILE_OPTIONS -fno-trapping-math)
# process/plot.c: figures and PNG output with Cairo.
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo fontconfig)
target_link_libraries(ogm_host PUBLIC PkgConfig::CAIRO)
# Controller link: libusb for the vendor bulk interface; rig config and
# plan files via libyaml.
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
target_link_libraries(ogm_host PUBLIC PkgConfig::LIBUSB PkgConfig::YAML)
# Cameras: libcamera behind camera/camera_libcamera.h.
pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
target_link_libraries(ogm_host PUBLIC PkgConfig::LIBCAMERA)
# GigE Vision / USB3 Vision cameras: Aravis behind camera/camera_genicam.c.
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
target_link_libraries(ogm_host PUBLIC PkgConfig::ARAVIS)
# DSLR/mirrorless: libgphoto2 (PTP over USB or PTP/IP), RAW files via LibRaw.
pkg_check_modules(GPHOTO2 REQUIRED IMPORTED_TARGET libgphoto2)
pkg_check_modules(LIBRAW REQUIRED IMPORTED_TARGET libraw)
pkg_check_modules(LIBJPEG REQUIRED IMPORTED_TARGET libjpeg) # JPEG-only cameras
target_link_libraries(ogm_host PUBLIC PkgConfig::GPHOTO2 PkgConfig::LIBRAW
	PkgConfig::LIBJPEG)

add_executable(ogm cli/main.c)
target_link_libraries(ogm PRIVATE ogm_host)

# OpenCV only in ogm_cvmerge (MergeDebevec, the comparison for tests and
# bench/); Debian ships no opencv4.pc without libopencv-dev, so find it
# directly.
find_path(OPENCV_INCLUDE opencv2/photo.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(OPENCV_CORE opencv_core REQUIRED)
find_library(OPENCV_IMGPROC opencv_imgproc REQUIRED)
find_library(OPENCV_PHOTO opencv_photo REQUIRED)
add_library(ogm_cvmerge STATIC radiometry/cv_merge.cpp)
target_include_directories(ogm_cvmerge PRIVATE ${OPENCV_INCLUDE})
target_link_libraries(ogm_cvmerge PUBLIC ogm_host ${OPENCV_PHOTO}
	${OPENCV_IMGPROC} ${OPENCV_CORE})
