# tests/vm/usb_ctrl.sh - the controller over real USB, sourced by guest.sh.
#
# ogm-sim serve --usb-gadget presents the simulated controller through
# configfs + FunctionFS on dummy_hcd; the host's `ogm` reaches it with
# libusb (the default `usb` controller spec, found by VID:PID) while the
# sim camera and clock stay on ogm-sim's endpoint socket. ogm-sim runs in
# real-time mode: libusb waits in wall-clock time, so rig time must too.
#
# Each function is one check: it asserts concrete outcomes and prints what
# it saw. Every command runs under `timeout`, so nothing can hang the VM.
# Expects: $bin (the build's bin dir), $repo, UDC dummy_udc.0 present.

usb_dir=/tmp/usb
usb_gadget=/sys/kernel/config/usb_gadget/ogm-sim
usb_sim_pid=

# ogm with the sim endpoint (clock + camera); the controller is USB.
usb_ogm() { # seconds, command, args...
	local t=$1 cmd=$2; shift 2
	timeout --kill-after=5 "$t" "$bin/ogm" ${OGM_VM_DEBUG:+-vv} "$cmd" --controller usb --sim "$usb_dir/e.sock" "$@"
}

# The sysfs directory of the enumerated device 1209:4f47, or nothing.
usb_sysdev() {
	local d
	for d in /sys/bus/usb/devices/*; do
		[ -f "$d/idVendor" ] || continue
		if [ "$(cat "$d/idVendor")" = 1209 ] && [ "$(cat "$d/idProduct")" = 4f47 ]; then
			echo "$d"; return 0
		fi
	done
	return 1
}

# Waits up to $1 s for the device to be enumerated (or, with "gone", removed).
usb_wait_dev() {
	local i
	for i in $(seq $(($1 * 10))); do
		if [ "${2:-}" = gone ]; then usb_sysdev >/dev/null || return 0
		else usb_sysdev >/dev/null && return 0; fi
		sleep 0.1
	done
	return 1
}

usb_sim_start() {
	rm -rf "$usb_dir" && mkdir -p "$usb_dir"
	# Killed by usb_sim_stop; the timeout is the backstop if guest.sh dies.
	timeout 300 "$bin/ogm-sim" serve ${OGM_VM_DEBUG:+-vv} --realtime --usb-gadget dummy_udc.0 \
		--link "$usb_dir/l.sock" --socket "$usb_dir/e.sock" -W 64 -H 64 -S white \
		>"$usb_dir/sim.log" 2>&1 &
	usb_sim_pid=$!
	if ! usb_wait_dev 10; then
		echo "no USB device 1209:4f47 enumerated; ogm-sim log:"; cat "$usb_dir/sim.log"
		return 1
	fi
	[ "$(cat $usb_gadget/UDC)" = dummy_udc.0 ] || { echo "gadget not bound"; return 1; }
	echo "ogm-sim $usb_sim_pid: gadget bound to $(cat $usb_gadget/UDC), device $(usb_sysdev)"
}

# The enumerated device carries the STM32 firmware's descriptors
# (firmware/stm32f4/usb_desc.c, protocol/ogm_usb.h), as the kernel read them.
usb_descriptors() {
	local d i e n_in=0 n_out=0 bad=0
	d=$(usb_sysdev) || { echo "device not enumerated"; return 1; }
	expect() { # file, value
		local got; got=$(cat "$1" 2>/dev/null)
		if [ "$got" = "$2" ]; then echo "  ${1#"$d"/} = $got"
		else echo "  ${1#"$d"/} = '$got', expected '$2'"; bad=1; fi
	}
	expect "$d/idVendor" 1209
	expect "$d/idProduct" 4f47
	expect "$d/bcdDevice" 0100
	expect "$d/version" " 2.00"
	expect "$d/bDeviceClass" 00
	expect "$d/bNumConfigurations" 1
	expect "$d/bConfigurationValue" 1
	expect "$d/bMaxPower" 100mA
	expect "$d/speed" 12
	expect "$d/manufacturer" "OGM project"
	expect "$d/product" "OGM rig controller"
	expect "$d/serial" SIM0001
	expect "$d/bNumInterfaces" " 1"
	i=$(ls -d "$d"/*:1.0 2>/dev/null) || { echo "no interface 0"; return 1; }
	expect "$i/bInterfaceNumber" 00
	expect "$i/bInterfaceClass" ff
	expect "$i/bInterfaceSubClass" 00
	expect "$i/bInterfaceProtocol" 00
	expect "$i/bNumEndpoints" 02
	for e in "$i"/ep_*; do
		expect "$e/type" Bulk
		expect "$e/wMaxPacketSize" 0040
		case $(cat "$e/direction") in
		in) n_in=$((n_in + 1)) ;;
		out) n_out=$((n_out + 1)) ;;
		esac
	done
	echo "  bulk endpoints: $n_in in, $n_out out"
	[ $bad -eq 0 ] && [ $n_in -eq 1 ] && [ $n_out -eq 1 ]
}

# `ogm list` finds the controller through libusb by VID:PID, with its strings.
usb_list() {
	timeout 30 "$bin/ogm" list >"$usb_dir/list.out" 2>&1
	local rc=$?
	cat "$usb_dir/list.out"
	[ $rc -eq 0 ] && grep -q '1209:4f47' "$usb_dir/list.out" &&
		grep -q 'SIM0001' "$usb_dir/list.out" && ! grep -q 'none found (USB' "$usb_dir/list.out"
}

# The steps column of axis N in `ogm status`: "axis 0 camera 15.008 deg 667 steps".
usb_steps() { awk -v a="$1" '$1 == "axis" && $2 == a {print $6}' "$2"; }

# status (identify handshake over USB), home, move, exact positions after.
usb_rig() {
	local s=$usb_dir/status.out
	# Separate processes, as an operator runs them, with the rig's default
	# 5 s dead-man: loading ogm over 9p under TCG takes seconds between
	# them, so this also checks that a cleanly exiting ogm hands the rig
	# over instead of leaving the dead-man to latch a fault.
	usb_ogm 30 status >"$s" 2>&1 || { cat "$s"; echo "status failed"; return 1; }
	cat "$s"
	grep -q '^controller  usb' "$s" && grep -q '^firmware    0.1.0' "$s" &&
		grep -q 'firmware 0.1.0 (build .*), protocol 1' "$s" ||
		{ echo "no identify over USB"; return 1; }
	usb_ogm 45 home >"$usb_dir/home.out" 2>&1 || { cat "$usb_dir/home.out"; echo "home failed"; return 1; }
	cat "$usb_dir/home.out"
	grep -q '^homed' "$usb_dir/home.out" || return 1
	usb_ogm 30 move camera=15 light_el=30 light_az=90 >"$usb_dir/move.out" 2>&1 ||
		{ cat "$usb_dir/move.out"; echo "move failed"; return 1; }
	usb_ogm 30 status >"$s" 2>&1 || { cat "$s"; return 1; }
	cat "$s"
	# 16000 steps/rev: 15 deg -> 666.7 -> 667, 30 deg -> 1333, 90 deg -> 4000.
	grep -q '^state       idle' "$s" &&
		[ "$(usb_steps 0 "$s")" = 667 ] && [ "$(usb_steps 1 "$s")" = 0 ] &&
		[ "$(usb_steps 2 "$s")" = 1333 ] && [ "$(usb_steps 3 "$s")" = 4000 ] &&
		[ "$(usb_steps 4 "$s")" = 0 ] || { echo "positions after the move are not exact"; return 1; }
}

usb_plan() {
	cat >"$usb_dir/plan.yaml" <<-EOF
	sample: silk-red
	white: white
	camera: {uri: sim, roi: [16, 16]}
	directions: [[20, 0], [30, 90], [40, 180], [50, 270]]
	exposures: [1/400, 1/100]
	passes: [dark, white, sample]
	EOF
}

# Every (pass, theta, phi) of the manifest, sorted, one per line.
usb_manifest_dirs() {
	jq -r '.captures[] | "\(.pass) \(.theta_deg) \(.phi_deg)"' "$1/manifest.json" | sort
}

# The dataset is complete: 4 directions in each of the white and sample
# passes, every listed file present with its checksum, 4 reflectance rows.
usb_dataset_ok() { # dir
	local ds=$1 n f sum want
	[ -f "$ds/manifest.json" ] || { echo "no manifest in $ds"; return 1; }
	usb_manifest_dirs "$ds" >"$ds.dirs"
	printf '%s\n' "sample 20 0" "sample 30 90" "sample 40 180" "sample 50 270" \
		"white 20 0" "white 30 90" "white 40 180" "white 50 270" | sort >"$ds.want"
	diff "$ds.want" "$ds.dirs" || { echo "manifest directions differ from the plan's"; return 1; }
	jq -r '.captures[].files[] | "\(.path) \(.sha256)"' "$ds/manifest.json" >"$ds.files"
	n=0
	while read -r f sum; do
		want=$(sha256sum "$ds/$f" | cut -d' ' -f1)
		[ "$want" = "$sum" ] || { echo "checksum of $f: $want, manifest $sum"; return 1; }
		n=$((n + 1))
	done <"$ds.files" # no process substitution: the guest has no /dev/fd
	[ $n -eq 12 ] || { echo "manifest lists $n files, expected 12"; return 1; }
	[ "$(tail -n +2 "$ds/reflectance/sample/directions.csv" | wc -l)" -eq 4 ] ||
		{ echo "directions.csv rows differ"; return 1; }
	echo "dataset $ds: 8 directions, $n files, checksums valid"
}

# A small plan captured over USB + the sim camera endpoint.
usb_capture() {
	usb_plan
	usb_ogm 90 capture --yes --no-progress -o "$usb_dir/ds1" "$usb_dir/plan.yaml" \
		>"$usb_dir/cap1.out" 2>&1
	local rc=$?
	cat "$usb_dir/cap1.out"
	[ $rc -eq 0 ] || { echo "capture exited $rc"; return 1; }
	grep -q 'ogm: controller usb' "$usb_dir/cap1.out" ||
		{ echo "capture did not use the USB controller"; return 1; }
	grep -q 'link reconnects: 0' "$usb_dir/cap1.out" || return 1
	usb_dataset_ok "$usb_dir/ds1"
}

# Unplug mid-run: the UDC is unbound while the sample pass runs and bound
# again 1 s later. The capture must reconnect, redo the direction and end
# with the same directions as the uninterrupted run.
usb_unplug() {
	local ds=$usb_dir/ds2 out=$usb_dir/cap2.out i cap
	usb_plan
	usb_ogm 120 capture --yes --no-progress -o "$ds" "$usb_dir/plan.yaml" >"$out" 2>&1 &
	cap=$!
	# Wait for the first sample direction's file: the run is mid-pass.
	for i in $(seq 900); do
		ls "$ds"/hdr/sample/*.exr >/dev/null 2>&1 && break
		kill -0 $cap 2>/dev/null || break
		sleep 0.1
	done
	if ! ls "$ds"/hdr/sample/*.exr >/dev/null 2>&1; then
		wait $cap; cat "$out"; echo "capture never reached the sample pass"; return 1
	fi
	echo "unplug: unbinding the UDC after $(ls "$ds"/hdr/sample | wc -l) sample file(s)"
	local plug=ok
	echo >"$usb_gadget/UDC"
	usb_wait_dev 5 gone || plug="device still enumerated after unbind"
	sleep 1
	echo dummy_udc.0 >"$usb_gadget/UDC"
	usb_wait_dev 10 || plug="device not enumerated again after bind"
	echo "replug: bound again to $(cat $usb_gadget/UDC)"
	wait $cap
	local rc=$?
	cat "$out"
	[ "$plug" = ok ] || { echo "$plug"; return 1; }
	[ $rc -eq 0 ] || { echo "capture exited $rc"; return 1; }
	grep -q 'controller link lost (usb' "$out" &&
		grep -q 'controller link problem .*reconnecting and redoing the direction' "$out" ||
		{ echo "no disconnect logged"; return 1; }
	grep -q 'controller link back (usb' "$out" || { echo "no reconnect logged"; return 1; }
	grep -Eq 'link reconnects: [1-9]' "$out" || { echo "summary shows no reconnect"; return 1; }
	usb_dataset_ok "$ds" || return 1
	cmp "$usb_dir/ds1.dirs" "$ds.dirs" || { echo "directions differ from the uninterrupted run"; return 1; }
	echo "same directions as the uninterrupted run"
}

usb_sim_stop() {
	[ -n "$usb_sim_pid" ] || return 0
	kill "$usb_sim_pid" 2>/dev/null
	local i
	for i in $(seq 50); do kill -0 "$usb_sim_pid" 2>/dev/null || break; sleep 0.1; done
	kill -9 "$usb_sim_pid" 2>/dev/null
	wait "$usb_sim_pid" 2>/dev/null
	echo "--- ogm-sim log"; cat "$usb_dir/sim.log"
	usb_sim_pid=
	# ogm-sim removes its gadget on exit.
	[ ! -e "$usb_gadget" ]
}
