#!/usr/bin/env bash
# tests/vm/udev-fetch.sh - systemd-udevd for the VM tier's libcamera checks
#
#   tests/vm/udev-fetch.sh CACHE      (run.sh passes build-vm/)
#
# libcamera lists only devices udev has processed, and the build machines
# (and CI containers) run no udev and need not have the `udev` package. So,
# like the kernel package, Debian's `udev` package of the version matching
# the installed systemd (its private libsystemd-shared is the same) is
# fetched once with `apt-get download` and unpacked into CACHE/udev; nothing
# is installed. The guest (tests/vm/libcamera.sh) runs its udevadm as
# systemd-udevd. Prints nothing; exit 1 with a message if it cannot.
set -euo pipefail
cache=$1
dir=$cache/udev
ver=$(dpkg-query -W -f='${Version}' systemd 2>/dev/null) ||
	{ echo "udev-fetch: systemd is not installed" >&2; exit 1; }
[ "$(cat "$dir/version" 2>/dev/null)" = "$ver" ] && [ -x "$dir/bin/udevadm" ] && exit 0
tmp=$cache/udev.tmp
rm -rf "$tmp" && mkdir -p "$tmp"
(cd "$tmp" && apt-get download "udev=$ver" >/dev/null 2>&1) ||
	{ echo "udev-fetch: apt-get download udev=$ver failed" >&2; rm -rf "$tmp"; exit 1; }
dpkg -x "$tmp"/udev_*.deb "$tmp/root"
echo "$ver" >"$tmp/root/version"
rm -rf "$dir" && mv "$tmp/root" "$dir" && rm -rf "$tmp"
