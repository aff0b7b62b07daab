# tests/vm/ptp.sh - ogm-sim's PTP camera over USB through libgphoto2,
# sourced by guest.sh.
#
# Peer-implementation checks: ogm-sim serve --usbip-ptp presents the rig
# camera as a USB still-image-class device (hil/ptpusb.c: PTP over USB,
# class 6/1/1) over USB/IP; the guest kernel's vhci_hcd attaches it, and
# libgphoto2 (2.5.30, the ptp2 camlib, its libusb-1.0 port driver) finds
# and drives it through the kernel's USB stack (usbfs): Debian's own
# `gphoto2` CLI and ogm's gphoto2 backend. The capture's reflectance is
# compared with the sim camera's (uvc.sh's uvc_compare). ogm-sim runs in
# real time (libusb waits are wall-clock waits).
#
# Each function is one check; every command runs under `timeout`.
# Expects: $bin, vhci_hcd loaded, lo up, uvc.sh sourced (uvc_plan,
# uvc_compare, unplug_capture, uvc_vhci).

ptp_dir=/tmp/ptp
ptp_port=3241
ptp_sim_pid=
ptp_usb= # libgphoto2's port of the camera: usb:BUS,DEV

ptp_sim() {
	timeout 600 "$bin/ogm-sim" serve ${OGM_VM_DEBUG:+-vv} --realtime -W 32 -H 24 \
		--link "$ptp_dir/l.sock" --socket "$ptp_dir/e.sock" --usbip-ptp $ptp_port \
		>>"$ptp_dir/sim.log" 2>&1 &
	ptp_sim_pid=$!
	local i
	for i in $(seq 50); do [ -S "$ptp_dir/e.sock" ] && return 0; sleep 0.1; done
	echo "ogm-sim did not start:"; cat "$ptp_dir/sim.log"; return 1
}

