#!/usr/bin/env bash
# The VM tier: boots Debian's own kernel under QEMU (TCG) with the host's root
# filesystem shared read-only over 9p, so the guest runs the freshly built
# binaries against real kernel drivers (vivid for V4L2; dummy_hcd +
# configfs/FunctionFS for USB; gpio-sim, built by gpiosim-build.sh, for the
# bench backend). tests/vm/guest.sh runs inside the guest and its log and
# exit code come back through a second, writable 9p share.
#
#   tests/vm/run.sh [BUILD_DIR]     default: build (the native preset)
#   OGM_VM_TIMEOUT=SECONDS          whole-VM timeout, default 1500
#   OGM_VM_ONLY=REGEX               run only the checks whose name matches
#
# A hang is a failure after the timeout, never a stuck CI. The kernel package
# is downloaded once with apt-get into build-vm/ (Debian's archive only).
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
build=$(cd "${1:-$repo/build}" && pwd)
cache=$repo/build-vm
timeout_s=${OGM_VM_TIMEOUT:-1500}
mkdir -p "$cache"
cd "$cache"

# 1. Debian's kernel, unpacked, with modules.dep (the package ships none).
kpkg=$(apt-cache depends linux-image-amd64 | awk '/Depends: linux-image-/{print $2; exit}')
[ -n "$kpkg" ] || { echo "vm: cannot resolve linux-image-amd64 (apt-get update?)"; exit 1; }
if [ ! -d "kroot-$kpkg" ]; then
	rm -f ./*.deb
	apt-get download "$kpkg" >/dev/null 2>&1 || { echo "vm: apt-get download $kpkg failed"; exit 1; }
	rm -rf kroot.tmp && dpkg -x ./"$kpkg"_*.deb kroot.tmp && mv kroot.tmp "kroot-$kpkg"
	rm -f ./*.deb
fi
kroot=$cache/kroot-$kpkg
kver=$(ls "$kroot/lib/modules")
[ -f "$kroot/lib/modules/$kver/modules.dep" ] || depmod -b "$kroot" "$kver"
# gpio-sim for this kernel, built once from Debian's sources (gpiosim-build.sh).
gpiosim_ko=$(bash "$repo/tests/vm/gpiosim-build.sh" "$cache" "$kroot") || gpiosim_ko=
# systemd-udevd for the libcamera checks, unpacked once (udev-fetch.sh).
bash "$repo/tests/vm/udev-fetch.sh" "$cache" || true
# ogm against bookworm-backports' libcamera 0.3 for the libcamera_v03_*
# checks (libcamera03-build.sh; without it they fail, the rest runs).
bash "$repo/tests/vm/libcamera03-build.sh" "$cache" "$build" || true

# 2. initramfs: busybox + the modules needed to reach the 9p share. Everything
# else is loaded by guest.sh from the shared tree with the host's modprobe.
ird=$cache/initramfs
rm -rf "$ird" && mkdir -p "$ird"/{bin,dev,proc,sys,mnt/host,mnt/out,lib/mod}
cp /bin/busybox "$ird/bin/busybox"
for m in virtio_pci 9pnet_virtio 9p; do
	modprobe -d "$kroot" -S "$kver" --show-depends "$m" | awk '/^insmod/{print $2}'
done | awk '!seen[$0]++' >"$cache/initmods"
: >"$ird/lib/mod/order"
while read -r ko; do
	cp "$ko" "$ird/lib/mod/"
	echo "$(basename "$ko")" >>"$ird/lib/mod/order"
done <"$cache/initmods"
cat >"$ird/init" <<INIT
#!/bin/busybox sh
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
for m in \$(cat /lib/mod/order); do insmod /lib/mod/\$m || echo "vm-init: insmod \$m failed"; done
mount -t 9p -o trans=virtio,version=9p2000.L,ro hostroot /mnt/host || echo "vm-init: no host root"
mount -t 9p -o trans=virtio,version=9p2000.L out /mnt/out || echo "vm-init: no results share"
h=/mnt/host
mount --bind /dev \$h/dev; mount --bind /proc \$h/proc; mount --bind /sys \$h/sys
# A writable /tmp for the tests; a checkout or build under the host's /tmp
# (CI clones may live there) is bound back into it so the guest sees it.
mkdir -p /mnt/hosttmp; mount --bind \$h/tmp /mnt/hosttmp
mount -t tmpfs tmp \$h/tmp; mount -t tmpfs run \$h/run
for d in "$repo" "$build"; do
	case "\$d" in /tmp/*) mkdir -p "\$h\$d"; mount --bind "/mnt/hosttmp\${d#/tmp}" "\$h\$d" ;; esac
done
mkdir -p \$h/tmp/out; mount --bind /mnt/out \$h/tmp/out
echo "vm-init: running guest.sh"
chroot \$h /bin/bash "$repo/tests/vm/guest.sh" "$repo" "$build" "$kroot" >/mnt/out/log 2>&1
echo \$? >/mnt/out/rc
sync
poweroff -f
INIT
chmod +x "$ird/init"
(cd "$ird" && find . | cpio -o -H newc 2>/dev/null | gzip -1) >"$cache/initrd.gz"

# 3. Boot. TCG only: KVM hangs on these machines (shared/docs/vm-notes.md).
out=$cache/out
rm -rf "$out" && mkdir -p "$out"
echo "vm: booting $kver under qemu (tcg), timeout ${timeout_s}s"
t0=$SECONDS
set +e
timeout --kill-after=10 "$timeout_s" qemu-system-x86_64 -accel tcg -m 1024 -smp 1 \
	-nographic -no-reboot -kernel "$kroot/boot/vmlinuz-$kver" -initrd "$cache/initrd.gz" \
	-append "console=ttyS0 quiet panic=-1 no_timer_check${OGM_VM_ONLY:+ OGM_VM_ONLY=$OGM_VM_ONLY}${OGM_VM_DEBUG:+ OGM_VM_DEBUG=1}${gpiosim_ko:+ OGM_VM_GPIOSIM=$gpiosim_ko}" \
	-virtfs local,path=/,mount_tag=hostroot,security_model=none,readonly=on \
	-virtfs local,path="$out",mount_tag=out,security_model=none \
	</dev/null >"$cache/console.log" 2>&1
qrc=$?
set -e
echo "vm: qemu exited $qrc after $((SECONDS - t0)) s"
[ -f "$out/log" ] && cat "$out/log"
if [ $qrc -eq 124 ] || [ $qrc -eq 137 ]; then
	echo "vm: TIMEOUT after ${timeout_s}s; console tail:"; tail -20 "$cache/console.log"; exit 1
fi
if [ ! -f "$out/rc" ]; then
	echo "vm: guest produced no result; console tail:"; tail -30 "$cache/console.log"; exit 1
fi
rc=$(cat "$out/rc")
echo "vm: guest exit code $rc"
exit "$rc"
