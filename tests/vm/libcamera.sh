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
# The same checks run again through bookworm-backports' libcamera 0.3
# (lc_v03: the ogm and vm_uvc_exposure of libcamera03-build.sh, in
# $lc_bin; their files carry $lc_v).
#
# Expects uvc.sh's state: $bin, $repo, $uvc_dir, the camera attached.

lc_udevd_pid=
lc_udev_root=$repo/build-vm/udev
lc_bin=$bin lc_v=

lc_v03() { # check function: run it through libcamera 0.3's binaries
	local lc_bin=$build/libcamera03/bin lc_v=03
	[ -x "$lc_bin/ogm" ] ||
		{ echo "no ogm against libcamera 0.3 in $lc_bin (libcamera03-build.sh failed?)"; return 1; }
	"$@"
}

lc_ogm() { # seconds, command, args...: uvc_ogm through libcamera's ogm
	local t=$1 cmd=$2; shift 2
	lc_ns timeout --kill-after=5 "$t" "$lc_bin/ogm" ${OGM_VM_DEBUG:+-vv} "$cmd" \
		--controller "sim:$uvc_dir/l.sock" --sim "$uvc_dir/e.sock" "$@"
}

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
# Y16; 0.3 lists it as R16, which proves 0.3 ran); its URI goes to the
# next checks in $lc_uri. Whether 0.3 finds the camera without the
# firmware-node workaround is printed, not checked.
lc_uri=
libcamera_list() {
	local j=$uvc_dir/lclist$lc_v.json
	lc_uri=
	# attached again (and lit) if a failed uvc_unplug left it detached
	if ! uvc_node >/dev/null; then
		uvc_attach_dev && uvc_ogm 30 shutter open >/dev/null ||
			{ echo "the camera is not attached"; return 1; }
	fi
	lc_udev || return 1
	if [ -n "$lc_v" ]; then # (0.0.3 is known to need it)
		timeout 60 "$lc_bin/ogm" list --json 2>"$uvc_dir/lclist0.err" |
			jq -r '[.cameras[] | select(.driver == "libcamera") | .uri] |
				"without the firmware-node workaround: \(length) libcamera camera(s) \(join(" "))"'
		grep -h 'controller ID' "$uvc_dir/lclist0.err"
	fi
	lc_ns timeout 60 "$lc_bin/ogm" list --json >"$j" 2>"$uvc_dir/lclist.err" ||
		{ cat "$uvc_dir/lclist.err"; return 1; }
	jq -c '.cameras[] | select(.driver == "libcamera")' "$j" | tee "$uvc_dir/lccam.json"
	lc_uri=$(jq -r .uri "$uvc_dir/lccam.json" | head -1)
	[[ $lc_uri == libcamera:/ogm-vm/vhci_hcd.0-* ]] ||
		{ echo "no libcamera camera under the firmware node"; cat "$uvc_dir/lclist.err"; lc_uri=; return 1; }
	jq -e --arg v "$lc_v" '(.model | startswith("ogm-sim UVC camera")) and .exposure_control and
		.linear_raw and .min_exposure_us == 100 and .max_exposure_us == 1000000 and
		(.formats | split(" ") | index("SRGGB16:64x48")) and
		(.formats | test("YUYV:")) and
		(($v == "") == (.formats | split(" ") | index("R16:64x48") == null))' \
		"$uvc_dir/lccam.json" >/dev/null
}

# Exposure changes through libcamera (vm_uvc_exposure, uvc_exposure.c):
# 8, 32, 8 ms; the 32 ms frame must carry 4x the 8 ms signal (a frame
# from before the change, of which the truth file must show at least 2,
# would carry 1x), back at 8 ms 1x again. Through 0.3 on its R16, the
# camera's Y16 (0.0.3 does not map it; 0.3's SRGGB16 is the capture's):
# the truth file must show Y16 frames at 32 ms.
libcamera_exposure() {
	[ -n "$lc_uri" ] || { echo "no camera (libcamera_list)"; return 1; }
	# the scene needs light: a capture before this (uvc_capture's) ends
	# with the shutter closed
	uvc_ogm 30 shutter open >/dev/null 2>&1 || return 1
	lc_ns timeout 90 "$lc_bin/vm_uvc_exposure" "$lc_uri" "$uvc_dir/truth.csv" 2 \
		${lc_v:+grey}
}

# The plan of uvc_capture through libcamera: its reflectance agrees with
# the sim camera's dataset within 2 % (uvc_compare), and the manifest
# says libcamera took it.
libcamera_capture() {
	[ -n "$lc_uri" ] || { echo "no camera (libcamera_list)"; return 1; }
	local t=$SECONDS ds=$uvc_dir/dl$lc_v out=$uvc_dir/capl$lc_v.out
	uvc_sim_dataset || return 1
	uvc_plan "$uvc_dir/lc.yaml" "$lc_uri"
	echo "(sim camera's dataset: $((SECONDS - t)) s)"
	t=$SECONDS
	lc_ogm 200 capture --yes --no-progress -o "$ds" "$uvc_dir/lc.yaml" >"$out" 2>&1 ||
		{ cat "$out"; return 1; }
	tail -3 "$out"
	echo "(the capture through libcamera: $((SECONDS - t)) s)"
	grep -q '"libcamera"' "$ds/manifest.json" ||
		{ echo "the manifest does not name libcamera"; return 1; }
	uvc_compare "$ds" "$uvc_dir/ds" "libcamera$lc_v"
}

