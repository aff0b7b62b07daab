#!/usr/bin/env bash
# firmware.stm32f4_image: checks an STM32F4 firmware ELF for what makes it
# boot, with arm-none-eabi-readelf/nm/objcopy:
#   - .isr_vector at 0x08000000, 16 + 86 words (Cortex-M4 + F411 IRQs)
#   - word 0 (initial SP) = _estack = end of RAM, 8-byte aligned
#   - word 1 = reset_handler with the Thumb bit = the ELF entry point, and
#     reset_handler free of FP instructions (they fault before CPACR is set)
#   - every used vector odd (Thumb) and inside .text, the reserved ones 0,
#     TIM5 -> tim5_isr, OTG_FS -> usb_isr, the other IRQs -> unused_handler
#   - .data runs from RAM start and loads from flash at _sidata; .bss in RAM
#   - every allocated section inside the chip's flash or RAM
#   - no heap (malloc, _sbrk) and no stdio (printf) linked in
#   - the .bin next to the ELF is exactly the flash image
# Usage: check-image.sh ELF [RAM_KIB]   (RAM_KIB: 128 for F411, 64 for F401;
# default: from OGM_STM32_CHIP in the build's CMakeCache.txt, else 128)
set -euo pipefail
elf=$1
cache=$(dirname "$elf")/../CMakeCache.txt
chip=$( [ -f "$cache" ] && sed -n 's/^OGM_STM32_CHIP:STRING=//p' "$cache" || true)
ram_kib=${2:-$( [ "$chip" = F401 ] && echo 64 || echo 128)}
bin=${elf%.elf}.bin
name=firmware.stm32f4_image
fails=0
checks=0

check() { # description, condition result (0 = ok)
	checks=$((checks + 1))
	if [ "$2" != 0 ]; then
		echo "$name: FAIL: $1"
		fails=$((fails + 1))
	fi
}
is() { [ "$1" = "$2" ] && echo 0 || echo 1; }
hex() { printf '0x%08x' "$1"; }

[ -f "$elf" ] || { echo "$name: $elf not built"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# A tool failing is a failed check too, never a silent exit.
trap 'echo "$name: FAIL: command at line $LINENO failed ($elf)"' ERR

flash_lo=$((0x08000000))
flash_hi=$((flash_lo + (ram_kib == 64 ? 256 : 512) * 1024))
ram_lo=$((0x20000000))
ram_hi=$((ram_lo + ram_kib * 1024))

# Tool output goes to files first: awk's early exit must not SIGPIPE a
# producer under pipefail.
arm-none-eabi-nm "$elf" >"$tmp/nm"
sym() { # value of a symbol, or empty
	awk -v s="$1" '$3 == s { print "0x" $1; exit }' "$tmp/nm"
}
# name addr size flags of every section
arm-none-eabi-readelf -W -S "$elf" |
	sed -n 's/^ *\[ *[0-9]*\] //p' |
	awk '{ print $1, "0x" $3, "0x" $5, $7 }' >"$tmp/sections"
section() { # field (2 addr, 3 size) of a section
	awk -v s="$1" -v f="$2" '$1 == s { print $f }' "$tmp/sections"
}

# Vector table position and size.
nvec=$((16 + 86))
check ".isr_vector at 0x08000000 (is $(section .isr_vector 2))" \
	"$(is "$(($(section .isr_vector 2) + 0))" "$flash_lo")"
check ".isr_vector is $nvec words (is $(($(section .isr_vector 3))) bytes)" \
	"$(is "$(($(section .isr_vector 3)))" $((nvec * 4)))"

arm-none-eabi-objcopy -O binary -j .isr_vector "$elf" "$tmp/vec.bin"
mapfile -t vec < <(od -An -v -t x4 -w4 "$tmp/vec.bin" | sed 's/ //g; s/^/0x/')
check "vector words read (${#vec[@]})" "$(is "${#vec[@]}" "$nvec")"

estack=$(sym _estack)
check "initial SP $(hex "${vec[0]}") = _estack ${estack:-?} = RAM end $(hex $ram_hi)" \
	"$( [ -n "$estack" ] && [ $((vec[0])) = $((estack)) ] &&
	    [ $((vec[0])) = $ram_hi ] && [ $((vec[0] & 7)) = 0 ] &&
	    echo 0 || echo 1)"

reset=$(sym reset_handler)
entry=$(arm-none-eabi-readelf -h "$elf" | awk '/Entry point/ { print $4 }')
check "reset vector $(hex "${vec[1]}") = reset_handler ${reset:-?} | 1 = entry $entry" \
	"$( [ -n "$reset" ] && [ $((vec[1])) = $((reset | 1)) ] &&
	    [ $((vec[1])) = $((entry)) ] && echo 0 || echo 1)"

