#!/usr/bin/env bash
# completion.sh OGM_BASH OGM OGM_SIM - the bash completion, in bash, against
# the real programs (the completion reads their --help), and the sample
# names `ogm demo --help` offers against those ogm-sim knows.
set -uo pipefail
comp=$1 ogm=$2 sim=$3
fails=0
# shellcheck source=/dev/null
source "$comp"
want() { # WORDS... -- EXPECTED...: the completions of the last word
	local words=() w
	while [ "$1" != -- ]; do words+=("$1"); shift; done
	shift
	COMP_WORDS=("${words[@]}")
	COMP_WORDS[0]=$ogm
	COMP_CWORD=$((${#words[@]} - 1))
	COMPREPLY=()
	_ogm
	for w in "$@"; do
		# grep reads it all: -q would stop at the match and, with
		# pipefail, printf's SIGPIPE would count as no match
		if ! printf '%s\n' "${COMPREPLY[@]}" | grep -x -- "$w" >/dev/null; then
			echo "FAIL: ${words[*]}: no '$w' in: ${COMPREPLY[*]}"
			fails=$((fails + 1))
			return
		fi
	done
	echo "ok   ${words[*]} -> $*"
}
want ogm sep -- separate
want ogm "" -- demo capture verify help characterize
want ogm help ver -- verify
want ogm separate --no-v -- --no-verify
want ogm capture --re -- --resume
want ogm demo --sample sil -- silk-red silk-blue silk-orange
want ogm -v ana -- analyze
want ogm --ver -- --version --verbose

# every name `ogm demo --help` lists is one ogm-sim knows, and the reverse
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf 'theta,phi,file\n15,0,a.exr\n' >"$tmp/d.csv"
known=$("$sim" truth --sample no-such-sample "$tmp/d.csv" "$tmp/out" 2>&1 |
	grep -o '(known: [^)]*)' | sed 's/(known: //; s/)//; s/, /\n/g' | sort)
listed=$("$ogm" demo --help | awk '/--sample/ {on = 1} on' |
	sed -n '1,/^  --[a-z]/p' | grep -oE '[a-z]+(-[a-z]+)?' |
	grep -xF -f <(printf '%s\n' "$known") | sort -u)
if [ -n "$known" ] && [ "$known" = "$listed" ]; then
	echo "ok   ogm demo --help lists ogm-sim's samples"
else
	echo "FAIL: ogm-sim knows [$known], ogm demo --help lists [$listed]"
	fails=$((fails + 1))
fi
exit $((fails > 0))
