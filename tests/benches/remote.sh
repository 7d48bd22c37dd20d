#!/usr/bin/env bash
# The shared cache's throughput and overhead on loopback servers (nginx of scripts/nginx/up.sh,
# s3s-fs of scripts/s3/up.sh), release build:
#   1. `pipe run pipelines/pendulum.yaml` computing everything (fresh cache), then
#   2. `pipe cache push` of that cache to each remote, against one `curl` process uploading
#      the same files (the physical limit here: no hashing, no checks, one connection);
#   3. `pipe cache pull` into an empty cache, against one `curl` downloading them;
#   4. `pipe run pipelines/pendulum.yaml` on a fresh project with everything on the remote;
#   5. 1,000 trivial instances: a fresh project's run that pulls all 1,000 (remote hits),
#      against computing them and against the run on local hits.
#   bash tests/benches/remote.sh                 # PIPE_BENCH_PIPELINE=pendulum-quick for a short one
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
. "$ROOT/scripts/env.sh"
PIPELINE=${PIPE_BENCH_PIPELINE:-pendulum}
eval "$(bash "$ROOT/scripts/nginx/up.sh")"
eval "$(bash "$ROOT/scripts/s3/up.sh")"
cargo build --release --workspace --locked --quiet --manifest-path "$ROOT/Cargo.toml"
PIPE="$CARGO_TARGET_DIR/release/pipe"
W=$(mktemp -d /tmp/pipe-bench-remote.XXXX)
trap 'rm -rf "$W"' EXIT
TAG="bench-$$-$(date +%s)"
export PIPE_REMOTE_HTTP_USER=pipe PIPE_REMOTE_HTTP_PASSWORD=secret
export AWS_ACCESS_KEY_ID=$PIPE_S3_ACCESS_KEY AWS_SECRET_ACCESS_KEY=$PIPE_S3_SECRET_KEY
project() { # project DIR: the repo's pipelines and a pipe.toml naming both remotes
  mkdir -p "$1"
  cp -r "$ROOT/pipelines" "$1/"
  cat > "$1/pipe.toml" <<TOML
[remotes.http]
kind = "http"
url = "$PIPE_HTTP_CACHE/$TAG"

[remotes.s3]
kind = "s3"
endpoint = "${PIPE_S3_CACHE%/*}"
bucket = "${PIPE_S3_CACHE##*/}"
prefix = "$TAG"
TOML
}
secs() {
  local t0 t1; t0=$(date +%s.%N)
  "$@" >/dev/null 2>"$W/last.err" || { echo "failed: $*" >&2; cat "$W/last.err" >&2; exit 1; }
  t1=$(date +%s.%N); awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }'
}
mbps() { awk -v n="$1" -v t="$2" 'BEGIN { printf "%.0f", n / 1e6 / t }'; }

project "$W/a"
cd "$W/a"
compute=$(secs env PIPE_REMOTE=none "$PIPE" run "pipelines/$PIPELINE.yaml")
echo "compute: pipe run pipelines/$PIPELINE.yaml, fresh cache: ${compute} s"
blobs=$(find cache/v1/cas -type f | wc -l)
bytes=$(find cache/v1/cas -type f -printf '%s\n' | awk '{s+=$1} END {print s}')
records=$(find cache/v1/ac -type f | wc -l)
echo "cache: $records results, $blobs blobs, $bytes bytes"

# One curl process, one connection, every blob: the physical limit of the server here.
{ for f in cache/v1/cas/*; do echo "upload-file = \"$f\""; echo "url = \"$PIPE_HTTP_CACHE/$TAG-curl/cas/${f##*/}\""; done; } > "$W/up.curl"
{ for f in cache/v1/cas/*; do echo "url = \"$PIPE_HTTP_CACHE/$TAG-curl/cas/${f##*/}\""; echo "output = \"/dev/null\""; done; } > "$W/down.curl"
curl_up=$(secs curl -sf -u pipe:secret -K "$W/up.curl")
curl_down=$(secs curl -sf -K "$W/down.curl")
echo "curl (1 process): upload ${curl_up} s ($(mbps "$bytes" "$curl_up") MB/s), download ${curl_down} s ($(mbps "$bytes" "$curl_down") MB/s)"

for R in http s3; do
  push=$(secs "$PIPE" cache push "pipelines/$PIPELINE.yaml" --remote "$R")
  echo "$R: pipe cache push ${push} s ($(mbps "$bytes" "$push") MB/s)"
  project "$W/b-$R"
  pull=$(cd "$W/b-$R" && secs "$PIPE" cache pull "pipelines/$PIPELINE.yaml" --remote "$R")
  echo "$R: pipe cache pull into an empty cache ${pull} s ($(mbps "$bytes" "$pull") MB/s)"
  project "$W/c-$R"
  remote_run=$(cd "$W/c-$R" && secs env PIPE_REMOTE="$R" "$PIPE" run "pipelines/$PIPELINE.yaml")
  echo "$R: pipe run pipelines/$PIPELINE.yaml on a fresh project, all on the remote: ${remote_run} s (computing: ${compute} s)"
done

# 1,000 trivial instances: remote hits against computing and against local hits.
mkdir -p "$W/k/pipelines"
cat > "$W/k/pipelines/k.yaml" <<'YAML'
version: 1
stages:
  s:
    kind: command
    matrix: { vars.i: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9], vars.j: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9], vars.k: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9] }
    params: { argv: [sh, -c, "echo {vars.i}{vars.j}{vars.k} > {out}/x"], outputs: [x] }
YAML
for R in http s3; do
  rm -rf "$W/k1" "$W/k2"; project "$W/k1"; project "$W/k2"
  cp "$W/k/pipelines/k.yaml" "$W/k1/pipelines/"; cp "$W/k/pipelines/k.yaml" "$W/k2/pipelines/"
  cd "$W/k1"
  k_compute=$(secs env PIPE_REMOTE=none "$PIPE" run pipelines/k.yaml --jobs 2)
  k_local=$(secs env PIPE_REMOTE="$R" "$PIPE" run pipelines/k.yaml --jobs 2)
  "$PIPE" cache push pipelines/k.yaml --remote "$R" >/dev/null 2>&1
  cd "$W/k2"
  k_remote=$(secs env PIPE_REMOTE="$R" "$PIPE" run pipelines/k.yaml --jobs 2)
  echo "$R: 1,000 instances: computing ${k_compute} s; remote hits (fresh project) ${k_remote} s; local hits ${k_local} s"
done