# The FPU is off until reset_handler sets CPACR: no FP instruction (or FP
# register save) may come before that, i.e. anywhere in reset_handler.
arm-none-eabi-objdump -d "$elf" >"$tmp/disasm"
fp=$(awk -F'\t' '/<reset_handler>:/ { on = 1; next } on && /^$/ { exit }
	  on && $3 ~ /^v/ { print $3 }' "$tmp/disasm" | sort -u | tr '\n' ' ')
check "reset_handler uses no FP instruction (found: ${fp:-none})" \
	"$(is "$fp" "")"

text_lo=$(($(section .text 2)))
text_hi=$((text_lo + $(section .text 3)))
bad_thumb="" bad_reserved=""
for i in $(seq 1 $((nvec - 1))); do
	v=$((vec[i]))
	case $i in
	7 | 8 | 9 | 10 | 13) [ $v = 0 ] || bad_reserved+=" $i" ;;
	*)
		if [ $((v & 1)) != 1 ] || [ $((v & ~1)) -lt $text_lo ] ||
			[ $((v & ~1)) -ge $text_hi ]; then
			bad_thumb+=" $i"
		fi
		;;
	esac
done
check "vectors odd and inside .text (bad:${bad_thumb:- none})" \
	"$(is "$bad_thumb" "")"
check "reserved vectors zero (bad:${bad_reserved:- none})" \
	"$(is "$bad_reserved" "")"

expect_vec() { # index, symbol
	local s
	s=$(sym "$2")
	check "vector $1 = $2 (${s:-missing}) | 1" \
		"$( [ -n "$s" ] && [ $((vec[$1])) = $((s | 1)) ] && echo 0 || echo 1)"
}
expect_vec $((16 + 50)) tim5_isr
expect_vec $((16 + 67)) usb_isr
unused=$(sym unused_handler)
others=0
for i in $(seq 16 $((nvec - 1))); do
	[ $i = $((16 + 50)) ] || [ $i = $((16 + 67)) ] && continue
	[ -n "$unused" ] && [ $((vec[i])) = $((unused | 1)) ] || others=$((others + 1))
done
check "other IRQ vectors = unused_handler ($others differ)" "$(is $others 0)"

# .data / .bss placement and the .data load address.
sdata=$(sym _sdata) sidata=$(sym _sidata) ebss=$(sym _ebss)
data_lma=$(arm-none-eabi-objdump -h "$elf" |
	awk '$2 == ".data" { print "0x" $5 }')
check ".data at RAM start (_sdata ${sdata:-?})" \
	"$( [ -n "$sdata" ] && [ $((sdata)) = $ram_lo ] && echo 0 || echo 1)"
# (An empty .data has no load image, so ld reports its LMA = VMA.)
data_size=$(($(section .data 3)))
check ".data loads from flash at _sidata (${sidata:-?} = LMA ${data_lma:-?})" \
	"$( [ -n "$sidata" ] && [ -n "$data_lma" ] &&
	    { [ $data_size = 0 ] || [ $((sidata)) = $((data_lma)) ]; } &&
	    [ $((sidata)) -ge $flash_lo ] &&
	    [ $((sidata)) -lt $flash_hi ] && echo 0 || echo 1)"
check "_ebss ${ebss:-?} leaves >= 4 KiB of stack" \
	"$( [ -n "$ebss" ] && [ $((ram_hi - ebss)) -ge 4096 ] && echo 0 || echo 1)"

# Every allocated section within its memory.
outside=""
while read -r s a z f; do
	case $f in *A*) ;; *) continue ;; esac
	a=$((a)) z=$((z))
	if ! { [ $a -ge $flash_lo ] && [ $((a + z)) -le $flash_hi ]; } &&
		! { [ $a -ge $ram_lo ] && [ $((a + z)) -le $ram_hi ]; }; then
		outside+=" $s"
	fi
done <"$tmp/sections"
check "allocated sections inside flash/RAM (outside:${outside:- none})" \
	"$(is "$outside" "")"

# No heap and no stdio in the firmware.
banned=$(awk '$3 ~ /^(malloc|_malloc_r|_sbrk|_sbrk_r|printf|_printf_r|free)$/ { print $3 }' "$tmp/nm" | tr '\n' ' ')
check "no heap or stdio symbols (found: ${banned:-none})" "$(is "$banned" "")"

# The .bin is the flash image: vectors up to the end of .data's load image.
want=$((sidata + data_size - flash_lo))
have=$( [ -f "$bin" ] && stat -c %s "$bin" || echo missing)
check "$bin is the flash image ($have bytes, expected $want)" \
	"$(is "$have" "$want")"

if [ $fails != 0 ]; then
	echo "$name: $fails of $checks checks failed ($elf)"
	exit 1
fi
echo "$name: ok, $checks checks ($elf)"
