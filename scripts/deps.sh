#!/usr/bin/env bash
# The one list of Debian packages the project needs, and the one place that installs them.
# Sourced by scripts/demo.sh and scripts/test.sh; safe to run again (installs only what is missing).
# Usage: scripts/deps.sh [build|test]   (test adds the tools only the test run needs)
set -euo pipefail

# Needed to build and run the demo.
OGM_PKGS_BUILD=(
  build-essential cmake ninja-build pkg-config
  libusb-1.0-0-dev      # controller link over USB (host)
  libopenexr-dev        # EXR output (host); OpenEXR 3.1 C API
  libjansson-dev        # manifest.json, summary.json
  libssl-dev            # SHA-256 file checksums in manifest.json (libcrypto)
  libyaml-dev           # plan files (keeps line numbers for error messages)
  libcairo2-dev         # analysis figures and PNG output
  libjs-chart.js        # report plots: copied into each report (ogm report)
  libcamera-dev         # libcamera backend (Debian 12: 0.0.3)
  libaravis-dev         # genicam backend, ogm-sim --gige (Aravis 0.8)
  libgphoto2-dev libraw-dev libtiff-dev libjpeg-dev  # gphoto2 (DSLR) backend, RAW decode, ogm-sim's DNGs
  libopencv-core-dev libopencv-imgproc-dev libopencv-photo-dev  # MergeDebevec comparison
  gcc-arm-none-eabi libnewlib-arm-none-eabi binutils-arm-none-eabi  # STM32F4 firmware
  help2man              # man pages from --help (packaging/man.sh)
)
# libgpiod v2 API (bench HIL pin backend) and its tools (gpioinfo in the VM
# tier's gpio checks): only in bookworm-backports. (The suite also serves
# libcamera 0.3 to the VM tier: tests/vm/libcamera03-build.sh fetches it
# with apt-get download and unpacks it there; it is never installed.)
OGM_PKGS_BACKPORTS=(libgpiod-dev gpiod)
# Needed only by the test run.
OGM_PKGS_TEST=(
  clang libclang-rt-14-dev clang-format   # libFuzzer targets, format check
  python3                                  # bench/run (bench.smoke)
  aravis-tools aravis-tools-cli            # arv-fake-gv-camera-0.8, arv-tool-0.8 (host.genicam_*)
  gphoto2                                  # the gphoto2 CLI against ogm-sim's PTP/IP camera
  chromium chromium-driver python3-selenium  # report in a real browser (host.report_browser)
  qemu-system-x86 busybox-static cpio kmod # VM tier (tests/vm)
  systemd                                  # VM tier: libsystemd-shared for the guest's udevd (udev
                                           # itself is only unpacked: tests/vm/udev-fetch.sh)
  gcc-12 make patch xz-utils libelf1       # VM tier: gpio-sim module (tests/vm/gpiosim-build.sh)
  man-db                                   # packaging.install renders the pages
  openimageio-tools openexr                # host.exr_peer: iinfo, exrheader read our files
)

want=("${OGM_PKGS_BUILD[@]}")
[ "${1:-build}" = test ] && want+=("${OGM_PKGS_TEST[@]}")

missing=()
for p in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
# libgpiod-dev must be the v2 one (>= 2.0) from backports.
gpiod_ok=0
if dpkg-query -W -f='${Version}' libgpiod-dev 2>/dev/null | grep -q '^2\.' &&
   dpkg-query -W -f='${Version}' gpiod 2>/dev/null | grep -q '^2\.'; then gpiod_ok=1; fi

if [ ${#missing[@]} -eq 0 ] && [ $gpiod_ok = 1 ]; then exit 0; fi

SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
export DEBIAN_FRONTEND=noninteractive
bp=/etc/apt/sources.list.d/bookworm-backports.list
if [ ! -f $bp ]; then
  echo "deb http://deb.debian.org/debian bookworm-backports main" | $SUDO tee $bp >/dev/null
fi
$SUDO apt-get update -qq
if [ ${#missing[@]} -gt 0 ]; then
  echo "deps: installing ${missing[*]}"
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
if [ $gpiod_ok = 0 ]; then
  echo "deps: installing libgpiod-dev and gpiod (v2) from bookworm-backports"
  $SUDO apt-get install -y -qq --no-install-recommends -t bookworm-backports "${OGM_PKGS_BACKPORTS[@]}" >/dev/null
fi
