# Sourced by the shell benches: `best PREP CMD…` prints the best wall time, in seconds, of
# $REPS runs of CMD (after PREP, untimed, before each when it is not empty).
best() {
  local prep=$1; shift
  local b=
  for _ in $(seq "$REPS"); do
    [ -n "$prep" ] && eval "$prep"
    local s e
    s=$(date +%s%N); "$@" >/dev/null 2>&1; e=$(date +%s%N)
    local t=$(( (e - s) / 1000 ))
    if [ -z "$b" ] || [ "$t" -lt "$b" ]; then b=$t; fi
  done
  awk -v us="$b" 'BEGIN { printf "%.4f", us / 1e6 }'
}
