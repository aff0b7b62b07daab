# libFuzzer targets (OGM_FUZZ=ON, clang: the `fuzz` preset). Every target is
# <build>/bin/fuzz_<name>; tests/fuzz/run.sh BUILD_DIR SECONDS runs them all
# with their seed corpus tests/fuzz/corpus/fuzz_<name>/.
#
# To add a target:  ogm_add_fuzzer(fuzz_x SOURCES fuzz_x.c [LIBS lib...])
# Code under test must be compiled with OGM_FUZZ_LIB_FLAGS (coverage
# instrumentation + sanitizers) to be fuzzed effectively; the protocol
# library is provided that way as ogm_protocol_fuzz.
if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "OGM_FUZZ needs clang (use the fuzz preset)")
endif()

set(OGM_FUZZ_SAN -fsanitize=address,undefined -fno-sanitize-recover=all
		 -fno-omit-frame-pointer)
set(OGM_FUZZ_LIB_FLAGS -fsanitize=fuzzer-no-link ${OGM_FUZZ_SAN})

add_library(ogm_protocol_fuzz STATIC
	    ${PROJECT_SOURCE_DIR}/protocol/ogm_err.c
	    ${PROJECT_SOURCE_DIR}/protocol/ogm_frame.c
	    ${PROJECT_SOURCE_DIR}/protocol/ogm_msg.c
	    ${PROJECT_SOURCE_DIR}/protocol/ogm_link.c)
target_include_directories(ogm_protocol_fuzz PUBLIC ${PROJECT_SOURCE_DIR}/protocol)
target_compile_options(ogm_protocol_fuzz PRIVATE ${OGM_FUZZ_LIB_FLAGS})

# `fuzz-all` builds every target and only them, so the fuzz stage does not
# depend on the rest of the tree compiling under clang.
add_custom_target(fuzz-all)

function(ogm_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  add_dependencies(fuzz-all ${name})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${OGM_FUZZ_SAN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${OGM_FUZZ_SAN})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
endfunction()

ogm_add_fuzzer(fuzz_frame SOURCES fuzz_frame.c LIBS ogm_protocol_fuzz)
ogm_add_fuzzer(fuzz_msg SOURCES fuzz_msg.c LIBS ogm_protocol_fuzz)
ogm_add_fuzzer(fuzz_link SOURCES fuzz_link.c LIBS ogm_protocol_fuzz)

# The seed corpus of the protocol targets is committed (corpus/fuzz_*/);
# `cmake --build build-fuzz --target fuzz-corpus` regenerates it.
add_executable(fuzz_mkcorpus_protocol mkcorpus.c)
target_link_libraries(fuzz_mkcorpus_protocol PRIVATE ogm_protocol)
set_target_properties(fuzz_mkcorpus_protocol PROPERTIES
		      RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
add_custom_target(fuzz-corpus
		  COMMAND fuzz_mkcorpus_protocol ${CMAKE_CURRENT_SOURCE_DIR}/corpus
		  COMMENT "Regenerating the protocol fuzz seed corpus")

# The directions.csv and manifest.json readers (host/files/dataset.c,
# host/files/manifest.c), instrumented like the protocol library.
find_package(PkgConfig REQUIRED)
pkg_check_modules(FUZZ_JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(FUZZ_LIBCRYPTO REQUIRED IMPORTED_TARGET libcrypto)
add_library(ogm_formats_fuzz STATIC
	    ${PROJECT_SOURCE_DIR}/protocol/ogm_err.c
	    ${PROJECT_SOURCE_DIR}/host/files/dataset.c
	    ${PROJECT_SOURCE_DIR}/host/files/manifest.c
	    ${PROJECT_SOURCE_DIR}/common/digest.c
	    ${PROJECT_SOURCE_DIR}/common/outdir.c
	    ${PROJECT_SOURCE_DIR}/common/errmsg.c
	    ${PROJECT_SOURCE_DIR}/common/number.c
	    ${PROJECT_SOURCE_DIR}/common/text.c)
target_include_directories(ogm_formats_fuzz PUBLIC ${PROJECT_SOURCE_DIR}/host
			   ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}
			   ${PROJECT_SOURCE_DIR}/protocol)
target_compile_options(ogm_formats_fuzz PRIVATE ${OGM_FUZZ_LIB_FLAGS})
target_link_libraries(ogm_formats_fuzz PUBLIC PkgConfig::FUZZ_JANSSON
		      PkgConfig::FUZZ_LIBCRYPTO m)
ogm_add_fuzzer(fuzz_csv SOURCES fuzz_csv.c LIBS ogm_formats_fuzz)
ogm_add_fuzzer(fuzz_manifest SOURCES fuzz_manifest.c LIBS ogm_formats_fuzz)

# ogm-sim's endpoint decoders (header-only) and fault-script parser.
add_library(ogm_simep_fuzz STATIC ${PROJECT_SOURCE_DIR}/hil/faultscript.c
	    ${PROJECT_SOURCE_DIR}/common/number.c)
target_include_directories(ogm_simep_fuzz PUBLIC ${PROJECT_SOURCE_DIR}/hil
			   ${PROJECT_SOURCE_DIR})
target_compile_options(ogm_simep_fuzz PRIVATE ${OGM_FUZZ_LIB_FLAGS})
target_link_libraries(ogm_simep_fuzz PUBLIC ogm_protocol_fuzz m)
ogm_add_fuzzer(fuzz_simep SOURCES fuzz_simep.c LIBS ogm_simep_fuzz)

# The plan and rig-file parser (host/rig/), instrumented, with libyaml.
pkg_check_modules(FUZZ_YAML REQUIRED IMPORTED_TARGET yaml-0.1)
add_library(ogm_plan_fuzz STATIC
	    ${PROJECT_SOURCE_DIR}/host/rig/yamldoc.c
	    ${PROJECT_SOURCE_DIR}/host/rig/plan.c
	    ${PROJECT_SOURCE_DIR}/host/rig/rig.c
	    ${PROJECT_SOURCE_DIR}/host/util/log.c
	    ${PROJECT_SOURCE_DIR}/common/number.c
	    ${PROJECT_SOURCE_DIR}/common/text.c)
target_include_directories(ogm_plan_fuzz PUBLIC ${PROJECT_SOURCE_DIR}/host
			   ${PROJECT_SOURCE_DIR})
target_compile_options(ogm_plan_fuzz PRIVATE ${OGM_FUZZ_LIB_FLAGS})
target_link_libraries(ogm_plan_fuzz PUBLIC ogm_protocol_fuzz PkgConfig::FUZZ_YAML m)
ogm_add_fuzzer(fuzz_plan SOURCES fuzz_plan.c LIBS ogm_plan_fuzz)

# ogm-sim's rig behind its endpoint (the firmware core on its sim port, the
# plant, the camera, the fault script), instrumented in this build only.
foreach(lib ogm_hil ogm_fw_sim ogm_simcam_core ogm_simcam ogm_common)
  target_compile_options(${lib} PRIVATE ${OGM_FUZZ_LIB_FLAGS})
endforeach()
ogm_add_fuzzer(fuzz_simrig SOURCES fuzz_simrig.c LIBS ogm_hil)
