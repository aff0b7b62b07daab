#!/usr/bin/env bash
# Fails when any tracked C/C++ source differs from what clang-format makes of it.
# Fix with: git ls-files '*.[ch]' '*.cpp' '*.hpp' | xargs clang-format -i
set -euo pipefail
cd "$(dirname "$0")/.."
files=$(git ls-files '*.c' '*.h' '*.cpp' '*.hpp')
[ -n "$files" ] || { echo "format: no sources"; exit 1; }
bad=0
for f in $files; do
	if ! clang-format --dry-run --Werror "$f" >/dev/null 2>&1; then
		echo "format: $f is not clang-formatted"; bad=1
	fi
done
[ $bad = 0 ] && echo "format: $(echo "$files" | wc -l) files clean"
exit $bad
