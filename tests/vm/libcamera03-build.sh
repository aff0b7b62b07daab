#!/usr/bin/env bash
# tests/vm/libcamera03-build.sh - a second ogm (and vm_uvc_exposure) against
# bookworm-backports' libcamera 0.3, for the VM tier's libcamera_v03_* checks
#
#   tests/vm/libcamera03-build.sh CACHE BUILD   (run.sh passes build-vm/ and
#                                                the build it tests)
#
# The host build stays on Debian 12's libcamera 0.0.3; 0.3 is never
# installed. Like the kernel package:
#  1. libcamera0.3 and libcamera-dev of bookworm-backports (the suite
#     scripts/deps.sh adds) are fetched once with `apt-get download` and
#     unpacked with dpkg -x into CACHE/libcamera03 (its runtime dependencies
#     are 0.0.3's, installed with libcamera-dev).
#  2. Only what depends on libcamera is built again: camera_libcamera.cpp
#     with the build's own compile command (compile_commands.json), 0.0.3's
#     include directory swapped for the unpacked one; a copy of
#     libogm_host.a gets that object; ogm and vm_uvc_exposure are linked
#     with the build's own link commands (ninja -t commands), the libcamera
#     libraries swapped for the unpacked ones, with an rpath to them.
#     A few seconds, not a second build tree.
# Output: BUILD/libcamera03/bin/{ogm,vm_uvc_exposure}. Prints one line (the
# version, the seconds); exit 1 with a message if it cannot.
set -euo pipefail
cache=$(cd "$1" && pwd) build=$(cd "$2" && pwd)
repo=$(cd "$(dirname "$0")/../.." && pwd)
t0=$SECONDS
dir=$cache/libcamera03
suite=bookworm-backports
ver=$(apt-cache madison libcamera0.3 2>/dev/null | awk -F' *[|] *' -v s=" $suite/" '$3 ~ s {print $2; exit}')
[ -n "$ver" ] || { echo "libcamera03: no libcamera0.3 in $suite (scripts/deps.sh adds it; apt-get update?)" >&2; exit 1; }
if [ "$(cat "$dir/version" 2>/dev/null)" != "$ver" ]; then
	tmp=$cache/libcamera03.tmp
	rm -rf "$tmp" && mkdir -p "$tmp"
	(cd "$tmp" && apt-get download "libcamera0.3=$ver" "libcamera-dev=$ver" >/dev/null 2>&1) ||
		{ echo "libcamera03: apt-get download libcamera0.3=$ver libcamera-dev=$ver failed" >&2; rm -rf "$tmp"; exit 1; }
	for d in "$tmp"/*.deb; do dpkg -x "$d" "$tmp/root"; done
	echo "$ver" >"$tmp/root/version"
	rm -rf "$dir" && mv "$tmp/root" "$dir" && rm -rf "$tmp"
fi
inc=$dir/usr/include/libcamera
lib=$dir/usr/lib/x86_64-linux-gnu
[ -f "$inc/libcamera/version.h" ] && [ -e "$lib/libcamera.so" ] ||
	{ echo "libcamera03: $dir holds no libcamera headers or libraries" >&2; exit 1; }

out=$build/libcamera03
mkdir -p "$out/bin"
cd "$build"
# (the replacements below must each hit: a build that changed its flags
# is an error here, not a binary silently linked against 0.0.3)
swap() { # text old new
	[[ $1 == *"$2"* ]] || { echo "libcamera03: '$2' not in: $1" >&2; return 1; }
	printf '%s' "${1//"$2"/"$3"}"
}
src=$repo/host/camera/camera_libcamera.cpp
cc=$(jq -r --arg f "$src" '.[] | select(.file == $f) | .command' compile_commands.json)
[ -n "$cc" ] || { echo "libcamera03: no compile command for $src" >&2; exit 1; }
obj=host/CMakeFiles/ogm_host.dir/camera/camera_libcamera.cpp.o
cc=$(swap "$cc" "-isystem /usr/include/libcamera " "-isystem $inc ")
cc=$(swap "$cc" "-o $obj " "-o $out/camera_libcamera.cpp.o ")
eval "$cc"
cp host/libogm_host.a "$out/libogm_host.a"
ar r "$out/libogm_host.a" "$out/camera_libcamera.cpp.o"
for t in ogm vm_uvc_exposure; do
	lc=$(ninja -t commands "bin/$t" | tail -1)
	lc=$(swap "$lc" " host/libogm_host.a " " $out/libogm_host.a ")
	lc=$(swap "$lc" " /usr/lib/x86_64-linux-gnu/libcamera.so " " $lib/libcamera.so ")
	lc=$(swap "$lc" " /usr/lib/x86_64-linux-gnu/libcamera-base.so " " $lib/libcamera-base.so -Wl,-rpath,$lib ")
	lc=$(swap "$lc" "-o bin/$t " "-o $out/bin/$t ")
	eval "$lc"
done
# the proof: the binary loads 0.3's library, not the system's
[[ $(ldd "$out/bin/ogm") == *"$lib/libcamera.so.0.3 "* ]] ||
	{ echo "libcamera03: $out/bin/ogm does not load $lib/libcamera.so.0.3" >&2; exit 1; }
echo "libcamera03: ogm against libcamera $ver built in $((SECONDS - t0)) s ($out/bin)"
