#!/usr/bin/env bash
# ogm_sim_links.sh - ogm-sim links neither ogm's library nor its devices' libraries
#
#   ogm_sim_links.sh OGM_SIM LIBOGM_HOST.a LIBOGM_COMMON.a OWN_LIB.a...
#
# ldd: no libusb, libcamera, Cairo or libyaml (what ogm_host pulls in).
# nm: no function or variable ogm_host defines is in the binary (a static
# library leaves no trace in ldd, its symbols do), apart from names that
# ogm-sim's own libraries (OWN_LIB: the firmware core's sim port) define
# too: the board contract's clock_now_us/transport_read/transport_write
# are also names of ogm's controller-link functions.
set -uo pipefail
sim=$1 host=$2 common=$3
shift 3
own=$(for l in "$@"; do nm -P --defined-only "$l" 2>/dev/null; done |
	awk '$2 ~ /^[TDBR]$/ {print $1}' | sort -u)
fail=0
libs=$(ldd "$sim") || { echo "ldd $sim failed"; exit 1; }
for l in libusb libcamera libcairo libyaml; do
	if grep -q "$l" <<<"$libs"; then
		echo "FAIL: ogm-sim links $l:"; grep "$l" <<<"$libs"; fail=1
	fi
done
in_sim=$(nm -P --defined-only "$sim" | awk '$2 ~ /^[TDBR]$/ {print $1}' | sort -u)
[ -n "$in_sim" ] || { echo "FAIL: nm found no symbols in $sim"; exit 1; }
from_host=$(nm -P --defined-only "$host" 2>/dev/null |
	awk '$2 ~ /^[TDBR]$/ {print $1}' | sort -u)
[ -n "$from_host" ] || { echo "FAIL: nm found no symbols in $host"; exit 1; }
shared=$(comm -12 <(echo "$in_sim") <(echo "$from_host") | comm -23 - <(echo "$own"))
if [ -n "$shared" ]; then
	echo "FAIL: ogm-sim contains ogm_host's symbols:"; head -20 <<<"$shared"; fail=1
fi
# And it does use the shared library (otherwise this proves nothing).
from_common=$(nm -P --defined-only "$common" | awk '$2 == "T" {print $1}' | sort -u)
[ -n "$(comm -12 <(echo "$in_sim") <(echo "$from_common"))" ] ||
	{ echo "FAIL: ogm-sim contains nothing of ogm_common"; fail=1; }
[ $fail -eq 0 ] && echo "ok: ogm-sim: $(wc -l <<<"$in_sim") symbols, none of ogm_host's; no libusb/libcamera/cairo/yaml"
exit $fail
