#!/usr/bin/env bash
# Fails when any tracked C/C++ source differs from what clang-format makes of it.
# Fix with: git ls-files '*.[ch]' '*.cpp' '*.hpp' | xargs clang-format -i
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files '*.c' '*.h' '*.cpp' '*.hpp')
[ ${#files[@]} -gt 0 ] || { echo "format: no sources"; exit 1; }
# One clang-format run over all files; it names every offending line.
if ! out=$(clang-format --dry-run --Werror "${files[@]}" 2>&1); then
	echo "$out" | grep -E '^[^ ].*: (error|warning):' | cut -d: -f1 | sort -u |
		sed 's/^/format: not clang-formatted: /'
	echo "$out" | head -40
	exit 1
fi
echo "format: ${#files[@]} files clean"
