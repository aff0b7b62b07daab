# tests/vm/uvc.sh - ogm-sim's UVC camera through the kernel's uvcvideo,
# sourced by guest.sh.
#
# Peer-implementation checks: ogm-sim serve --usbip presents the rig camera
# as a UVC 1.10 device over USB/IP (hil/uvcdev.c); the guest kernel's
# vhci_hcd attaches it (tests/vm/usbip_attach.c does what `usbip attach`
# does) and uvcvideo binds it, so ogm's V4L2 backend meets a real UVC
# driver: the kernel's descriptor parsing, control mapping (auto_exposure,
# exposure_time_absolute, gain), probe/commit and bulk payload decoding.
# The simulator's truth file (--uvc-truth) says which exposure each frame
# really had. ogm-sim runs in real time (V4L2 waits are wall-clock waits).
#
# Each function is one check; every command runs under `timeout`.
# Expects: $bin, vhci_hcd and uvcvideo loaded, lo up.

uvc_dir=/tmp/uvc
uvc_port=3240
uvc_vhci=/sys/devices/platform/vhci_hcd.0
uvc_sim_pid=

uvc_sim() { # extra ogm-sim options... (a new truth file each time)
	rm -f "$uvc_dir/truth.csv"
	timeout 1500 "$bin/ogm-sim" serve ${OGM_VM_DEBUG:+-vv} --realtime -W 32 -H 24 \
		--link "$uvc_dir/l.sock" --socket "$uvc_dir/e.sock" --usbip $uvc_port \
		--uvc-truth "$uvc_dir/truth.csv" "$@" >>"$uvc_dir/sim.log" 2>&1 &
	uvc_sim_pid=$!
	local i
	for i in $(seq 50); do [ -S "$uvc_dir/e.sock" ] && return 0; sleep 0.1; done
	echo "ogm-sim did not start:"; cat "$uvc_dir/sim.log"; return 1
}

uvc_sim_kill() {
	[ -n "$uvc_sim_pid" ] || return 0
	kill "$uvc_sim_pid" 2>/dev/null; wait "$uvc_sim_pid" 2>/dev/null
	uvc_sim_pid=
}

# The capture node uvcvideo made for the camera: /dev/videoN, or nothing.
uvc_node() { # builtins only: it runs in loops, and a fork is slow under TCG
	local d name index
	for d in /sys/class/video4linux/video*; do
		read -r name <"$d/name" 2>/dev/null || continue
		read -r index <"$d/index" 2>/dev/null || continue
		# uvcvideo names it "PRODUCT: ENTITY", cut at 31 characters
		[[ $name == "ogm-sim UVC camera"* ]] && [ "$index" = 0 ] &&
			{ echo "/dev/${d##*/}"; return 0; }
	done
	return 1
}

uvc_wait_node() { # seconds [gone]
	local end=$((SECONDS + $1))
	while [ $SECONDS -lt $end ]; do
		if [ "${2:-}" = gone ]; then uvc_node >/dev/null || return 0
		else uvc_node >/dev/null && return 0; fi
		sleep 0.2
	done
	return 1
}

uvc_attach_dev() {
	timeout 10 "$bin/vm_usbip_attach" $uvc_port 1-1 0 && uvc_wait_node 60
}

uvc_ogm() { # seconds, command, args... (rig + clock from the sim)
	local t=$1 cmd=$2; shift 2
	timeout --kill-after=5 "$t" "$bin/ogm" ${OGM_VM_DEBUG:+-vv} "$cmd" \
		--controller "sim:$uvc_dir/l.sock" --sim "$uvc_dir/e.sock" "$@"
}

