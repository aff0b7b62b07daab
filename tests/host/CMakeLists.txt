# Host tests: one executable per module, test_<module>.c, ctest name
# host.<module>. Each helper adds its own lines.

# G: EXR I/O, dataset formats, separation, evaluation, analysis, report;
# and log.c (messages above the progress bar).
foreach(t exr manifest dataset log lock)
  add_executable(test_${t} test_${t}.c)
  target_link_libraries(test_${t} PRIVATE ogm_host)
  add_test(NAME host.${t} COMMAND test_${t})
endforeach()

# Cameras, HDR merge, response recovery, white normalization.
add_library(hdr_synth STATIC hdr_synth.c)
target_link_libraries(hdr_synth PUBLIC ogm_host)
add_executable(test_hdr test_hdr.c)
target_link_libraries(test_hdr PRIVATE hdr_synth ogm_cvmerge ogm_simcam_core)
foreach(sub accuracy saturation snr args opencv sim_sensor)
  add_test(NAME host.hdr_${sub} COMMAND test_hdr ${sub})
endforeach()
add_executable(test_normalize test_normalize.c)
target_link_libraries(test_normalize PRIVATE ogm_host)
add_test(NAME host.normalize COMMAND test_normalize)
add_executable(test_camera_v4l2 test_camera_v4l2.c)
target_link_libraries(test_camera_v4l2 PRIVATE ogm_host)
target_compile_definitions(test_camera_v4l2 PRIVATE
	LIBCAMERA_VERSION_STR="${LIBCAMERA_VERSION}")
add_test(NAME host.camera_v4l2 COMMAND test_camera_v4l2)
# camera_list() opens every GigE Vision camera it finds: host.genicam_*'s
# too where they cannot have a network namespace of their own
set_tests_properties(host.camera_v4l2 PROPERTIES RESOURCE_LOCK gvcp)
add_executable(test_camera_pixfmt test_camera_pixfmt.c)
target_link_libraries(test_camera_pixfmt PRIVATE ogm_host)
add_test(NAME host.camera_pixfmt COMMAND test_camera_pixfmt)
add_executable(test_response test_response.c)
target_link_libraries(test_response PRIVATE hdr_synth)
add_test(NAME host.response COMMAND test_response)
# HDR merge micro-benchmark (bench_hdr [SIZE [RUNS]]); the test runs it
# small so it cannot rot.
add_executable(bench_hdr bench_hdr.c)
target_link_libraries(bench_hdr PRIVATE hdr_synth ogm_cvmerge)
add_test(NAME host.hdr_bench COMMAND bench_hdr 128 3)
# G: `ogm separate` vs an in-test reference, edge cases, bad input.
add_executable(test_separate test_separate.c)
target_link_libraries(test_separate PRIVATE ogm_host)
add_test(NAME host.separate_reference COMMAND test_separate reference)
add_test(NAME host.separate_identity COMMAND test_separate identity)
add_test(NAME host.separate_edge COMMAND test_separate edge)
add_test(NAME host.separate_median COMMAND test_separate median)
add_test(NAME host.separate_bad COMMAND test_separate bad $<TARGET_FILE:ogm>)
# The envelope's sort of a pixel's totals on adversarial value sets (and
# a generator of import data holding them, for timing).
add_executable(test_envelope test_envelope.c)
target_link_libraries(test_envelope PRIVATE ogm_host)
add_test(NAME host.envelope_sort COMMAND test_envelope sort $<TARGET_FILE:ogm>)
add_test(NAME host.envelope_axis COMMAND test_envelope axis)

# E: plan files, rig geometry and ordering (pure functions).
add_executable(test_plan test_plan.c)
target_link_libraries(test_plan PRIVATE ogm_host)
add_test(NAME host.plan COMMAND test_plan)
add_executable(test_hdrcmd test_hdrcmd.c)
target_link_libraries(test_hdrcmd PRIVATE hdr_synth)
add_test(NAME host.hdr_cli COMMAND test_hdrcmd)
# The sim camera against a real `ogm-sim serve`.
add_executable(test_camera_sim test_camera_sim.c)
target_link_libraries(test_camera_sim PRIVATE ogm_cvmerge ogm_simcam_core)
add_test(NAME host.camera_sim COMMAND test_camera_sim $<TARGET_FILE:ogm-sim>)
add_test(NAME host.hdr_sim COMMAND test_camera_sim $<TARGET_FILE:ogm-sim> hdr)
add_test(NAME host.response_sim
	COMMAND test_camera_sim $<TARGET_FILE:ogm-sim> response)
