# tests/vm/gpio.sh - ogm-sim's bench backend on the kernel's gpio-sim, sourced by guest.sh.
#
# run.sh builds gpio-sim for the booted kernel (tests/vm/gpiosim-build.sh)
# and passes the module's path as OGM_VM_GPIOSIM. gpio_setup loads it and
# creates one chip through configfs whose lines carry the bench wiring's pin
# names; each check then runs `ogm-sim bench` unchanged on that chip with
# tests/vm/gpio_bench.py in the controller's role. Every command runs under
# `timeout`, so nothing can hang the VM. Peer-implementation tests: the
# other side of every line is the kernel's gpio-sim and gpiolib character
# device, and libgpiod's own gpioinfo reads the chip; only the controller's
# role (gpio_bench.py) is ours.
# Expects: $bin (the build's bin dir), $repo, $kroot/load (guest.sh).

gpio_dir=/tmp/gpio
gpio_cfs=/sys/kernel/config/gpio-sim/ogm
gpio_nlines=16
gpio_chip= gpio_sysfs= gpio_bg_pid=
# The bench wiring: pin name, line offset (docs/hil.md "Bench HIL").
gpio_wiring_pins="step0 0
dir0 1
step1 2
dir1 3
step3 4
dir3 5
enable 6
shutter 7
trigger 8
home0 9 active_low
home1 10
estop 11
shutter_sense 12"

gpio_setup() {
	local ko=${OGM_VM_GPIOSIM:-} pin off rest
	rm -rf "$gpio_dir" && mkdir -p "$gpio_dir"
	if [ -z "$ko" ] || [ ! -f "$ko" ]; then
		echo "gpio: no gpio-sim module (run.sh could not build it: '$ko')"; return 1
	fi
	load configfs # gpio-sim's only dependency (guest.sh's modprobe wrapper)
	mountpoint -q /sys/kernel/config || mount -t configfs none /sys/kernel/config
	insmod "$ko" || { echo "gpio: insmod $ko failed"; return 1; }
	mkdir "$gpio_cfs" "$gpio_cfs/bank0" || return 1
	echo "$gpio_nlines" >"$gpio_cfs/bank0/num_lines"
	while read -r pin off rest; do
		mkdir "$gpio_cfs/bank0/line$off" && echo "$pin" >"$gpio_cfs/bank0/line$off/name" || return 1
	done <<<"$gpio_wiring_pins"
	echo 1 >"$gpio_cfs/live" || { echo "gpio: the chip did not go live"; return 1; }
	gpio_chip=/dev/$(cat "$gpio_cfs/bank0/chip_name")
	gpio_sysfs=/sys/devices/platform/$(cat "$gpio_cfs/dev_name")/$(cat "$gpio_cfs/bank0/chip_name")
	{ echo "chip $gpio_chip"; echo "$gpio_wiring_pins"; } >"$gpio_dir/bench.wiring"
	echo "gpio: $gpio_chip ($gpio_sysfs), $gpio_nlines lines, module $ko"
}

gpio_need_chip() {
	[ -n "$gpio_chip" ] || { echo "no gpio-sim chip (gpio_setup failed)"; return 1; }
}

# Starts `ogm-sim bench` on the good wiring in the background, output to
# $1; sets gpio_bg_pid once it says it runs (the timeout is the backstop).
gpio_bench_bg() {
	local i
	timeout 60 "$bin/ogm-sim" bench --wiring "$gpio_dir/bench.wiring" >"$1" 2>&1 &
	gpio_bg_pid=$!
	for i in $(seq 100); do grep -q "running on" "$1" && return 0; sleep 0.1; done
	echo "ogm-sim bench did not start:"; cat "$1"; kill "$gpio_bg_pid" 2>/dev/null; return 1
}

# The chip as libgpiod's own tool sees it, then with the bench holding it.
gpio_chip_check() {
	local pin off rest bad=0
	gpio_need_chip || return 1
	[ -c "$gpio_chip" ] || { echo "no chip device '$gpio_chip'"; return 1; }
	timeout 10 gpioinfo -c "$gpio_chip" >"$gpio_dir/info.out" || { echo "gpioinfo failed"; return 1; }
	cat "$gpio_dir/info.out"
	while read -r pin off rest; do
		grep -Eq "line +$off:[[:space:]]+\"$pin\"" "$gpio_dir/info.out" || { echo "line $off is not named $pin"; bad=1; }
	done <<<"$gpio_wiring_pins"
	[ $bad = 0 ] && gpio_result chip
}

