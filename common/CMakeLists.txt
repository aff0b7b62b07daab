# ogm_common: the one library both programs link (ogm and ogm-sim), besides
# protocol/. EXR I/O, file checksums, the error-message helper, output directories, text
# encoding (terminal, HTML, JSON), the one number parser, the version header and the sim endpoint's
# wire format (header only). Nothing here includes host/ or hil/ headers.
find_package(PkgConfig REQUIRED)

# "common/version.h", from the build tree.
configure_file(version.h.in ${CMAKE_BINARY_DIR}/common/version.h @ONLY)

add_library(ogm_common STATIC colorchecker.c digest.c exr.c errmsg.c number.c
	outdir.c text.c)
# Included as "common/NAME.h" from the source root.
target_include_directories(ogm_common PUBLIC ${CMAKE_SOURCE_DIR}
	${CMAKE_BINARY_DIR})
target_link_libraries(ogm_common PUBLIC ogm_protocol m)
# exr.c: the OpenEXR 3.1 core C API.
pkg_check_modules(OPENEXR REQUIRED IMPORTED_TARGET OpenEXR)
target_link_libraries(ogm_common PUBLIC PkgConfig::OPENEXR)
# digest.c: SHA-256 from OpenSSL's libcrypto.
pkg_check_modules(LIBCRYPTO REQUIRED IMPORTED_TARGET libcrypto)
target_link_libraries(ogm_common PUBLIC PkgConfig::LIBCRYPTO)
