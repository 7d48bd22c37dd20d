#!/usr/bin/env bash
# Stops the s3s-fs of scripts/s3/up.sh, by PID.
D=${PIPE_S3_DIR:-/tmp/pipe-s3}
[ -s "$D/pid" ] || exit 0
p=$(cat "$D/pid")
kill "$p" 2>/dev/null
for _ in $(seq 40); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
rm -f "$D/pid"
exit 0