# Runs the driver's checks that OGM_VM_ONLY selects, all in one Python
# process (its start alone takes seconds under TCG); gpio_result reports each.
gpio_run() {
	local c sel=()
	[ -n "$gpio_chip" ] || return 1
	for c in chip steps enable home shutter estop missing_edge; do
		[[ -z ${OGM_VM_ONLY:-} || gpio_$c =~ $OGM_VM_ONLY ]] && sel+=("$c")
	done
	[ ${#sel[@]} -gt 0 ] || return 0
	timeout --kill-after=5 300 python3 "$repo/tests/vm/gpio_bench.py" --sim "$bin/ogm-sim" \
		--sysfs "$gpio_sysfs" --chip "$gpio_chip" --wiring "$gpio_dir/bench.wiring" \
		--out "$gpio_dir/res" "${sel[@]}"
}

gpio_result() { # check
	gpio_need_chip || return 1
	[ -f "$gpio_dir/res/$1.rc" ] || { echo "no result: the driver did not finish (gpio_run above)"; cat "$gpio_dir/res/$1.log" 2>/dev/null; return 1; }
	cat "$gpio_dir/res/$1.log"
	[ "$(cat "$gpio_dir/res/$1.rc")" = 0 ]
}

# A wiring naming a line the chip does not have: refused before any line is
# requested, the message naming the pin, the line and the chip's size; and
# one naming lines another program holds.
gpio_bad_line() {
	local rc
	gpio_need_chip || return 1
	{ echo "chip $gpio_chip"; echo "step0 0"; echo "home3 40"; } >"$gpio_dir/bad.wiring"
	timeout 20 "$bin/ogm-sim" bench --wiring "$gpio_dir/bad.wiring" >"$gpio_dir/bad.out" 2>&1
	rc=$?
	cat "$gpio_dir/bad.out"
	[ $rc = 2 ] || { echo "exit code $rc, expected 2"; return 1; }
	grep -q "home3 is wired to line 40" "$gpio_dir/bad.out" && grep -q "has only $gpio_nlines lines" "$gpio_dir/bad.out" || return 1
	# Nothing was left requested.
	! timeout 10 gpioinfo -c "$gpio_chip" | grep -q 'consumer="ogm-sim bench"' || return 1
	gpio_busy_line
}

# A second bench on lines the first one holds: refused, naming the holder.
gpio_busy_line() {
	local pid rc
	gpio_bench_bg "$gpio_dir/first.out" || return 1
	pid=$gpio_bg_pid
	timeout 20 "$bin/ogm-sim" bench --wiring "$gpio_dir/bench.wiring" >"$gpio_dir/busy.out" 2>&1
	rc=$?
	kill "$pid"; wait "$pid"
	cat "$gpio_dir/busy.out"
	[ $rc = 2 ] || { echo "second bench: exit code $rc, expected 2"; return 1; }
	grep -q "step0 is wired to line 0 of $gpio_chip, which ogm-sim bench holds already" "$gpio_dir/busy.out"
}

# The chip going away under a running bench (on a board: a USB GPIO expander
# unplugged): the bench stops with an error naming the chip, exit 1, instead
# of polling a dead request. Last gpio check: the chip is gone afterwards.
gpio_chip_removed() {
	local pid rc i
	gpio_need_chip || return 1
	gpio_bench_bg "$gpio_dir/gone.out" || return 1
	pid=$gpio_bg_pid
	echo 0 >"$gpio_cfs/live" || { echo "could not take the chip down"; kill "$pid"; return 1; }
	for i in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
	if kill -0 "$pid" 2>/dev/null; then
		echo "the bench still runs 10 s after its chip went away"; kill "$pid"; wait "$pid"; cat "$gpio_dir/gone.out"; return 1
	fi
	wait "$pid"; rc=$?
	cat "$gpio_dir/gone.out"
	[ $rc = 1 ] || { echo "exit code $rc, expected 1"; return 1; }
	grep -q "$gpio_chip: reading the input lines failed (.*): was the chip removed?" "$gpio_dir/gone.out"
}
