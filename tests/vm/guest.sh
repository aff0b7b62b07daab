#!/bin/bash
# Runs inside the VM (chroot into the host's read-only root): loads the
# kernel's virtual drivers and runs the VM tests against them.
# Args: REPO BUILD KROOT. Prints one PASS/FAIL line per test and a summary.
set -u
repo=$1 build=$2 kroot=$3
kver=$(ls "$kroot/lib/modules")
export PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/tmp
pass=0 fail=0
load() { modprobe -d "$kroot" -S "$kver" "$@"; }
check() { # name, command...
	local name=$1; shift
	# OGM_VM_ONLY=REGEX (run.sh passes it on): run only the matching checks.
	[[ -z ${OGM_VM_ONLY:-} || $name =~ $OGM_VM_ONLY ]] || return 0
	echo "--- vm test: $name"
	local t0=$SECONDS # the seconds each check costs: the VM stage's budget
	if "$@"; then pass=$((pass + 1)); echo "PASS $name ($((SECONDS - t0)) s)"; else fail=$((fail + 1)); echo "FAIL $name ($((SECONDS - t0)) s)"; fi
}
echo "guest: kernel $(uname -r)"
load vivid n_devs=1 && ls /dev/video*
load dummy_hcd is_high_speed=0 && load libcomposite && load usb_f_fs
mount -t configfs none /sys/kernel/config 2>/dev/null
ls /sys/class/udc
check vivid_present test -e /dev/video0
check udc_present test -e /sys/class/udc/dummy_udc.0
check ogm_list_libcamera bash -c "\"${OGM_VM_BIN:-$build/bin}/ogm\" list 2>&1 | tee /tmp/list.out; grep -q 'libcamera.*no cameras' /tmp/list.out && grep -q vivid /tmp/list.out"
check v4l2_vivid "${OGM_VM_BIN:-$build/bin}/vm_v4l2_vivid" /dev/video0
# `ogm camera` on vivid's controls (VIDIOC_QUERY_EXT_CTRL, G/S_EXT_CTRLS):
# brightness (0..255) set and read back, out of range refused, menus listed.
vivid_controls() {
	local o="${OGM_VM_BIN:-$build/bin}/ogm" d=v4l2:/dev/video0
	"$o" camera $d --json >/tmp/ctl.json || return 1
	python3 -c 'import json,sys; c={x["name"]: x for x in json.load(open("/tmp/ctl.json"))["controls"]}; sys.exit(not ("brightness" in c and c["brightness"]["max"] == "255" and any(x.get("choices") for x in c.values())))' || return 1
	[ "$("$o" camera $d --set brightness=200 --get brightness)" = 200 ] || return 1
	! "$o" camera $d --set brightness=300 2>/tmp/ctl.err && grep -q "not a value of" /tmp/ctl.err
}
check v4l2_controls vivid_controls
check usb_loopback "${OGM_VM_BIN:-$build/bin}/vm_usb_loopback" dummy_udc.0
# The controller over USB: ogm-sim's gadget, ogm's libusb transport.
bin=${OGM_VM_BIN:-$build/bin}
. "$repo/tests/vm/usb_ctrl.sh"
check usb_sim_gadget usb_sim_start
check usb_descriptors usb_descriptors
check usb_ogm_list usb_list
check usb_status_home_move usb_rig
check usb_capture usb_capture
check usb_unplug_capture usb_unplug
check usb_sim_exit usb_sim_stop
# GPIO: ogm-sim's bench backend on gpio-sim (tests/vm/gpio.sh).
. "$repo/tests/vm/gpio.sh"
gpio_setup && gpio_run
check gpio_chip gpio_chip_check
for c in steps enable home shutter estop missing_edge; do check gpio_$c gpio_result $c; done
check gpio_wiring_bad_line gpio_bad_line
check gpio_chip_removed gpio_chip_removed
# The camera as a UVC device over USB/IP (vhci_hcd + uvcvideo).
load vhci_hcd && load uvcvideo && ip link set lo up
. "$repo/tests/vm/uvc.sh"
for c in attach list controls snap_linear exposure unplug capture; do check uvc_$c uvc_$c; done
# libcamera's UVC pipeline on the same camera (tests/vm/libcamera.sh).
. "$repo/tests/vm/libcamera.sh"
for c in list exposure controls capture unplug; do check libcamera_$c libcamera_$c; done
# again through bookworm-backports' libcamera 0.3 (libcamera03-build.sh)
for c in list exposure controls capture; do check libcamera_v03_$c lc_v03 libcamera_$c; done
lc_stop
check uvc_ignores_exposure uvc_ignores_exposure
check uvc_detach uvc_stop
# The camera as a PTP still camera over USB/IP: libgphoto2 over libusb.
. "$repo/tests/vm/ptp.sh"
for c in usb usb_unplug usb_detach; do check gphoto2_$c ptp_$c; done
echo "vm tests: $pass passed, $fail failed"
[ $fail -eq 0 ]
