#!/usr/bin/env bash
# Prints the STM32F4 firmware's size (text/data/bss) and fails when flash use
# exceeds 64 KiB or static RAM exceeds 24 KiB (the controller's budget, docs/firmware.md).
set -euo pipefail
elf=${1:-build-stm32f4}/firmware/ogm-fw-stm32f4.elf
[ -f "$elf" ] || { echo "firmware-size: $elf not built"; exit 1; }
arm-none-eabi-size -A -d "$elf" | head -40 || true
read -r text data bss _ < <(arm-none-eabi-size -B -d "$elf" | tail -1)
flash=$((text + data)); ram=$((data + bss))
echo "firmware size: text=$text data=$data bss=$bss -> flash=$flash B (max 65536), static RAM=$ram B (max 24576)"
[ $flash -le 65536 ] || { echo "firmware-size: flash budget exceeded"; exit 1; }
[ $ram -le 24576 ] || { echo "firmware-size: static RAM budget exceeded"; exit 1; }
# Boot-critical layout: vector table, sections, no heap (firmware.stm32f4_image).
bash "$(dirname "$0")/../firmware/stm32f4/check-image.sh" "$elf"