# G: the pipeline on the simulator's samples with known truth
# (hil/sample.h, ogm-sim truth): errors, the paper's findings, dichromatic
# vs min-RGB, evaluate, analyze, and the report in headless Chromium.
add_executable(test_pipeline test_pipeline.c)
target_link_libraries(test_pipeline PRIVATE ogm_host ogm_simcam)
add_test(NAME host.separate_sim COMMAND test_pipeline sim)
add_test(NAME host.evaluate COMMAND test_pipeline evaluate)
add_test(NAME host.analyze COMMAND test_pipeline analyze)
# The report in a real browser: Debian's chromium-driver and
# python3-selenium (scripts/deps.sh test); screenshots in the build tree.
add_test(NAME host.report_browser
         COMMAND test_pipeline report /usr/bin/python3
                 ${CMAKE_CURRENT_SOURCE_DIR}/report_browser.py
                 $<TARGET_FILE:ogm> ${CMAKE_BINARY_DIR}/test-artifacts/report)
# The controller handle against a fake controller and ogm-sim.
add_executable(test_ctrl test_ctrl.c)
target_link_libraries(test_ctrl PRIVATE ogm_host)
add_test(NAME host.ctrl COMMAND test_ctrl $<TARGET_FILE:ogm-sim>)
# E: `ogm capture` end to end against ogm-sim: the default plan in virtual
# time, resume after kill -9, every injected fault, bad input.
add_executable(test_capture test_capture.c)
target_link_libraries(test_capture PRIVATE ogm_host)
foreach(mode default resume faults bad adaptive)
  add_test(NAME host.capture_${mode}
           COMMAND test_capture ${mode} $<TARGET_FILE:ogm-sim> $<TARGET_FILE:ogm>)
  # a hang is a failure, not a stuck run
  set_tests_properties(host.capture_${mode} PROPERTIES TIMEOUT 600)
endforeach()
# A measurement is never lost or silently wrong: the output directory, one
# writer per dataset, resume repairing damage, leftovers, text and sizes.
foreach(mode outdir lock repair leftovers text)
  add_test(NAME host.capture_${mode}
           COMMAND test_capture ${mode} $<TARGET_FILE:ogm-sim> $<TARGET_FILE:ogm>)
  set_tests_properties(host.capture_${mode} PROPERTIES TIMEOUT 600
                       LABELS adversarial)
endforeach()
set_tests_properties(host.ctrl PROPERTIES TIMEOUT 120)
# G: separate vs pure decode benchmark (tests/host/bench_separate.sh runs
# the full 648 x 256 x 256 case); the test runs it tiny so it cannot rot.
add_executable(bench_separate bench_separate.c)
target_link_libraries(bench_separate PRIVATE ogm_host)
add_test(NAME host.separate_bench
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bench_separate.sh
                 ${CMAKE_BINARY_DIR} 32 16 20)
# E: `ogm demo`, the README's first command, end to end at a small size.
# (a fresh output directory each run: the demo never overwrites a dataset)
add_test(NAME host.demo
         COMMAND sh -c "rm -rf demo-test && exec \"$0\" demo --roi 16 -o demo-test"
                 $<TARGET_FILE:ogm>
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(host.demo PROPERTIES TIMEOUT 900)
# Metadata is exact under every link fault ogm-sim injects: small captures
# under loss, corruption, duplication, controller resets, host silence and
# link drops at two rates and three seeds each, resumed until complete;
# every manifest entry against the plan and ogm-sim's --trigger-log.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME host.capture_metadata
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/capture_metadata.py
                 $<TARGET_FILE:ogm-sim> $<TARGET_FILE:ogm>)
