#!/usr/bin/env bash
# Measure `ogm separate` (time, peak RSS) against the pure decode time.
#
#   tests/host/bench_separate.sh BUILD_DIR [W H N]     (default 256 256 648)
#
# Generates an import dataset of N W x H RGB float EXRs in a temporary
# directory, decodes it once (the floor for one pass), then runs the
# default separation and the dichromatic one under /usr/bin/time -v.
set -euo pipefail
build=${1:?usage: $0 BUILD_DIR [W H N]}
w=${2:-256}
h=${3:-256}
n=${4:-648}
tmp=$(mktemp -d "${TMPDIR:-/tmp}/ogm-bench-separate.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

echo "dataset: $n x ${w}x${h} RGB float ZIP EXR in $tmp"
"$build/bin/bench_separate" gen "$tmp/in" "$w" "$h" "$n"
du -sh "$tmp/in" | sed 's/^/size: /'
sync
"$build/bin/bench_separate" decode "$tmp/in" 1
"$build/bin/bench_separate" decode "$tmp/in"
for split in min-rgb dichromatic; do
	/usr/bin/time -v "$build/bin/ogm" -q separate --color-split "$split" \
		"$tmp/in" "$tmp/out-$split" 2>"$tmp/time-$split"
	wall=$(sed -n 's/.*Elapsed (wall clock) time (h:mm:ss or m:ss): //p' "$tmp/time-$split")
	rss=$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$tmp/time-$split")
	passes=$(python3 -c "import json;t=json.load(open('$tmp/out-$split/summary.json'))['timing_s'];print(' '.join('%s=%.2f'%(k,v) for k,v in sorted(t.items())))")
	echo "separate $split: wall $wall, peak RSS $((rss / 1024)) MiB; passes: $passes"
done
