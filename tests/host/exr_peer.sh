#!/usr/bin/env bash
# exr_peer.sh OGM - our EXR files as other programs read them
#
# Peer-implementation test: OpenImageIO's iinfo and OpenEXR's exrheader (not
# our reader) open every kind of file a demo writes — HDR, dark frame,
# reflectance, separation outputs — and find the attributes docs/formats.md
# promises: ogm:exposures, ogm:pass, the light
# direction on HDR images; ogm:exposure and expTime, and no light
# direction, on dark frames.
set -euo pipefail
ogm=$1
tmp=$(mktemp -d /tmp/ogm-exrpeer-XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fails=0
check() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fails=$((fails + 1)); fi; }

OGM_NO_FSYNC=1 "$ogm" -q demo --roi 8 -o "$tmp/d" >"$tmp/log" 2>&1 ||
	{ tail -5 "$tmp/log"; exit 1; }
ds=$tmp/d/dataset
hdr=$ds/hdr/sample/t015_p180.exr dark=$(ls "$ds"/dark/e*.exr | head -1)
refl=$ds/reflectance/sample/t015_p180.exr sep=$tmp/d/separated/body_diffuse.exr
iinfo -v "$hdr" >"$tmp/hdr" && iinfo -v "$dark" >"$tmp/dark"
for f in "$hdr" "$dark" "$refl" "$sep" "$tmp/d/separated/light_specular/t015_p180.exr"; do
	check "exrheader reads $(basename "$(dirname "$f")")/$(basename "$f")" \
		"exrheader '$f' >/dev/null 2>&1"
	check "iinfo: $(basename "$f") is 8 x 8 float" \
		"iinfo '$f' | grep -q ' 8 x    8, [0-9] channel, float openexr'"
done
for a in 'ogm:exposures: 0.0025, 0.02, 0.125, 0.8, 5, 15' 'ogm:pass: "sample"' \
	'ogm:lightDirection: 15, 180' 'ogm:lightPolarizerDeg:' 'ogm:analyzerIn:'; do
	check "HDR image: $a" "grep -qE -- '$a' '$tmp/hdr'"
done
# OpenImageIO maps OpenEXR's standard capDate and expTime to its own
# DateTime and ExposureTime: it took them for what they are
check "dark frame: expTime is OpenImageIO's ExposureTime" \
	"grep -qE 'ExposureTime: [0-9.e-]+' '$tmp/dark'"
check "exrheader: the dark frame's expTime (type float)" \
	"exrheader '$dark' | grep -q 'expTime (type float)'"
check "HDR image: no capture date (the manifest has it)" \
	"! exrheader '$hdr' | grep -q 'capDate'"
check "dark frame: ogm:exposure" "grep -qE 'ogm:exposure: [0-9.e-]+' '$tmp/dark'"
check "dark frame: no light direction" "! grep -q 'lightDirection' '$tmp/dark'"
check "dark frame: ogm:pass dark" "grep -q 'ogm:pass: \"dark\"' '$tmp/dark'"
exit $((fails > 0))
