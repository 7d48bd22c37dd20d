#!/usr/bin/env bash
# The shared cache's throughput and overhead against real servers (nginx of
# scripts/nginx/up.sh, s3s-fs of scripts/s3/up.sh), release build, at each round-trip time of
# PIPE_BENCH_RTT_MS (default "0 50": loopback, and 50 ms through the delaying proxy of
# tests/support/latency_proxy.py in front of each server):
#   1. `pipe run pipelines/pendulum.yaml` computing everything (fresh cache), then
#      `pipe cache push` of that cache to each remote (on loopback);
#   2. per RTT and remote: `pipe cache pull` into an empty cache, against `curl` downloading
#      the same objects with the same parallelism (`--parallel-max` = [cache] transfers, 16)
#      through the same proxy: the physical limit (no hashing, no checks);
#   3. `pipe run pipelines/pendulum.yaml` on a fresh project with everything on the remote;
#   4. 1,000 trivial instances: a fresh project's run that pulls all 1,000 (remote hits),
#      against computing them and against the run on local hits.
#   bash tests/benches/remote.sh          # PIPE_BENCH_PIPELINE=pendulum-quick for a short one
#   PIPE=/path/to/pipe bash tests/benches/remote.sh   # another build (e.g. an older commit's)
#   PIPE_BENCH_KEEP=DIR keeps the computed cache in DIR; PIPE_BENCH_CACHE=DIR starts from it
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
. "$ROOT/scripts/env.sh"
PIPELINE=${PIPE_BENCH_PIPELINE:-pendulum}
RTTS=${PIPE_BENCH_RTT_MS:-0 50}
eval "$(bash "$ROOT/scripts/nginx/up.sh")"
eval "$(bash "$ROOT/scripts/s3/up.sh")"
if [ -z "${PIPE:-}" ]; then
  cargo build --release --workspace --locked --quiet --manifest-path "$ROOT/Cargo.toml"
  PIPE="$CARGO_TARGET_DIR/release/pipe"
