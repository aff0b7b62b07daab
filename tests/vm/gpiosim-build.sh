#!/usr/bin/env bash
# tests/vm/gpiosim-build.sh - the gpio-sim kernel module for the kernel the VM boots
#
#   tests/vm/gpiosim-build.sh CACHE KROOT     prints the path of gpio-sim.ko
#
# Debian's kernels build neither gpio-sim nor irq_sim, so the VM tier builds
# them as one out-of-tree module: drivers/gpio/gpio-sim.c, drivers/gpio/gpiolib.h
# and kernel/irq/irq_sim.c from Debian's linux-source-6.1 package (the same
# Debian version as the booted kernel, read from its vmlinuz banner), the
# project's patch tests/vm/gpio-sim/irq_sim.patch, against that kernel's
# linux-headers/linux-kbuild packages. The packages are fetched with
# `apt-get download` and unpacked into CACHE (nothing is installed); the .ko
# is kept in CACHE/gpiosim-KVER-DEBVER/, so later runs do not rebuild.
# Messages go to stderr, only the .ko path to stdout.
set -euo pipefail
cache=$1 kroot=$2
here=$(cd "$(dirname "$0")" && pwd)
kver=$(ls "$kroot/lib/modules")
vmlinuz=$kroot/boot/vmlinuz-$kver
# "6.1.0-58-amd64 (debian-kernel@...) #1 SMP PREEMPT_DYNAMIC Debian 6.1.194-1 (...)"
banner=$(grep -a -o -m1 "$kver ([^)]*) #[^(]*" "$vmlinuz" | head -1 || true)
debver=$(sed -n 's/.* Debian \([^ ]*\).*/\1/p' <<<"$banner")
[ -n "$debver" ] || { echo "gpiosim: no Debian version in $vmlinuz's banner" >&2; exit 1; }
series=${kver%%.0-*}         # 6.1
abi=${kver%-*}               # 6.1.0-58
flavour=${kver##*-}          # amd64
out=$cache/gpiosim-$kver-$debver
if [ -f "$out/gpio-sim.ko" ]; then
	echo "$out/gpio-sim.ko"; exit 0
fi
echo "gpiosim: building gpio-sim for $kver (Debian $debver)" >&2
work=$cache/gpiosim.tmp
rm -rf "$work" && mkdir -p "$work/dl" "$work/root" "$work/mod"
pkgs=("linux-source-$series=$debver" "linux-headers-$kver=$debver"
	"linux-headers-$abi-common=$debver" "linux-kbuild-$series=$debver")
if ! (cd "$work/dl" && apt-get download "${pkgs[@]}" >"$work/apt.log" 2>&1); then
	echo "gpiosim: apt-get download ${pkgs[*]} failed:" >&2; tail -5 "$work/apt.log" >&2; exit 1
fi
for p in linux-headers-"$kver" linux-headers-"$abi"-common linux-kbuild-"$series"; do
	dpkg -x "$work/dl/${p}_${debver}"_*.deb "$work/root"
done
hdr=$work/root/usr/src/linux-headers-$kver
# The flavour's Makefile includes the common tree by its installed path.
sed -i "s|/usr/src/linux-headers-$abi-common|$work/root/usr/src/linux-headers-$abi-common|" "$hdr/Makefile"
src=linux-source-$series
dpkg-deb --fsys-tarfile "$work/dl/${src}_${debver}_all.deb" \
	| tar -xO "./usr/src/$src.tar.xz" | xz -dc \
	| tar -x -C "$work" "$src/drivers/gpio/gpio-sim.c" "$src/drivers/gpio/gpiolib.h" "$src/kernel/irq/irq_sim.c"
mkdir -p "$work/src/kernel/irq"
cp "$work/$src/kernel/irq/irq_sim.c" "$work/src/kernel/irq/"
(cd "$work/src" && patch -s -p1 <"$here/gpio-sim/irq_sim.patch")
cp "$here/gpio-sim/Kbuild" "$work/mod/"
cp "$work/$src/drivers/gpio/gpio-sim.c" "$work/mod/gpio-sim-core.c"
cp "$work/$src/drivers/gpio/gpiolib.h" "$work/src/kernel/irq/irq_sim.c" "$work/mod/"
if ! make -C "$hdr" M="$work/mod" modules >"$work/make.log" 2>&1; then
	echo "gpiosim: module build failed:" >&2; tail -20 "$work/make.log" >&2; exit 1
fi
mkdir -p "$out.tmp" && cp "$work/mod/gpio-sim.ko" "$out.tmp/" && rm -rf "$out" && mv "$out.tmp" "$out"
rm -rf "$work"
echo "gpiosim: built $out/gpio-sim.ko" >&2
echo "$out/gpio-sim.ko"
