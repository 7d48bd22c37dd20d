#!/usr/bin/env bash
# The Slurm executor at scale on the single-node Slurm of scripts/slurm/up.sh, for this build
# and (with PIPE_BEFORE=path/to/an/older/pipe) another one side by side:
#   submission of a 1,000-instance matrix of trivial `command` stages (`--detach`, the jobs
#     held so that none runs, then cancelled): wall time and `sbatch` calls (counted by a
#     shim on PATH);
#   the whole run of 100 and of 1,000 such instances (`pipe run --executor slurm`), and of
#     10 chains of 10 per-point stages (`aftercorr`), with their `sbatch` calls;
#   a cached rerun of the 1,000 (wall, `sbatch` calls: none);
#   and the cluster alone: 100 x `sbatch --wrap true` drained.
# Submission figures are the best of $REPS; whole runs are run once (a 1,000-instance run
# takes ~8 min here: Slurm starts about two trivial jobs a second on 2 CPUs).
#   bash tests/benches/slurm.sh
#   PIPE_BEFORE=/tmp/pipe-old bash tests/benches/slurm.sh
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
. "$ROOT/scripts/env.sh"
REPS=${REPS:-3}
eval "$(bash "$ROOT/scripts/slurm/up.sh")"
cargo build --release --workspace --locked --quiet --manifest-path "$ROOT/Cargo.toml"
AFTER="$CARGO_TARGET_DIR/release/pipe"
export PIPE_SLURM_POLL_S=${PIPE_SLURM_POLL_S:-0.5}
W=$(mktemp -d)
trap 'scancel --me --name=pipe:wide >/dev/null 2>&1 || true; rm -rf "$W"' EXIT
mkdir -p "$W/pipelines" "$W/shim"
REAL_SBATCH=$(command -v sbatch)
cat > "$W/shim/sbatch" <<SH
#!/bin/sh
echo x >> "$W/calls"
exec "$REAL_SBATCH" "\$@"
SH
chmod +x "$W/shim/sbatch"
matrix() { # name count
  local values; values=$(seq -s, 0 $(($2 - 1)))
  printf 'version: 1\nstages:\n  %s:\n    kind: command\n    matrix: { vars.i: [%s] }\n    params: { argv: [sh, -c, "echo {vars.i} > {out}/x"], outputs: [x] }\n' "$1" "$values"
}
matrix wide 1000 > "$W/pipelines/wide.yaml"
matrix hundred 100 > "$W/pipelines/hundred.yaml"
{
  echo "version: 1"; echo "stages:"
  for k in $(seq 1 10); do
    echo "  s$k:"; echo "    kind: command"
    echo "    matrix: { vars.c: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9] }"
    if [ "$k" = 1 ]; then
      echo "    params: { argv: [sh, -c, \"echo {vars.c} > {out}/x\"], outputs: [x] }"
    else
      echo "    inputs: { prev: s$((k - 1)) }"
      echo "    params: { argv: [sh, -c, \"cat {inputs.prev}/x > {out}/x; echo $k >> {out}/x\"], outputs: [x] }"
    fi
  done
} > "$W/pipelines/chains.yaml"

now() { date +%s%N; }
secs() { awk -v ns="$1" 'BEGIN { printf "%.2f", ns / 1e9 }'; }
drain() { while [ -n "$(squeue -h --me -t PENDING,RUNNING,COMPLETING 2>/dev/null)" ]; do sleep 0.2; done; }
calls() { [ -f "$W/calls" ] && wc -l < "$W/calls" || echo 0; }

# run LABEL PIPE [--keep-cache] ARGS...: one timed run through the shim; prints wall and calls.
run() {
  local label=$1 pipe=$2; shift 2
  local keep=0; if [ "${1:-}" = --keep-cache ]; then keep=1; shift; fi
  [ "$keep" = 1 ] || { rm -rf "$W/cache"; mkdir -p "$W/cache"; }
  rm -f "$W/calls"
  local s e; s=$(now)
  (cd "$W" && PATH="$W/shim:$PATH" "$pipe" run "$@" >/dev/null 2>&1) || echo "  ($label: exit $?)"
  e=$(now)
  printf '  %-40s %8s s  %5s sbatch\n' "$label" "$(secs $((e - s)))" "$(calls)"
}

# submit PIPE: the best of $REPS submissions of the 1,000 held, then cancelled.
submit() {
  local pipe=$1 b= n=
  for _ in $(seq "$REPS"); do
    rm -rf "$W/cache"; mkdir -p "$W/cache"; rm -f "$W/calls"
    local s e; s=$(now)
    (cd "$W" && PATH="$W/shim:$PATH" "$pipe" run pipelines/wide.yaml --executor slurm --detach --sbatch=--hold >/dev/null 2>&1)
    e=$(now)
    scancel --me --name=pipe:wide >/dev/null 2>&1 || true
    # The older pipe names each job by its instance.
    squeue -h --me -o '%i %j' | awk '$2 ~ /^pipe:wide/ { print $1 }' | xargs -r scancel
    drain
    if [ -z "$b" ] || [ $((e - s)) -lt "$b" ]; then b=$((e - s)); n=$(calls); fi
  done
  printf '  %-40s %8s s  %5s sbatch\n' "submission of 1,000 (--detach)" "$(secs "$b")" "$n"
}

for who in before after; do
  if [ "$who" = before ]; then
    [ -n "${PIPE_BEFORE:-}" ] || continue
    pipe=$PIPE_BEFORE
  else
    pipe=$AFTER
  fi
  echo "== $who: $pipe"
  submit "$pipe"
  run "whole run, 100" "$pipe" pipelines/hundred.yaml --executor slurm
  run "10 chains of 10" "$pipe" pipelines/chains.yaml --executor slurm
  run "whole run, 1,000" "$pipe" pipelines/wide.yaml --executor slurm
  run "cached rerun, 1,000" "$pipe" --keep-cache pipelines/wide.yaml --executor slurm
  run "local, --jobs 2, 1,000" "$pipe" pipelines/wide.yaml --jobs 2
done
echo "== the cluster alone: 100 x sbatch --wrap true, then drained"
b=
for _ in $(seq "$REPS"); do
  s=$(now)
  for i in $(seq 100); do sbatch --parsable -o /dev/null --wrap true >/dev/null; done
  m=$(now); drain; e=$(now)
  if [ -z "$b" ] || [ $((e - s)) -lt "$b" ]; then b=$((e - s)); sb=$((m - s)); fi
done
printf '  %-40s %8s s (submission %s s)\n' "sbatch loop" "$(secs "$b")" "$(secs "$sb")"