fi
W=$(mktemp -d /tmp/pipe-bench-remote.XXXX)
PROXIES=()
trap 'kill "${PROXIES[@]}" 2>/dev/null || true; rm -rf "$W"' EXIT
TAG="bench-$$-$(date +%s)"
export PIPE_REMOTE_HTTP_USER=pipe PIPE_REMOTE_HTTP_PASSWORD=secret
export AWS_ACCESS_KEY_ID=$PIPE_S3_ACCESS_KEY AWS_SECRET_ACCESS_KEY=$PIPE_S3_SECRET_KEY
S3_BUCKET=${PIPE_S3_CACHE##*/}
port_of() { local u=${1#http://}; u=${u%%/*}; echo "${u##*:}"; }
# at RTT: the servers' base URLs, through a fresh proxy pair when RTT > 0.
at() {
  HTTP_BASE=$PIPE_HTTP_CACHE; S3_BASE=${PIPE_S3_CACHE%/*}
  [ "$1" = 0 ] && return
  local p
  for v in HTTP_BASE S3_BASE; do
    python3 "$ROOT/tests/support/latency_proxy.py" "$(port_of "${!v}")" "$1" > "$W/proxy.port" &
    PROXIES+=($!)
    for _ in $(seq 50); do [ -s "$W/proxy.port" ] && break; sleep 0.1; done
    p=$(cat "$W/proxy.port"); rm -f "$W/proxy.port"
    printf -v "$v" 'http://127.0.0.1:%s' "$p"
  done
}
project() { # project DIR: the repo's pipelines and a pipe.toml naming both remotes
  mkdir -p "$1"
  cp -r "$ROOT/pipelines" "$1/"
  cat > "$1/pipe.toml" <<TOML
[remotes.http]
kind = "http"
url = "$HTTP_BASE/$TAG"

[remotes.s3]
kind = "s3"
endpoint = "$S3_BASE"
bucket = "$S3_BUCKET"
prefix = "$TAG"
TOML
}
secs() {
  local t0 t1; t0=$(date +%s.%N)
  "$@" >/dev/null 2>"$W/last.err" || { echo "failed: $*" >&2; cat "$W/last.err" >&2; exit 1; }
  t1=$(date +%s.%N); awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }'
}
mbps() { awk -v n="$1" -v t="$2" 'BEGIN { printf "%.0f", n / 1e6 / t }'; }
# objects REMOTE: every object pipe pushed there for the pipeline (records and blobs), as
# paths under its prefix, from the server's own folder.
objects() {
  case $1 in
    http) (cd "${PIPE_NGINX_DIR:-/tmp/pipe-httpcache}/data/$TAG" && find ac cas -type f) ;;
    s3) (cd "${PIPE_S3_DIR:-/tmp/pipe-s3}/data/$S3_BUCKET/$TAG" && find ac cas -type f) ;;
  esac
}
object_bytes() {
  case $1 in
    http) (cd "${PIPE_NGINX_DIR:-/tmp/pipe-httpcache}/data/$TAG" && find ac cas -type f -printf '%s\n' | awk '{s+=$1} END {print s}') ;;
    s3) (cd "${PIPE_S3_DIR:-/tmp/pipe-s3}/data/$S3_BUCKET/$TAG" && find ac cas -type f -printf '%s\n' | awk '{s+=$1} END {print s}') ;;
  esac
}
curl_down() { # curl_down REMOTE: every object, 16 at a time, through this RTT's proxy
  local base
  if [ "$1" = http ]; then base="$HTTP_BASE/$TAG"; else base="$S3_BASE/$S3_BUCKET/$TAG"; fi
  objects "$1" | while read -r o; do echo "url = \"$base/$o\""; echo "output = \"/dev/null\""; done > "$W/down.curl"
  if [ "$1" = http ]; then
    secs curl -sf --parallel --parallel-max 16 -K "$W/down.curl"
  else
    secs curl -sf --parallel --parallel-max 16 --aws-sigv4 "aws:amz:us-east-1:s3" \
      -H "x-amz-content-sha256: e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855" \
      -u "$AWS_ACCESS_KEY_ID:$AWS_SECRET_ACCESS_KEY" -K "$W/down.curl"
  fi
}

at 0
project "$W/a"
cd "$W/a"
if [ -n "${PIPE_BENCH_CACHE:-}" ]; then
  # A cache the pipeline already ran into (e.g. an earlier run of this bench's): copied, and
  # run once more so its journal is this project's.
  cp -r "$PIPE_BENCH_CACHE" cache
  secs env PIPE_REMOTE=none "$PIPE" run "pipelines/$PIPELINE.yaml" >/dev/null
  echo "compute: skipped (the cache of $PIPE_BENCH_CACHE)"
else
  compute=$(secs env PIPE_REMOTE=none "$PIPE" run "pipelines/$PIPELINE.yaml")
  echo "compute: pipe run pipelines/$PIPELINE.yaml, fresh cache: ${compute} s"
  [ -z "${PIPE_BENCH_KEEP:-}" ] || cp -r cache "$PIPE_BENCH_KEEP"
fi
records=$(find cache/v1/ac -type f | wc -l)
echo "cache: $records results, $(find cache/v1/cas -type f | wc -l) blobs"
for R in http s3; do
  push=$(secs "$PIPE" cache push "pipelines/$PIPELINE.yaml" --remote "$R")
  echo "$R: pipe cache push (loopback) ${push} s; the remote holds $(objects "$R" | wc -l) objects, $(object_bytes "$R") bytes"
done

# 1,000 trivial instances, computed once and pushed to both remotes.
K="version: 1
stages:
  s:
    kind: command
    matrix: { vars.i: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9], vars.j: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9], vars.k: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9] }
    params: { argv: [sh, -c, \"echo {vars.i}{vars.j}{vars.k} > {out}/x\"], outputs: [x] }"
project "$W/k"; echo "$K" > "$W/k/pipelines/k.yaml"
cd "$W/k"
k_compute=$(secs env PIPE_REMOTE=none "$PIPE" run pipelines/k.yaml --jobs 2)
k_local=$(secs env PIPE_REMOTE=none "$PIPE" run pipelines/k.yaml --jobs 2)
for R in http s3; do "$PIPE" cache push pipelines/k.yaml --remote "$R" >/dev/null 2>&1; done
echo "1,000 instances: computing ${k_compute} s; local hits ${k_local} s"

for RTT in $RTTS; do
  at "$RTT"
  for R in http s3; do
    bytes=$(object_bytes "$R")
    rm -rf "$W/b" "$W/c" "$W/k2"
    project "$W/b"
    pull=$(cd "$W/b" && secs "$PIPE" cache pull "pipelines/$PIPELINE.yaml" --remote "$R")
    down=$(curl_down "$R")
    echo "rtt ${RTT} ms, $R: pipe cache pull ${pull} s ($(mbps "$bytes" "$pull") MB/s); curl, 16 in flight: ${down} s ($(mbps "$bytes" "$down") MB/s): $(awk -v a="$down" -v b="$pull" 'BEGIN { printf "%.0f", 100 * a / b }') % of curl"
    project "$W/c"
    run=$(cd "$W/c" && secs env PIPE_REMOTE="$R" "$PIPE" run "pipelines/$PIPELINE.yaml")
    echo "rtt ${RTT} ms, $R: pipe run pipelines/$PIPELINE.yaml, fresh project, all on the remote: ${run} s"
    project "$W/k2"; echo "$K" > "$W/k2/pipelines/k.yaml"
    hits=$(cd "$W/k2" && secs env PIPE_REMOTE="$R" "$PIPE" run pipelines/k.yaml --jobs 2)
    echo "rtt ${RTT} ms, $R: 1,000 remote hits (fresh project) ${hits} s"
  done
done
