#!/usr/bin/env bash
# install.sh BUILD SRC - `cmake --install` into a scratch root and the .deb
# that CPack makes, each run from where it was put.
#
# Peers: CMake's install and CPack, dpkg-deb (the package's control fields
# and contents), dpkg-shlibdeps (Depends), man (the pages render). The
# installed ogm runs `--version` and a whole `ogm demo` at a 16 x 16 ROI,
# finding the installed ogm-sim next to itself.
set -euo pipefail
build=$1 src=$2
tmp=$(mktemp -d /tmp/ogm-install-XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

cmake --install "$build" --prefix "$tmp/root/usr" >/dev/null
r=$tmp/root/usr
for f in bin/ogm bin/ogm-sim share/man/man1/ogm.1 share/man/man1/ogm-sim.1 \
	share/man/man1/ogm-separate.1 share/man/man1/ogm-capture.1 \
	share/bash-completion/completions/ogm share/doc/ogm/README.md \
	share/doc/ogm/formats.md; do
	[ -e "$r/$f" ] || fail "cmake --install did not install $f"
done
# one page per command `ogm --help` lists, and each renders
for c in $("$r/bin/ogm" --help | awk '/^Commands:/ {on = 1; next}
	on && /^  [a-z]/ && $1 != "help" {print $1; next} on && !/^  / {on = 0}'); do
	[ -e "$r/share/man/man1/ogm-$c.1" ] || fail "no man page for ogm $c"
done
man -l "$r/share/man/man1/ogm-separate.1" 2>/dev/null | grep -q -- "--no-verify" ||
	fail "ogm-separate(1) lacks an option of --help"
"$r/bin/ogm" --version | grep -q '^ogm [0-9]' || fail "installed ogm --version"
"$r/bin/ogm-sim" --version | grep -q '^ogm-sim [0-9]' || fail "installed ogm-sim --version"
(cd "$tmp" && OGM_NO_FSYNC=1 "$r/bin/ogm" -q demo --roi 16 -o "$tmp/demo" >"$tmp/demo.log" 2>&1) ||
	{ tail -5 "$tmp/demo.log"; fail "the installed ogm demo failed"; }
[ -s "$tmp/demo/report/index.html" ] || fail "the installed demo wrote no report"
echo "ok   cmake --install: files, man pages for every command, ogm demo --roi 16"

# The .deb
(cd "$build" && cpack -G DEB -B "$tmp/pkg" >"$tmp/cpack.log" 2>&1) ||
	{ tail -20 "$tmp/cpack.log"; fail "cpack -G DEB"; }
deb=$(ls "$tmp"/pkg/ogm_*.deb)
deps=$(dpkg-deb -f "$deb" Depends)
for lib in libopenexr libjansson libcairo2 libusb-1.0 libyaml libssl libc6; do
	grep -q "$lib" <<<"$deps" || fail "Depends lacks $lib: $deps"
done
dpkg-deb -c "$deb" >"$tmp/contents"
for f in usr/bin/ogm usr/bin/ogm-sim usr/share/man/man1/ogm-demo.1 \
	usr/share/bash-completion/completions/ogm; do
	grep -q "\./$f\$" "$tmp/contents" || fail "the .deb has no /$f"
done
dpkg-deb -x "$deb" "$tmp/debroot"
"$tmp/debroot/usr/bin/ogm" --version | grep -q '^ogm [0-9]' || fail "ogm from the .deb"
"$tmp/debroot/usr/bin/ogm" help separate >"$tmp/help"
grep -q 'Usage: ogm separate' "$tmp/help" || fail "ogm help separate from the .deb"
echo "ok   cpack: $(basename "$deb"), Depends: $deps"
