#!/usr/bin/env bash
# checks_fail.sh - the format stage's naming and layering checks fail on a violation
#
#   checks_fail.sh SOURCE_DIR
#
# Copies the tracked tree, checks that both scripts pass on it, then plants
# one violation of each kind and asserts the exit code and the message that
# names the file and line.
set -uo pipefail
src=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
(cd "$src" && git ls-files -z | xargs -0 cp --parents -t "$tmp") || exit 1
names="python3 $src/scripts/check-source.py $tmp"
layers="python3 $src/scripts/check-layers.py $tmp"
fail=0
expect() { # description, expected rc, grep pattern, command...
	local what=$1 rc=$2 pat=$3; shift 3
	local out; out=$("$@" 2>&1); local got=$?
	if [ "$got" -ne "$rc" ] || ! grep -qE -- "$pat" <<<"$out"; then
		echo "FAIL: $what: rc $got (want $rc), output:"; echo "$out" | tail -5; fail=1
	else
		echo "ok: $what"
	fi
}
expect "names pass on the real tree" 0 "follow the naming, header and length rules" $names
expect "layers pass on the real tree" 0 "keep to the include rules" $layers

# An exported function with another module's prefix.
printf '\nint camera_helper(int x)\n{\n\treturn x;\n}\n' >>"$tmp/host/util/path.c"
line=$(grep -n '^int camera_helper' "$tmp/host/util/path.c" | cut -d: -f1)
expect "names: foreign prefix" 1 "host/util/path.c:$line: exported 'camera_helper'" $names
# A file without its header comment.
sed -i '1s/.*/\/\* wrong.c - not this file/' "$tmp/host/rig/plan.c"
expect "names: header comment" 1 "host/rig/plan.c:1: no header comment" $names
# common/ exports need the ogm_ prefix.
printf '\nint outdir_x(void)\n{\n\treturn 0;\n}\n' >>"$tmp/common/outdir.c"
expect "names: common prefix" 1 "exported 'outdir_x' does not start with 'ogm_outdir_'" $names

# A function of 121 lines.
{ printf '\nstatic int long_one(void)\n{\n'; for i in $(seq 119); do printf '\t;\n'; done; printf '}\n'; } >>"$tmp/host/util/log.c"
line=$(grep -n '^static int long_one' "$tmp/host/util/log.c" | cut -d: -f1)
expect "source: function length" 1 "host/util/log.c:$((line + 1)): function 'long_one' is 121 lines" $names

# hil/ including a host header, firmware core including its sim port.
echo '#include "util/log.h"' >>"$tmp/hil/vcd.c"
expect "layers: hil includes host" 1 "hil/vcd.c:[0-9]+: includes \"util/log.h\" from host/" $layers
echo '#include "sim_port.h"' >>"$tmp/firmware/sched.c"
expect "layers: core includes a port" 1 "firmware/sched.c:[0-9]+: includes \"sim_port.h\" from firmware/sim/" $layers
echo '#include "sample.h"' >>"$tmp/host/util/log.c"
expect "layers: host includes hil" 1 "host/util/log.c:[0-9]+: includes \"sample.h\" from hil/" $layers
exit $fail
