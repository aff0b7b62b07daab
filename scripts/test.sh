#!/usr/bin/env bash
# Build and run every test: format, include-layer and naming checks, native
# ctest, asan ctest, the STM32F4 cross-build with its size limits, the fuzz
# smoke runs and the VM tier. Installs the Debian packages it needs first. Any failing stage fails
# the run; the summary at the end names each stage.
#
#   scripts/test.sh            everything
#   OGM_FUZZ_SECONDS=600 scripts/test.sh  longer fuzz runs (default 30 s per target:
#                                        a smoke run from the seeded corpus, so CI stays in budget)
#   OGM_STAGES="format native" scripts/test.sh   only these stages
set -uo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)
bash scripts/deps.sh test || { echo "deps: install failed"; exit 1; }

stages=${OGM_STAGES:-"format native asan firmware fuzz vm"}
passed=0; failed=0; failed_names=""

run_stage() { # name, command...
	local name=$1; shift
	echo "=== stage: $name"
	local t0=$SECONDS
	if "$@"; then
		passed=$((passed + 1)); echo "=== stage $name: ok ($((SECONDS - t0)) s)"
	else
		failed=$((failed + 1)); failed_names+=" $name"
		echo "=== stage $name: FAILED ($((SECONDS - t0)) s)"
	fi
}

stage_format() {
	bash scripts/format-check.sh && python3 scripts/check-layers.py &&
		python3 scripts/check-source.py
}
stage_native() {
	cmake --preset native >/dev/null && cmake --build --preset native -j "$jobs" &&
		ctest --preset native
}
stage_asan() {
	# Sanitizer options live in the asan test preset (CMakePresets.json).
	cmake --preset asan >/dev/null && cmake --build --preset asan -j "$jobs" &&
		ctest --preset asan
}
stage_firmware() {
	cmake --preset firmware-stm32f4 >/dev/null &&
		cmake --build --preset firmware-stm32f4 -j "$jobs" &&
		bash scripts/firmware-size.sh build-stm32f4
}
stage_fuzz() {
	cmake --preset fuzz >/dev/null && cmake --build --preset fuzz -j "$jobs" --target fuzz-all &&
		bash tests/fuzz/run.sh build-fuzz "${OGM_FUZZ_SECONDS:-30}"
}
stage_vm() { bash tests/vm/run.sh; }

for s in $stages; do run_stage "$s" "stage_$s"; done

echo
[ -n "$failed_names" ] && echo "failed stages:$failed_names"
echo "stages: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