set_tests_properties(host.capture_metadata PROPERTIES LABELS adversarial
                     TIMEOUT 300)

# Every command under misuse (tests/host/adversarial.py): the real ogm as a
# black box, also on a real full filesystem (a tmpfs through unshare).
add_test(NAME host.adversarial
	 COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/adversarial.py
		 $<TARGET_FILE:ogm> $<TARGET_FILE:bench_gen>)
set_tests_properties(host.adversarial PROPERTIES LABELS adversarial)
# EMVA 1288 characterization, camera profiles, the chart's colour matrix,
# against the simulator's sensor and colour truth.
add_executable(test_characterize test_characterize.c)
target_link_libraries(test_characterize PRIVATE ogm_host ogm_simcam_core)
foreach(sub sets chart profile deltae merge response8 maps)
  add_test(NAME host.characterize_${sub} COMMAND test_characterize ${sub})
endforeach()

add_test(NAME host.camera_controls
	 COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/camera_controls.py
	         $<TARGET_FILE:ogm> $<TARGET_FILE:ogm-sim>)

# ogm characterize end to end against ogm-sim serve (--camera-truth), and
# the profile it writes used by a capture (copied, recorded, verified).
add_test(NAME host.characterize_sim
	 COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/characterize_sim.py
	         $<TARGET_FILE:ogm-sim> $<TARGET_FILE:ogm>)

# The genicam backend against Aravis' own GigE Vision camera
# (arv-fake-gv-camera-0.8 and ogm-sim --gige): peers on GVCP port 3956.
# One entry per group of subtests, so that they run side by side: each
# runs in a network namespace of its own (genicam.py), where no other
# test's Aravis client sees its cameras. Without user namespaces they all
# share the host's loopback and take the gvcp lock (camera_v4l2 too).
execute_process(COMMAND unshare -rn true RESULT_VARIABLE OGM_NO_NETNS
                OUTPUT_QUIET ERROR_QUIET)
foreach(group "list:list camera" "aravis:trigger software format" "snap:snap check"
        "lost:lost" "faults:faults" "hwtrigger:hwtrigger" "demo:demo")
  string(REPLACE ":" ";" parts "${group}")
  list(GET parts 0 name)
  list(GET parts 1 subtests)
  separate_arguments(subtests)
  add_test(NAME host.genicam_${name}
	   COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/genicam.py
	           $<TARGET_FILE:ogm> $<TARGET_FILE:ogm-sim> ${subtests})
  set_tests_properties(host.genicam_${name} PROPERTIES TIMEOUT 300)
  if(OGM_NO_NETNS)
    set_tests_properties(host.genicam_${name} PROPERTIES RESOURCE_LOCK gvcp)
  endif()
endforeach()

# `ogm status --json` / `ogm list --json` against ogm-sim (our code on both
# ends): the JSON says what the rig did after home, move and shutter.
add_test(NAME host.rig_json
	 COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/rig_json.py
	         $<TARGET_FILE:ogm> $<TARGET_FILE:ogm-sim>)

# Our EXR files read by OpenImageIO (iinfo) and OpenEXR (exrheader): the
# attributes docs/formats.md promises.
add_test(NAME host.exr_peer
	 COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/exr_peer.sh $<TARGET_FILE:ogm>)
# The DSLR path: LibRaw on DNGs from hil/dng.c (peer: LibRaw, libtiff).
add_executable(test_rawdecode test_rawdecode.c)
target_link_libraries(test_rawdecode PRIVATE ogm_host ogm_dng)
add_test(NAME host.rawdecode COMMAND test_rawdecode)
# The gphoto2 backend through libgphoto2 against ogm-sim's PTP/IP camera
# (peer: libgphoto2's ptp2/ptpip, LibRaw).
add_executable(test_camera_gphoto2 test_camera_gphoto2.c)
target_link_libraries(test_camera_gphoto2 PRIVATE ogm_host)
# Full malloc stacks under asan, for the libgphoto2 suppressions in
# tests/lsan.supp (its drivers are unloaded before the leak report).
foreach(m soft external busy busy50 drop jpeg corrupt)
  add_test(NAME host.gphoto2_${m}
    COMMAND test_camera_gphoto2 $<TARGET_FILE:ogm-sim> ${m})
  set_tests_properties(host.gphoto2_${m} PROPERTIES ENVIRONMENT
    "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:fast_unwind_on_malloc=0")
