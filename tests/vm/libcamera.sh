# tests/vm/libcamera.sh - ogm's libcamera backend on the UVC camera of
# uvc.sh, sourced by guest.sh after the uvc_* checks.
#
# Peer-implementation checks: Debian's libcamera (the host's, 0.0.3 on
# Debian 12) and its UVC pipeline handler between ogm and the kernel's
# uvcvideo, which binds ogm-sim's USB/IP camera (hil/uvcdev.c) through
# vhci_hcd. They reuse uvc.sh's ogm-sim (2 frames of exposure latency) and
# its attached camera, and the sim camera's dataset of uvc_capture.
#
# What the guest needs for libcamera, and only the test harness does it
# (never ogm):
#  - systemd-udevd: libcamera enumerates only devices udev has processed.
#    Debian's udev package, unpacked on the host by udev-fetch.sh, runs
#    from build-vm/udev without rules of its own (the db entry of each
#    media and video node is all libcamera asks for).
#  - a firmware node above the camera: libcamera's UVC pipeline names a
#    camera after the first parent device with one (of_node, or ACPI's
#    firmware_node/path), and vhci_hcd.0 is a platform device without
#    ("Can not find controller ID": no camera). lc_ns runs a command in a
#    mount namespace of its own with a tmpfs over vhci_hcd.0 holding a
#    firmware_node/path (/ogm-vm/vhci_hcd.0), the real usbN buses bound
#    back inside; everything else, attach and detach included, is untouched.
#
# Expects uvc.sh's state: $bin, $repo, $uvc_dir, the camera attached.

lc_udevd_pid=
lc_udev_root=$repo/build-vm/udev

lc_ns() { # command args...: run it with the firmware-node workaround
	unshare -m -- /bin/bash -c '
		v=$1; shift; s=/tmp/lc-ns
		mkdir -p $s || exit 1
		for b in "$v"/usb[0-9]*; do
			mkdir -p "$s/${b##*/}" && mount --bind "$b" "$s/${b##*/}" || exit 1
		done
		mount -t tmpfs lc-fwnode "$v" && mkdir "$v/firmware_node" &&
			echo /ogm-vm/vhci_hcd.0 >"$v/firmware_node/path" || exit 1
		for b in "$s"/usb[0-9]*; do
			mkdir "$v/${b##*/}" && mount --move "$b" "$v/${b##*/}" || exit 1
		done
		exec "$@"' lc-ns "$uvc_vhci" "$@"
}

# The guest's tests run in a chroot (run.sh), where udevadm would ignore
# every request.
lc_udevadm() { SYSTEMD_IGNORE_CHROOT=1 timeout 60 "$lc_udev_root/bin/udevadm" "$@"; }

# systemd-udevd started once; the media and video nodes already there are
# processed now (trigger), later ones as the kernel announces them.
lc_udev() {
	[ -n "$lc_udevd_pid" ] && return 0
	local i t=$SECONDS
	[ -x "$lc_udev_root/bin/udevadm" ] ||
		{ echo "no udev in $lc_udev_root (tests/vm/udev-fetch.sh failed?)"; return 1; }
	mkdir -p /run/udev
	(export SYSTEMD_IGNORE_CHROOT=1; exec -a systemd-udevd "$lc_udev_root/bin/udevadm" \
		>>"$uvc_dir/udevd.log" 2>&1) &
	lc_udevd_pid=$!
	for i in $(seq 100); do [ -S /run/udev/control ] && break; sleep 0.1; done
	lc_udevadm trigger --action=add --subsystem-match=media \
		--subsystem-match=video4linux && lc_udevadm settle --timeout=50 ||
		{ echo "udev did not settle:"; cat "$uvc_dir/udevd.log"; return 1; }
	echo "udev: settled after $((SECONDS - t)) s"
}

