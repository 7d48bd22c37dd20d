#!/usr/bin/env bash
# The Slurm executor's overhead on the single-node Slurm of scripts/slurm/up.sh: a
# 100-instance matrix of trivial `command` stages (and the same as 10 chains of 10, which
# exercises afterok dependencies), run
#   locally (`pipe run --jobs 2`),
#   on Slurm (`pipe run --executor slurm`), split into submission (`--detach`) and the rest,
#   and as the physical limit here: a shell loop of 100 `sbatch --wrap true` and a wait for
#   the queue to drain (no pipe at all).
# Each figure is the best of $REPS runs, fresh cache each time.
#   bash tests/benches/slurm.sh            # REPS=3 by default
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
. "$ROOT/scripts/env.sh"
REPS=${REPS:-3}
eval "$(bash "$ROOT/scripts/slurm/up.sh")"
cargo build --release --workspace --locked --quiet --manifest-path "$ROOT/Cargo.toml"
PIPE="$CARGO_TARGET_DIR/release/pipe"
export PIPE_SLURM_POLL_S=${PIPE_SLURM_POLL_S:-0.5}
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
mkdir -p "$W/pipelines"
cat > "$W/pipelines/flat.yaml" <<'YAML'
version: 1
stages:
  s:
    kind: command
    matrix: { vars.i: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9] , vars.j: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9] }
    params: { argv: [sh, -c, "echo {vars.i}{vars.j} > {out}/x"], outputs: [x] }
YAML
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

best_of() { # label command...
  local label=$1; shift
  local b=
  for _ in $(seq "$REPS"); do
    rm -rf "$W/cache"; mkdir -p "$W/cache"
    local s e; s=$(now); (cd "$W" && "$@" >/dev/null 2>&1); e=$(now)
    local t=$((e - s)); if [ -z "$b" ] || [ "$t" -lt "$b" ]; then b=$t; fi
  done
  printf '%-44s %8s s\n' "$label" "$(secs "$b")"
}

for p in flat chains; do
  echo "== $p (100 instances)"
  best_of "local, --jobs 2" "$PIPE" run "pipelines/$p.yaml" --jobs 2
  best_of "slurm, whole run" "$PIPE" run "pipelines/$p.yaml" --executor slurm
  # Submission alone, then the wait for the queue to drain.
  sub=; tot=
  for _ in $(seq "$REPS"); do
    rm -rf "$W/cache"; mkdir -p "$W/cache"
    s=$(now); (cd "$W" && "$PIPE" run "pipelines/$p.yaml" --executor slurm --detach >/dev/null 2>&1); m=$(now)
    drain; e=$(now)
    if [ -z "$sub" ] || [ $((m - s)) -lt "$sub" ]; then sub=$((m - s)); fi
    if [ -z "$tot" ] || [ $((e - s)) -lt "$tot" ]; then tot=$((e - s)); fi
  done
  printf '%-44s %8s s (%s ms per instance)\n' "slurm, submission (--detach)" "$(secs "$sub")" "$(awk -v ns="$sub" 'BEGIN { printf "%.1f", ns / 1e6 / 100 }')"
  printf '%-44s %8s s\n' "slurm, submission + queue drained" "$(secs "$tot")"
done
echo "== the cluster alone: 100 x sbatch --wrap true, then drained"
b=
for _ in $(seq "$REPS"); do
  s=$(now)
  for i in $(seq 100); do sbatch --parsable -o /dev/null --wrap true >/dev/null; done
  m=$(now); drain; e=$(now)
  if [ -z "$b" ] || [ $((e - s)) -lt "$b" ]; then b=$((e - s)); sb=$((m - s)); fi
done
printf '%-44s %8s s (submission %s s)\n' "sbatch loop" "$(secs "$b")" "$(secs "$sb")"
