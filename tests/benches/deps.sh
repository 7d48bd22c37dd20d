#!/usr/bin/env bash
# What `deps:` cost on a no-op rerun: 1000 trivial command stages (10 matrixed stages of 100
# instances), once without deps and once with each instance declaring its own 1 MB file
# (1000 files, 1 GB in all). The rerun with deps hashes nothing: each file is one `stat`
# against the remembered stamps (cache/v1/dep-stamps). Also the first plan after the files
# were written (every file hashed once). Best of $REPS wall-clock runs each.
#   bash tests/benches/deps.sh            # REPS=5 by default
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
. "$ROOT/scripts/env.sh"
REPS=${REPS:-5}
# PIPE_BIN: a pipe already built (the dev profile is optimized too), else a release build.
if [ -n "${PIPE_BIN:-}" ]; then
  PIPE=$PIPE_BIN
else
  cargo build --release --locked --quiet --manifest-path "$ROOT/Cargo.toml" --bin pipe
  PIPE="$CARGO_TARGET_DIR/release/pipe"
fi
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT

. "$ROOT/tests/benches/best.sh"

gen() { # with_deps
  echo "version: 1"; echo "stages:"
  for k in $(seq 1 10); do
    echo "  s$k:"; echo "    kind: command"
    echo "    matrix: { vars.i: { range: 100 } }"
    [ "$1" = 1 ] && echo "    deps: { blob: \"data/s$k-{vars.i}.bin\" }"
    echo "    params: { vars: {}, argv: [sh, -c, 'echo {vars.i} > {out}/f'], outputs: [f] }"
  done
}
for v in plain deps; do mkdir -p "$W/$v/pipelines" "$W/$v/cache"; done
gen 0 > "$W/plain/pipelines/p.yaml"
gen 1 > "$W/deps/pipelines/p.yaml"
mkdir -p "$W/deps/pipelines/data"
for k in $(seq 1 10); do for i in $(seq 0 99); do
  head -c 1048576 /dev/urandom > "$W/deps/pipelines/data/s$k-$i.bin"
done; done
# Files older than the stamps' settling time, as a project's files are.
touch -d '1 minute ago' "$W/deps/pipelines/data"/*.bin

cd "$W/deps"
s=$(date +%s%N); "$PIPE" plan pipelines/p.yaml >/dev/null 2>&1; e=$(date +%s%N)
first_plan=$(awk -v us=$(( (e - s) / 1000 )) 'BEGIN { printf "%.4f", us / 1e6 }')
for v in plain deps; do
  cd "$W/$v"
  "$PIPE" run pipelines/p.yaml --jobs 2 >/dev/null 2>&1
done
cd "$W/plain"; plain=$(best "" "$PIPE" run pipelines/p.yaml --jobs 2)
cd "$W/deps"; deps=$(best "" "$PIPE" run pipelines/p.yaml --jobs 2)

printf '%-48s %10s\n' "1000 command stages, no-op rerun" "seconds"
printf '%-48s %10s\n' "without deps" "$plain"
printf '%-48s %10s\n' "each with a 1 MB dep (stat only)" "$deps"
printf '%-48s %10s\n' "first plan with deps (1 GB hashed)" "$first_plan"
awk -v a="$deps" -v b="$plain" 'BEGIN { printf "no-op rerun with deps / without: %.2f×\n", a / b }'
echo "(wall seconds, best of $REPS; $(nproc) cores; $(date -u +%F))"
