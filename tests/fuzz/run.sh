#!/usr/bin/env bash
# Run every libFuzzer target built in BUILD_DIR/bin (fuzz_*) for SECONDS
# each, two at a time (the CI machine has 2 cores). Each target starts from
# a temporary copy of tests/fuzz/corpus/<target>/ (the repository is never
# written). Fails if any target crashes, reports a sanitizer error or a
# leak, or times out; the reproducer is kept in BUILD_DIR/fuzz-artifacts/.
#
#   bash tests/fuzz/run.sh build-fuzz 60
set -euo pipefail

if [ $# -ne 2 ]; then
	echo "usage: $0 BUILD_DIR SECONDS" >&2
	exit 2
fi
build=$1
secs=$2
here=$(cd "$(dirname "$0")" && pwd)
jobs=2

shopt -s nullglob
targets=()
for t in "$build"/bin/fuzz_*; do
	[ -f "$t" ] && [ -x "$t" ] && targets+=("$t")
done
if [ ${#targets[@]} -eq 0 ]; then
	echo "fuzz: no fuzz_* targets in $build/bin (configure with the fuzz preset)" >&2
	exit 1
fi

tmp=$(mktemp -d "${TMPDIR:-/tmp}/ogm-fuzz.XXXXXX")
pids=()
cleanup() {
	for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
	rm -rf "$tmp"
}
trap cleanup EXIT

# Run one target; its exit status and log end up in $tmp/<name>/.
run_one() {
	local t=$1 name
	name=$(basename "$t")
	local dir=$tmp/$name
	mkdir -p "$dir/corpus" "$dir/artifacts"
	if [ -d "$here/corpus/$name" ]; then
		cp -R "$here/corpus/$name/." "$dir/corpus/"
	fi
	local rc=0
	ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:abort_on_error=0 \
	UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
		"$t" -max_total_time="$secs" -timeout=10 -rss_limit_mb=1024 \
		-print_final_stats=1 -artifact_prefix="$dir/artifacts/" \
		"$dir/corpus" >"$dir/log" 2>&1 || rc=$?
	echo "$rc" >"$dir/rc"
}

running=0
for t in "${targets[@]}"; do
	if [ "$running" -ge "$jobs" ]; then
		wait -n || true
		running=$((running - 1))
	fi
	run_one "$t" &
	pids+=($!)
	running=$((running + 1))
done
wait || true
pids=()

fail=0
for t in "${targets[@]}"; do
	name=$(basename "$t")
	dir=$tmp/$name
	rc=$(cat "$dir/rc" 2>/dev/null || echo missing)
	execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$dir/log" | tail -n 1)
	rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$dir/log" | tail -n 1)
	seeds=0
	if [ -d "$here/corpus/$name" ]; then
		seeds=$(find "$here/corpus/$name" -type f | wc -l)
	fi
	corpus=$(find "$dir/corpus" -type f | wc -l)
	artifacts=$(find "$dir/artifacts" -type f | wc -l)
	bad=0
	[ "$rc" = 0 ] || bad=1
	[ "$artifacts" -eq 0 ] || bad=1
	if grep -qE 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|SUMMARY: (Address|Undefined|Leak)' "$dir/log"; then
		bad=1
	fi
	if [ "$bad" = 0 ]; then
		printf '%-22s OK    %10s execs (%s/s), corpus %d -> %d, %ss\n' \
			"$name" "${execs:-?}" "${rate:-?}" "$seeds" "$corpus" "$secs"
	else
		fail=1
		mkdir -p "$build/fuzz-artifacts/$name"
		cp -R "$dir/artifacts/." "$build/fuzz-artifacts/$name/" 2>/dev/null || true
		cp "$dir/log" "$build/fuzz-artifacts/$name/log"
		printf '%-22s FAIL  exit %s after %s execs; log and reproducer in %s\n' \
			"$name" "$rc" "${execs:-?}" "$build/fuzz-artifacts/$name/"
		grep -E 'ERROR|runtime error|SUMMARY|Test unit written' "$dir/log" |
			head -n 10 | sed 's/^/    /' || true
	fi
done
exit "$fail"