# `ogm camera` through libcamera: the ControlInfoMap's controls in
# libcamera's names with ranges and the origin of each value, the
# camera's properties read-only; AnalogueGain set, which the UVC
# pipeline writes as uvcvideo's `gain` (read back through V4L2, not
# through libcamera, whose UVC metadata reports no AnalogueGain: the set
# must be said to be unconfirmed); an unknown name, a value out of range
# and a property refused, naming the control (0.0.3 only).
libcamera_controls() {
	[ -n "$lc_uri" ] || { echo "no camera (libcamera_list)"; return 1; }
	local o=$lc_bin/ogm j=$uvc_dir/lcctl$lc_v.json e=$uvc_dir/lcctl$lc_v.err n g
	n=v4l2:$(uvc_node) || return 1
	lc_ns timeout 30 "$o" camera "$lc_uri" --json >"$j" || return 1
	jq -r '.controls[] | "  \(.name) = \(.value) [\(.min // "")..\(.max // "")] \(.value_origin // "")\(if .writable then "" else " read-only" end)"' "$j"
	jq -e '[.controls[] | {(.name): .}] | add | .ExposureTime.min == "100" and
		.ExposureTime.max == "1000000" and .ExposureTime.unit == "us" and
		.ExposureTime.writable and .AnalogueGain.writable and .AnalogueGain.type == "float" and
		.AnalogueGain.value_origin == "default" and .AeEnable.type == "bool" and
		(.Model.writable | not) and (.Model.value | startswith("ogm-sim UVC camera"))' \
		"$j" >/dev/null || { echo "controls missing or wrong"; return 1; }
	lc_ns timeout 30 "$o" camera "$lc_uri" --set AnalogueGain=2 --get AnalogueGain --json \
		>"$j.set" 2>"$e" || { cat "$e"; return 1; }
	cat "$e"
	jq -c . "$j.set"
	jq -e '(.value | tonumber) == 2 and (.value_origin == "metadata" or .value_origin == "sent")' \
		"$j.set" >/dev/null || { echo "AnalogueGain 2 not kept"; return 1; }
	if jq -e '.value_origin == "sent"' "$j.set" >/dev/null; then
		grep -q 'not confirmed' "$e" || { echo "an unconfirmed set not said so"; return 1; }
	fi
	# the device's gain through V4L2 (unity 16): above unity now (the
	# captures after this send AnalogueGain 1 themselves)
	g=$(timeout 30 "$bin/ogm" camera "$n" --get gain) || return 1
	echo "V4L2 gain after AnalogueGain=2: $g (unity 16)"
	[ "$g" -gt 16 ] || { echo "AnalogueGain did not reach the camera"; return 1; }
	# the refusals are ogm's code on the library's ControlInfoMap: once
	# (each libcamera process costs seconds under TCG)
	[ -z "$lc_v" ] || return 0
	lc_refused "$e" NOT_FOUND "no control 'Nope'" --get Nope || return 1
	lc_refused "$e" RANGE "AnalogueGain=99 is outside" --set AnalogueGain=99 || return 1
	lc_refused "$e" STATE "Model is a property of the camera: read-only" --set Model=x
}

lc_refused() { # errfile, error name, message part, ogm camera options...
	local e=$1 err=$2 m=$3; shift 3
	if lc_ns timeout 30 "$lc_bin/ogm" camera "$lc_uri" "$@" 2>"$e"; then
		echo "accepted: $*"; return 1
	fi
	cat "$e"
	grep -q "OGM_ERR_$err" "$e" && grep -q -F "$m" "$e" || { echo "not refused so: $*"; return 1; }
}

# Unplug mid-capture through libcamera (uvc_unplug's for V4L2, with one
# exposure): the camera detached once the first white HDR file exists; libcamera fails
# the request and reports the camera removed, the capture stops safely
# with OGM_ERR_DISCONNECTED, shutter closed, --resume named. Attached
# again (udev processes it), --resume completes and `ogm verify` passes.
libcamera_unplug() {
	[ -n "$lc_uri" ] || { echo "no camera (libcamera_list)"; return 1; }
	local ds=$uvc_dir/dlu$lc_v out=$uvc_dir/caplu$lc_v.out t=$SECONDS
	# one exposure (as gphoto2_usb_unplug): the stop and the resume are
	# what is checked, and each frame costs time (two directions: with
	# one the white pass comes last and the capture ends before the detach)
	uvc_plan "$uvc_dir/lu.yaml" "$lc_uri" &&
		sed -i 's|^exposures: .*|exposures: [1/100]|' "$uvc_dir/lu.yaml" || return 1
	unplug_capture lc_ogm "$ds" "$uvc_dir/lu.yaml" 0 "$out" || return 1
	echo "(stopped $((SECONDS - t)) s after the start)"
	grep -m1 'disconnected' "$out"
	uvc_wait_node 10 gone
	uvc_attach_dev || { echo "not attached again"; return 1; }
	lc_udevadm settle --timeout=30
	lc_ogm 150 capture --yes --no-progress --resume "$ds" >"$out.2" 2>&1 ||
		{ cat "$out.2"; echo "resume failed"; return 1; }
	grep 'already done' "$out.2"
	timeout 60 "$bin/ogm" verify "$ds" || { echo "resumed dataset does not verify"; return 1; }
}
