#!/usr/bin/env bash
# An S3-compatible server that checks SigV4 signatures (s3s-fs 0.14.1, Apache-2.0, built from
# crates.io once into ~/.cache/pipe/s3s-fs-0.14.1, ~2 min on 2 cores) on 127.0.0.1:$PORT,
# with one bucket, for the tests and for trying `kind = "s3"` remotes on one machine.
# Credentials: $PIPE_S3_ACCESS_KEY / $PIPE_S3_SECRET_KEY (default pipeak / pipesk).
#   eval "$(bash scripts/s3/up.sh)"   # → export PIPE_S3_CACHE=http://127.0.0.1:8014/pipe-cache …
#   bash scripts/s3/down.sh          # stops it, by PID
set -euo pipefail
D=${PIPE_S3_DIR:-/tmp/pipe-s3}; PORT=${PIPE_S3_PORT:-8014}
AK=${PIPE_S3_ACCESS_KEY:-pipeak}; SK=${PIPE_S3_SECRET_KEY:-pipesk}; BUCKET=${PIPE_S3_BUCKET:-pipe-cache}
BIN_ROOT=${PIPE_S3S_ROOT:-$HOME/.cache/pipe/s3s-fs-0.14.1}
BIN=$BIN_ROOT/bin/s3s-fs
exports() {
  echo "export PIPE_S3_CACHE=http://127.0.0.1:$PORT/$BUCKET PIPE_S3_ACCESS_KEY=$AK PIPE_S3_SECRET_KEY=$SK"
}
if [ -s "$D/pid" ] && kill -0 "$(cat "$D/pid")" 2>/dev/null; then exports; exit 0; fi
if [ ! -x "$BIN" ]; then
  echo "s3: building s3s-fs 0.14.1 into $BIN_ROOT (once)" >&2
  CARGO_TARGET_DIR="$BIN_ROOT/target" cargo install s3s-fs@0.14.1 --features binary --locked \
    --root "$BIN_ROOT" --quiet >&2
  rm -rf "$BIN_ROOT/target"
fi
command -v curl >/dev/null || { echo "s3: needs curl" >&2; exit 1; }
mkdir -p "$D/data/$BUCKET"          # s3s-fs: a bucket is a folder under its root
"$BIN" --host 127.0.0.1 --port "$PORT" --access-key "$AK" --secret-key "$SK" "$D/data" \
  >"$D/log" 2>&1 </dev/null &
echo $! > "$D/pid"
for _ in $(seq 50); do
  curl -s -o /dev/null "http://127.0.0.1:$PORT/" && { exports; exit 0; }
  kill -0 "$(cat "$D/pid")" 2>/dev/null || break
  sleep 0.1
done
echo "s3: s3s-fs did not come up on 127.0.0.1:$PORT; its log ($D/log):" >&2
tail -n 20 "$D/log" >&2
exit 1
