#!/bin/sh
# man.sh OGM OGM_SIM OUTDIR - the man pages, made from the programs' own
# --help by help2man so that the two cannot drift: ogm(1), ogm-sim(1) and
# one ogm-COMMAND(1) per command that `ogm --help` lists.
set -eu
ogm=$1 sim=$2 out=$3
mkdir -p "$out"
inc=$(mktemp)
trap 'rm -f "$inc"' EXIT
cmds=$("$ogm" --help | awk '/^Commands:/ {on = 1; next}
	on && /^  [a-z]/ && $1 != "help" {print $1; next}
	on && !/^  / {on = 0}')
{
	printf '[SEE ALSO]\n'
	for c in $cmds; do printf '.BR ogm-%s (1),\n' "$c"; done
	printf '.BR ogm-sim (1)\n'
} >"$inc"
help2man --no-info --section=1 --include="$inc" \
	--name="operate the OGM reflectance rig and process its measurements" \
	--output="$out/ogm.1" "$ogm"
help2man --no-info --section=1 \
	--name="the OGM rig simulated: the firmware core against a model rig" \
	--output="$out/ogm-sim.1" "$sim"
for c in $cmds; do
	summary=$("$ogm" --help | awk -v c="$c" '$1 == c {$1 = ""; sub(/^ +/, ""); print; exit}')
	printf '[NAME]\nogm-%s \\- %s\n[SEE ALSO]\n.BR ogm (1)\n' "$c" "$summary" >"$inc"
	help2man --no-info --section=1 --include="$inc" \
		--help-option="$c --help" --version-option=--version \
		--output="$out/ogm-$c.1" "$ogm"
done