uvc_attach() {
	rm -rf "$uvc_dir" && mkdir -p "$uvc_dir"
	uvc_sim --uvc-latency 2 || return 1
	uvc_attach_dev || {
		echo "no uvcvideo node; dmesg:"; dmesg | tail -20 | sed 's/^/  /'
		grep -H . /sys/class/video4linux/*/name
		echo "ogm-sim:"; tail -40 "$uvc_dir/sim.log"; return 1
	}
	dmesg | grep -i -E 'uvcvideo|usb 3-1|vhci' | tail -6
	local n; n=$(uvc_node)
	echo "uvcvideo bound: $n ($(cat "/sys/class/video4linux/${n#/dev/}/name"))"
	ls -d /sys/bus/usb/drivers/uvcvideo/*:1.0 >/dev/null 2>&1 ||
		{ echo "uvcvideo is not bound to interface 0"; return 1; }
	# the scene needs light: the shutter open, as a capture leaves it
	uvc_ogm 30 shutter open >"$uvc_dir/shutter.out" 2>&1 || { cat "$uvc_dir/shutter.out"; return 1; }
}

uvc_list() {
	local n; n=$(uvc_node) || return 1
	timeout 30 "$bin/ogm" list --json >"$uvc_dir/list.json" 2>"$uvc_dir/list.err" ||
		{ cat "$uvc_dir/list.err"; return 1; }
	jq -c ".cameras[] | select(.uri == \"v4l2:$n\")" "$uvc_dir/list.json" | tee "$uvc_dir/cam.json"
	jq -e '(.model | startswith("ogm-sim UVC camera")) and .exposure_control and .linear_raw and
		.min_exposure_us == 100 and .max_exposure_us == 1000000 and
		.driver == "v4l2:uvcvideo"' "$uvc_dir/cam.json" >/dev/null
}

uvc_controls() {
	local n o="$bin/ogm" j=$uvc_dir/ctl.json
	n=v4l2:$(uvc_node) || return 1
	timeout 30 "$o" camera "$n" --json >"$j" || return 1
	jq -r '.controls[] | select(.name | test("exposure|gain")) | "  \(.name) = \(.value) [\(.min)..\(.max)]"' "$j"
	# Opening through the backend switched auto exposure off.
	jq -e '[.controls[] | {(.name): .value}] | add | .auto_exposure == "Manual Mode" and
		.exposure_time_absolute and .gain' "$j" >/dev/null ||
		{ echo "controls missing, or auto exposure not manual after open"; return 1; }
	[ "$(timeout 30 "$o" camera "$n" --set gain=32 --set exposure_time_absolute=250 \
		--get exposure_time_absolute)" = 250 ] || { echo "exposure not read back"; return 1; }
	grep -q 'gain = 32' <<<"$(timeout 30 "$o" camera "$n")" || { echo "gain 32 not kept"; return 1; }
	[ "$(timeout 30 "$o" camera "$n" --set gain=16 --get gain)" = 16 ] ||
		{ echo "gain not read back"; return 1; }
	# With auto exposure back on (in the same process: opening the camera
	# switches it to manual), uvcvideo turns the camera's stall ("wrong
	# state") into EACCES: ogm says the control refused.
	if timeout 30 "$o" camera "$n" --set "auto_exposure=Aperture Priority Mode" \
		--set exposure_time_absolute=40 2>"$uvc_dir/ctl.err"; then
		echo "exposure accepted under auto exposure"; return 1
	fi
	cat "$uvc_dir/ctl.err"
	grep -q "Permission denied" "$uvc_dir/ctl.err" || { echo "not EACCES"; return 1; }
}

# ogm snap at 1, 2, 4 and 8 ms: the mean is a + b t within the noise.
# OpenImageIO's iinfo (a peer reader) gives the G channel means.
uvc_snap_linear() {
	local n e
	n=v4l2:$(uvc_node) || return 1
	for e in 0.001 0.002 0.004 0.008; do
		timeout 60 "$bin/ogm" snap "$n" --exposure $e -o "$uvc_dir/snap$e.exr" ||
			return 1
	done
	iinfo --stats "$uvc_dir"/snap0.00{1,2,4,8}.exr | awk -v e="0.001 0.002 0.004 0.008" \
		'BEGIN{split(e, t)} /Stats Avg:/{print t[++k], $4}' >"$uvc_dir/lin.txt"
	cat "$uvc_dir/lin.txt"
	python3 - "$uvc_dir/lin.txt" <<-'EOF'
	import sys
	p = [tuple(map(float, l.split())) for l in open(sys.argv[1])]
	n = len(p); sx = sum(t for t, _ in p); sy = sum(m for _, m in p)
	b = (n * sum(t * m for t, m in p) - sx * sy) / (n * sum(t * t for t, _ in p) - sx * sx)
	a = (sy - b * sx) / n
	worst = max(abs(m - a - b * t) / (b * t) for t, m in p)
	print("fit: black %.1f DN, %.0f DN/s; worst residual %.2f %% of the signal" % (a, b, 100 * worst))
	# the frame mean over 768 green values: its noise is well under 1 %
	sys.exit(0 if n == 4 and worst < 0.02 and abs(a - 1024) < 30 else 1)
	EOF
}

# The whole 32 x 24 frame as the ROI: the simulator draws a sample's
# texture for the size it renders, so a 16x16 view is not the centre of
# a 32x24 one (the white plate has no texture and would hide that).
uvc_plan() { # file uri
	cat >"$1" <<-EOF
	sample: silk-red
	white: white
	camera: {uri: "$2", roi: [32, 24]}
	directions: [[20, 0], [40, 180]]
	exposures: [1/400, 1/100, 1/25]
	passes: [dark, white, sample]
	EOF
}

# The plan through the sim camera (same ogm-sim, same rig) into
# $uvc_dir/ds, once: the reference for uvc_capture and libcamera_capture.
uvc_sim_dataset() {
	[ -f "$uvc_dir/ds/manifest.json" ] && return 0
	uvc_plan "$uvc_dir/s.yaml" sim
	uvc_ogm 150 capture --yes --no-progress -o "$uvc_dir/ds" "$uvc_dir/s.yaml" \
		>"$uvc_dir/caps.out" 2>&1 || { cat "$uvc_dir/caps.out"; return 1; }
}

# Each direction's reflectance EXR of dataset A and of the sim camera's
# dataset S (the same 2-direction plan), compared by iinfo's (OpenImageIO)
# channel means: they must agree within 2 %.
uvc_compare() { # A S label
	local f files=() cmp=${1%/}.cmp-$3.txt
	# (no process substitution: the guest has no /dev/fd)
	tail -n +2 "$1/reflectance/sample/directions.csv" | cut -d, -f3 >"$cmp.names"
	while read -r f; do
		files+=("$1/reflectance/sample/$f" "$2/reflectance/sample/$f")
	done <"$cmp.names"
	# one iinfo for all (each start loads OpenImageIO over 9p: seconds
	# under TCG); a line per direction: name, RGB of A, RGB of the sim's
	iinfo --stats "${files[@]}" | awk '/Stats Avg:/{print $3, $4, $5}' | paste -d' ' - - |
		paste -d' ' "$cmp.names" - >"$cmp"
	python3 - "$cmp" "$3" <<-'EOF'
	import sys
	rows = [l.split() for l in open(sys.argv[1])]
	worst = 0
	for r in rows:
	    v, s = list(map(float, r[1:4])), list(map(float, r[4:7]))
	    d = max(abs(a - b) / b for a, b in zip(v, s))
	    worst = max(worst, d)
	    print("%s: %s %s, sim %s (RGB means of the reflectance), %.2f %%" %
	          (r[0], sys.argv[2], " ".join("%.4f" % x for x in v),
	           " ".join("%.4f" % x for x in s), 100 * d))
	print("worst relative difference of a channel mean: %.2f %%" % (100 * worst))
	sys.exit(0 if len(rows) == 2 and worst < 0.02 else 1)
	EOF
}

# The reflectance of the V4L2 dataset (uvc_unplug's, resumed) and of the
# same plan through the sim camera agree within the noise.
uvc_capture() {
	[ -f "$uvc_dir/du/manifest.json" ] || { echo "no V4L2 dataset (uvc_unplug)"; return 1; }
	uvc_sim_dataset && uvc_compare "$uvc_dir/du" "$uvc_dir/ds" v4l2
}

# Exposure changes with a 2-frame latency: vm_uvc_exposure (uvc_exposure.c).
uvc_exposure() {
	local n; n=$(uvc_node) || return 1
	timeout 60 "$bin/vm_uvc_exposure" "$n" "$uvc_dir/truth.csv" 2
}

# A capture (OGM_FN capture ...) of PLAN into DS, its camera detached from
# vhci_hcd's port VHCI_PORT once the first white HDR file exists: it must
# stop safely (exit 1, OGM_ERR_DISCONNECTED, shutter closed, --resume
# named). The capture's output goes to OUT.
unplug_capture() { # ogm_fn ds plan vhci_port out
	local cap i rc
	"$1" 150 capture --yes --no-progress -o "$2" "$3" >"$5" 2>&1 &
	cap=$!
	for i in $(seq 600); do
		ls "$2"/hdr/white/*.exr >/dev/null 2>&1 && break
		kill -0 $cap 2>/dev/null || break
		sleep 0.1
	done
	echo "unplug: detaching after $(ls "$2"/hdr/white 2>/dev/null | wc -l) white file(s)"
	echo "$4" >"$uvc_vhci/detach"
	wait $cap
	rc=$?
	tail -4 "$5"
	[ $rc -eq 1 ] && grep -q OGM_ERR_DISCONNECTED "$5" && grep -q 'shutter closed' "$5" &&
		grep -q -- --resume "$5" || { cat "$5"; echo "no safe stop (exit $rc)"; return 1; }
}

# Unplug mid-capture (vhci detach): a safe stop naming the fault; plugged
# in again, --resume completes the dataset.
uvc_unplug() {
	local n ds=$uvc_dir/du out=$uvc_dir/capu.out
	n=v4l2:$(uvc_node) || return 1
	uvc_plan "$uvc_dir/u.yaml" "$n"
	unplug_capture uvc_ogm "$ds" "$uvc_dir/u.yaml" 0 "$out" || return 1
	uvc_wait_node 10 gone
	uvc_attach_dev || { echo "not attached again"; return 1; }
	[ "v4l2:$(uvc_node)" = "$n" ] || { echo "the camera came back as $(uvc_node)"; return 1; }
	uvc_ogm 150 capture --yes --no-progress --resume "$ds" >"$out.2" 2>&1 ||
		{ cat "$out.2"; echo "resume failed"; return 1; }
	grep 'already done' "$out.2"
	timeout 60 "$bin/ogm" verify "$ds" || { echo "resumed dataset does not verify"; return 1; }
}

# A camera that reports every exposure set but ignores it: ogm-sim again,
# with --uvc-fault ignore-exposure; the backend must notice.
uvc_ignores_exposure() {
	echo 0 >"$uvc_vhci/detach" 2>/dev/null # (detached already if a check failed)
	uvc_wait_node 10 gone
	uvc_sim_kill
	uvc_sim --uvc-fault ignore-exposure || return 1
	uvc_attach_dev || { echo "not attached"; return 1; }
	uvc_ogm 30 shutter open >/dev/null 2>&1 || return 1
	timeout 60 "$bin/vm_uvc_exposure" "$(uvc_node)" "$uvc_dir/truth.csv" 2 ignored
}

uvc_stop() {
	echo 0 >"$uvc_vhci/detach" 2>/dev/null
	uvc_wait_node 10 gone || { echo "the node is still there after detach"; return 1; }
	uvc_sim_kill
	echo "--- ogm-sim log (tail)"; tail -5 "$uvc_dir/sim.log"
	# for a look afterwards: run.sh's results share (build-vm/out/uvc)
	[ -d /tmp/out ] && cp -r "$uvc_dir" /tmp/out/uvc 2>/dev/null
	return 0
}

