# bash completion for ogm and ogm-sim
#
# Commands and options are read from the programs' own --help at
# completion time, so they are always those of the installed version.
# Sample names come from `ogm demo --help`, camera URIs from `ogm list`.

_ogm_commands()
{
	"$1" --help 2>/dev/null | awk '/^Commands:/ {on = 1; next}
		on && /^  [a-z]/ && $1 != "help" {print $1; next}
		on && !/^  / {on = 0}'
}

_ogm_options()
{
	"$1" "$2" --help 2>/dev/null | grep -oE -- '--[a-z][a-z0-9-]*' | sort -u
}

_ogm()
{
	local cur prev prog cmd="" i=0
	COMPREPLY=()
	cur=${COMP_WORDS[COMP_CWORD]}
	prev=${COMP_WORDS[COMP_CWORD - 1]}
	prog=${COMP_WORDS[0]}
	for ((i = 1; i < COMP_CWORD; i++)); do
		case ${COMP_WORDS[i]} in
		-*) ;;
		*) cmd=${COMP_WORDS[i]}; break ;;
		esac
	done
	if [[ -z $cmd ]]; then
		if [[ $cur == -* ]]; then
			COMPREPLY=($(compgen -W "$("$prog" --help 2>/dev/null |
				grep -oE -- '--[a-z][a-z0-9-]*' | sort -u)" -- "$cur"))
		else
			COMPREPLY=($(compgen -W "$(_ogm_commands "$prog") help" \
				-- "$cur"))
		fi
		return
	fi
	case $prev in
	--sample)
		COMPREPLY=($(compgen -W "$("$prog" demo --help 2>/dev/null |
			grep -oE '(silk|cotton|plastic)-(red|blue|orange)' |
			sort -u)" -- "$cur"))
		return ;;
	--camera | --uri)
		COMPREPLY=($(compgen -W "$("$prog" list 2>/dev/null |
			grep -oE '(v4l2|libcamera|genicam|gphoto2):[^ ]*' |
			sort -u) sim genicam" -- "$cur"))
		return ;;
	-o | --output | --rig | --plan | --profile | --truth | --dataset | \
		--separated | --analysis | --input | --crossed | --parallel)
		COMPREPLY=($(compgen -f -- "$cur"))
		return ;;
	esac
	if [[ $cmd == help ]]; then
		COMPREPLY=($(compgen -W "$(_ogm_commands "$prog")" -- "$cur"))
	elif [[ $cur == -* ]]; then
		COMPREPLY=($(compgen -W "$(_ogm_options "$prog" "$cmd")" -- "$cur"))
	elif [[ $cmd == camera || $cmd == snap ]] && ((i == COMP_CWORD - 1)); then
		COMPREPLY=($(compgen -W "$("$prog" list 2>/dev/null |
			grep -oE '(v4l2|libcamera|genicam|gphoto2):[^ ]*' |
			sort -u)" -- "$cur"))
	else
		COMPREPLY=($(compgen -f -- "$cur"))
	fi
}

complete -F _ogm ogm ogm-sim
