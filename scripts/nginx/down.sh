#!/usr/bin/env bash
# Stops the nginx of scripts/nginx/up.sh, by PID.
D=${PIPE_NGINX_DIR:-/tmp/pipe-httpcache}
SUDO=; [ "$(id -u)" = 0 ] || SUDO=sudo
[ -s "$D/nginx.pid" ] || exit 0
p=$(cat "$D/nginx.pid")
$SUDO kill -QUIT "$p" 2>/dev/null
for _ in $(seq 40); do $SUDO kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
exit 0