# The camera's sysfs device (idProduct 4f49) as libgphoto2 names its
# port: usb:BUS,DEV with three digits each. Builtins only (TCG forks slowly).
ptp_port_of() {
	local d p b n
	for d in /sys/bus/usb/devices/*; do
		[ -e "$d/idProduct" ] && read -r p <"$d/idProduct" || continue
		[ "$p" = 4f49 ] || continue
		read -r b <"$d/busnum" && read -r n <"$d/devnum" || continue
		printf 'usb:%03d,%03d\n' "$b" "$n"
		return 0
	done
	return 1
}

ptp_attach_dev() { # vhci port 1: the UVC camera may hold port 0
	timeout 10 "$bin/vm_usbip_attach" $ptp_port 1-1 1 || return 1
	local end=$((SECONDS + 30))
	while [ $SECONDS -lt $end ]; do
		ptp_usb=$(ptp_port_of) && return 0
		sleep 0.2
	done
	echo "the kernel did not enumerate 1209:4f49"; dmesg | tail -10; return 1
}

ptp_ogm() { # seconds, command, args... (rig + clock from the sim)
	local t=$1 cmd=$2; shift 2
	timeout --kill-after=5 "$t" "$bin/ogm" ${OGM_VM_DEBUG:+-vv} "$cmd" \
		--controller "sim:$ptp_dir/l.sock" --sim "$ptp_dir/e.sock" "$@"
}

# uvc_plan's plan (2 directions x 3 exposures, the whole frame), released
# by PTP InitiateCapture over USB.
ptp_plan() { # file uri
	uvc_plan "$1" "$2"
	sed -i 's/roi: \[32, 24\]}/roi: [32, 24], trigger: software}/' "$1"
	grep -q 'trigger: software' "$1"
}

# The same plan through the sim camera, on an ogm-sim of its own (the PTP
# camera takes over the rig camera's trigger, so the two cannot share one)
# in virtual time: the sim camera needs no wall-clock waits, and the
# simulation is deterministic, so this is the real-time run's dataset.
ptp_reference() { # dataset
	local pid rc
	timeout 120 "$bin/ogm-sim" serve -W 32 -H 24 --link "$ptp_dir/rl.sock" \
		--socket "$ptp_dir/re.sock" >"$ptp_dir/ref-sim.log" 2>&1 &
	pid=$!
	for i in $(seq 50); do [ -S "$ptp_dir/re.sock" ] && break; sleep 0.1; done
	uvc_plan "$ptp_dir/s.yaml" sim
	timeout 120 "$bin/ogm" capture --controller "sim:$ptp_dir/rl.sock" --sim "$ptp_dir/re.sock" \
		--yes --no-progress -o "$1" "$ptp_dir/s.yaml" >"$ptp_dir/caps.out" 2>&1
	rc=$?
	kill $pid 2>/dev/null; wait $pid 2>/dev/null
	[ $rc -eq 0 ] || cat "$ptp_dir/caps.out"
	return $rc
}

# Attached, enumerated, seen by gphoto2 and by ogm, then a capture whose
# reflectance agrees with the sim camera's.
ptp_usb() {
	local ds=$ptp_dir/ds ref=$ptp_dir/sim t0
	rm -rf "$ptp_dir" && mkdir -p "$ptp_dir"
	ptp_sim || return 1
	t0=$SECONDS
	ptp_attach_dev || { tail -20 "$ptp_dir/sim.log"; return 1; }
	echo "attached as $ptp_usb"
	timeout 60 gphoto2 --auto-detect >"$ptp_dir/gphoto2.out" 2>&1
	timeout 60 gphoto2 --port "$ptp_usb" --summary >>"$ptp_dir/gphoto2.out" 2>&1
	grep -E 'usb:|Manufacturer|Model:|Serial' "$ptp_dir/gphoto2.out"
	grep -q "USB PTP Class Camera *$ptp_usb" "$ptp_dir/gphoto2.out" ||
		{ cat "$ptp_dir/gphoto2.out"; echo "gphoto2 --auto-detect does not list $ptp_usb"; return 1; }
	grep -q 'Model: ogm-sim PTP camera' "$ptp_dir/gphoto2.out" &&
		grep -q 'Serial Number: SIMPTP0001' "$ptp_dir/gphoto2.out" ||
		{ cat "$ptp_dir/gphoto2.out"; echo "gphoto2 --summary"; return 1; }
	timeout 60 "$bin/ogm" list --json >"$ptp_dir/list.json" 2>"$ptp_dir/list.err" ||
		{ cat "$ptp_dir/list.err"; return 1; }
	jq -c ".cameras[] | select(.uri == \"gphoto2:$ptp_usb\") | {uri, model, driver,
		min_exposure_us, max_exposure_us}" "$ptp_dir/list.json" | tee "$ptp_dir/cam.json"
	jq -e '.model == "ogm-sim PTP camera" and .driver == "gphoto2" and .min_exposure_us == 500 and
		.max_exposure_us == 30000000' "$ptp_dir/cam.json" >/dev/null ||
		{ echo "ogm list does not show gphoto2:$ptp_usb"; cat "$ptp_dir/list.err"; return 1; }
	ptp_ogm 30 shutter open >/dev/null 2>&1 || return 1
	ptp_plan "$ptp_dir/p.yaml" "gphoto2:$ptp_usb" || return 1
	ptp_ogm 150 capture --yes --no-progress -o "$ds" "$ptp_dir/p.yaml" \
		>"$ptp_dir/cap.out" 2>&1 ||
		{ cat "$ptp_dir/cap.out"; echo "ogm-sim:"; tail -20 "$ptp_dir/sim.log"; return 1; }
	echo "captured through gphoto2:$ptp_usb in $((SECONDS - t0)) s since the attach"
	# the sim camera's: uvc_capture's (the same plan, size and seed) if
	# it ran, else its own
	[ -f "${uvc_dir:-}/ds/manifest.json" ] && ref=$uvc_dir/ds || ptp_reference "$ref" || return 1
	uvc_compare "$ds" "$ref" gphoto2
}

# Unplug mid-capture (vhci detach): a safe stop naming the fault; plugged
# in again (a new device number), --resume with the camera's new port
# completes the dataset.
ptp_usb_unplug() {
	local ds=$ptp_dir/du out=$ptp_dir/capu.out t0=$SECONDS
	[ -n "$ptp_usb" ] || { echo "not attached (gphoto2_usb)"; return 1; }
	# one exposure: what is tested is the stop and the resume
	ptp_plan "$ptp_dir/u.yaml" gphoto2: && sed -i 's|^exposures: .*|exposures: [1/100]|' "$ptp_dir/u.yaml" ||
		return 1
	unplug_capture ptp_ogm "$ds" "$ptp_dir/u.yaml" 1 "$out" ||
		{ echo "ogm-sim:"; tail -20 "$ptp_dir/sim.log"; return 1; }
	local old=$ptp_usb
	ptp_attach_dev || { echo "not attached again"; return 1; }
	echo "attached again as $ptp_usb (was $old)"
	ptp_ogm 150 capture --yes --no-progress --resume "$ds" >"$out.2" 2>&1 ||
		{ cat "$out.2"; echo "resume failed"; return 1; }
	grep 'already done' "$out.2"
	timeout 60 "$bin/ogm" verify "$ds" || { echo "resumed dataset does not verify"; return 1; }
	echo "unplugged, resumed and verified in $((SECONDS - t0)) s"
}

# vhci_hcd's detach removes the device; ogm-sim notices the client left.
ptp_usb_detach() {
	local i n0 ok=1
	n0=$(grep -c 'ptp usb: USB/IP client left' "$ptp_dir/sim.log")
	ptp_port_of >/dev/null || { echo "not attached"; ok=0; }
	echo 1 >"$uvc_vhci/detach" 2>/dev/null
	for i in $(seq 50); do ptp_port_of >/dev/null || break; sleep 0.2; done
	ptp_port_of >/dev/null && { echo "the device is still there after detach"; ok=0; }
	for i in $(seq 50); do
		[ "$(grep -c 'ptp usb: USB/IP client left' "$ptp_dir/sim.log")" -gt "$n0" ] && break
		sleep 0.2
	done
	[ "$(grep -c 'ptp usb: USB/IP client left' "$ptp_dir/sim.log")" -gt "$n0" ] ||
		{ echo "ogm-sim did not notice"; ok=0; }
	[ -n "$ptp_sim_pid" ] && kill "$ptp_sim_pid" 2>/dev/null && wait "$ptp_sim_pid" 2>/dev/null
	ptp_sim_pid=
	echo "--- ogm-sim log (tail)"; tail -5 "$ptp_dir/sim.log"
	[ -d /tmp/out ] && cp -r "$ptp_dir" /tmp/out/ptp 2>/dev/null
	[ $ok = 1 ]
}