lc_stop() {
	[ -n "$lc_udevd_pid" ] || return 0
	kill "$lc_udevd_pid" 2>/dev/null; wait "$lc_udevd_pid" 2>/dev/null
	lc_udevd_pid=
}

# `ogm list --json` finds the camera through libcamera: model, the
# exposure range (ExposureTime: uvcvideo's 1..10000 in 100 us units),
# manual exposure, the 16-bit Bayer format as SRGGB16 (0.0.3 maps no
# Y16); its URI goes to the next checks in $lc_uri.
lc_uri=
libcamera_list() {
	# attached again (and lit) if a failed uvc_unplug left it detached
	if ! uvc_node >/dev/null; then
		uvc_attach_dev && uvc_ogm 30 shutter open >/dev/null ||
			{ echo "the camera is not attached"; return 1; }
	fi
	lc_udev || return 1
	lc_ns timeout 60 "$bin/ogm" list --json >"$uvc_dir/lclist.json" 2>"$uvc_dir/lclist.err" ||
		{ cat "$uvc_dir/lclist.err"; return 1; }
	jq -c '.cameras[] | select(.driver == "libcamera")' "$uvc_dir/lclist.json" |
		tee "$uvc_dir/lccam.json"
	lc_uri=$(jq -r .uri "$uvc_dir/lccam.json" | head -1)
	[[ $lc_uri == libcamera:/ogm-vm/vhci_hcd.0-* ]] ||
		{ echo "no libcamera camera under the firmware node"; cat "$uvc_dir/lclist.err"; return 1; }
	jq -e '(.model | startswith("ogm-sim UVC camera")) and .exposure_control and
		.linear_raw and .min_exposure_us == 100 and .max_exposure_us == 1000000 and
		(.formats | split(" ") | index("SRGGB16:64x48")) and
		(.formats | test("YUYV:"))' "$uvc_dir/lccam.json" >/dev/null
}

# Exposure changes through libcamera (vm_uvc_exposure, uvc_exposure.c):
# 8, 32, 8 ms; the 32 ms frame must carry 4x the 8 ms signal (a frame
# from before the change, of which the truth file must show at least 2,
# would carry 1x), back at 8 ms 1x again.
libcamera_exposure() {
	[ -n "$lc_uri" ] || { echo "no camera (libcamera_list)"; return 1; }
	# the scene needs light: a capture before this (uvc_capture's) ends
	# with the shutter closed
	uvc_ogm 30 shutter open >/dev/null 2>&1 || return 1
	lc_ns timeout 90 "$bin/vm_uvc_exposure" "$lc_uri" "$uvc_dir/truth.csv" 2
}

# The plan of uvc_capture through libcamera: its reflectance agrees with
# the sim camera's dataset within 2 % (uvc_compare), and the manifest
# says libcamera took it.
libcamera_capture() {
	[ -n "$lc_uri" ] || { echo "no camera (libcamera_list)"; return 1; }
	local t=$SECONDS
	uvc_sim_dataset || return 1
	uvc_plan "$uvc_dir/lc.yaml" "$lc_uri"
	echo "(sim camera's dataset: $((SECONDS - t)) s)"
	t=$SECONDS
	lc_ns timeout --kill-after=5 200 "$bin/ogm" ${OGM_VM_DEBUG:+-vv} capture \
		--controller "sim:$uvc_dir/l.sock" --sim "$uvc_dir/e.sock" --yes \
		--no-progress -o "$uvc_dir/dl" "$uvc_dir/lc.yaml" >"$uvc_dir/capl.out" 2>&1 ||
		{ cat "$uvc_dir/capl.out"; return 1; }
	tail -3 "$uvc_dir/capl.out"
	echo "(the capture through libcamera: $((SECONDS - t)) s)"
	grep -q '"libcamera"' "$uvc_dir/dl/manifest.json" ||
		{ echo "the manifest does not name libcamera"; return 1; }
	uvc_compare "$uvc_dir/dl" "$uvc_dir/ds" libcamera
}