endforeach()
# Not a test: measures how two `ogm demo` trees agree (docs/capture.md).
add_executable(exr_agree exr_agree.c)
target_link_libraries(exr_agree PRIVATE ogm_common m)
# `ogm capture` with the PTP/IP camera unplugged mid-capture, then resumed;
# a software-released 8 s exposure (longer than the dead-man).
add_test(NAME host.gphoto2_capture
	COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/gphoto2_capture.py
	$<TARGET_FILE:ogm-sim> $<TARGET_FILE:ogm>)
set_tests_properties(host.gphoto2_capture PROPERTIES ENVIRONMENT
	"ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:fast_unwind_on_malloc=0")
# G: separation methods scored against exact truth on material models of
# our own (tests/host/sepmodels.c, not ogm-sim's samples).
add_executable(sepmodels sepmodels.c)
target_link_libraries(sepmodels PRIVATE ogm_host m)
# 16 x 16 pixels; 8 x 8 under the sanitizers (the bounds cover both)
if(OGM_SANITIZE)
  set(sepmodels_size 8)
else()
  set(sepmodels_size 16)
endif()
add_test(NAME host.separate_models
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/sepmodels.py
                 $<TARGET_FILE_DIR:ogm> test ${sepmodels_size})
set_tests_properties(host.separate_models PROPERTIES TIMEOUT 600)
# Kept brackets (plan key keep_brackets) and `ogm remerge` against ogm-sim:
# the re-merge equals the captured HDR images (OpenImageIO's idiff), other
# settings change them as the merge's rule predicts, resume retakes a lost
# bracket, misuse leaves the user's files alone.
add_test(NAME host.remerge
	 COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/remerge.py
	         $<TARGET_FILE:ogm-sim> $<TARGET_FILE:ogm>)
set_tests_properties(host.remerge PROPERTIES LABELS adversarial TIMEOUT 300)
# `ogm capture --check --json` against ogm-sim: every check with ok and its
# error, the bracket mapped to the camera's exposures, the devices.
add_test(NAME host.capture_check_json
	 COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/capture_check_json.py
	         $<TARGET_FILE:ogm-sim> $<TARGET_FILE:ogm>)
set_tests_properties(host.capture_check_json PROPERTIES LABELS adversarial
                     TIMEOUT 120)
# One spelling per concept: -o OUT for every output, --roi for regions;
# the old spellings (OUT last, --region) still work, with a one-line note.
add_test(NAME host.spellings
	 COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/spellings.py
	         $<TARGET_FILE:ogm>)
set_tests_properties(host.spellings PROPERTIES TIMEOUT 300)
# A dataset of the previous format version (rewritten by oiiotool with the
# old attribute names, at the origin, format_version 1) verifies and
# separates to the same images; versions 0 and 3 are refused.
add_test(NAME host.dataset_v1
	 COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/dataset_v1.py
	         $<TARGET_FILE:ogm>)
set_tests_properties(host.dataset_v1 PROPERTIES TIMEOUT 300)

# The longest tests first (COST, in about their native seconds): on a clean
# build tree ctest has no timings yet, and a long test started last leaves
# the other core idle at the end of the stage.
foreach(t_cost genicam_hwtrigger:37 genicam_demo:30 genicam_faults:25
        adversarial:30 demo:20 separate_models:38
        capture_default:22 capture_metadata:10 capture_repair:27 exr_peer:12
        report_browser:18 dataset_v1:15 gphoto2_capture:9 characterize_sim:20
        remerge:12)
  string(REPLACE ":" ";" t_cost ${t_cost})
  list(GET t_cost 0 t)
  list(GET t_cost 1 c)
  set_tests_properties(host.${t} PROPERTIES COST ${c})
endforeach()
