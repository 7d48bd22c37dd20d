#!/usr/bin/env bash
# An HTTP cache (nginx with WebDAV PUT/DELETE, Bazel-style GET/HEAD/PUT) on 127.0.0.1:$PORT,
# without systemd, for the tests and for trying `kind = "http"` remotes on one machine.
# Reads are anonymous; writes need basic auth ($PIPE_CACHE_USER:$PIPE_CACHE_PASSWORD,
# default pipe:secret). Installs Debian's nginx and its dav-ext module if missing.
#   eval "$(bash scripts/nginx/up.sh)"   # → export PIPE_HTTP_CACHE=http://127.0.0.1:8088
#   bash scripts/nginx/down.sh          # stops it, by PID
set -euo pipefail
D=${PIPE_NGINX_DIR:-/tmp/pipe-httpcache}; PORT=${PIPE_NGINX_PORT:-8088}
USER_=${PIPE_CACHE_USER:-pipe}; PASS=${PIPE_CACHE_PASSWORD:-secret}
SUDO=; [ "$(id -u)" = 0 ] || SUDO=sudo
if [ -s "$D/nginx.pid" ] && $SUDO kill -0 "$(cat "$D/nginx.pid")" 2>/dev/null; then
  echo "export PIPE_HTTP_CACHE=http://127.0.0.1:$PORT"; exit 0
fi
need=()
{ command -v nginx >/dev/null && [ -e /usr/lib/nginx/modules/ngx_http_dav_ext_module.so ]; } \
  || need+=(nginx libnginx-mod-http-dav-ext)
command -v openssl >/dev/null || need+=(openssl)
command -v curl >/dev/null || need+=(curl)
if [ ${#need[@]} -gt 0 ]; then
  echo "nginx: installing ${need[*]}" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
$SUDO mkdir -p "$D"/{data,tmp,log}
$SUDO chown -R www-data:www-data "$D/data" "$D/tmp"
printf '%s:%s\n' "$USER_" "$(openssl passwd -apr1 "$PASS")" | $SUDO tee "$D/htpasswd" >/dev/null
$SUDO chmod 644 "$D/htpasswd"
$SUDO tee "$D/nginx.conf" >/dev/null <<CONF
load_module /usr/lib/nginx/modules/ngx_http_dav_ext_module.so;
user www-data;
worker_processes 2;
pid $D/nginx.pid;
error_log $D/log/error.log warn;
events { worker_connections 256; }
http {
  access_log $D/log/access.log;
  client_body_temp_path $D/tmp/body;
  proxy_temp_path $D/tmp/proxy; fastcgi_temp_path $D/tmp/fcgi; uwsgi_temp_path $D/tmp/uwsgi; scgi_temp_path $D/tmp/scgi;
  types { } default_type application/octet-stream;
  server {
    listen 127.0.0.1:$PORT;
    root $D/data;
    client_max_body_size 0;
    location / {
      dav_methods PUT DELETE MKCOL;    # a PUT goes to a temp file, then is renamed: never partial
      dav_ext_methods PROPFIND OPTIONS;
      create_full_put_path on;
      dav_access user:rw group:r all:r;
      limit_except GET HEAD PROPFIND OPTIONS { auth_basic "pipe-cache"; auth_basic_user_file $D/htpasswd; }
    }
  }
}
CONF
$SUDO nginx -t -q -c "$D/nginx.conf" -p "$D"
$SUDO nginx -c "$D/nginx.conf" -p "$D"
for _ in $(seq 40); do curl -s -o /dev/null "http://127.0.0.1:$PORT/" && break; sleep 0.1; done
echo "export PIPE_HTTP_CACHE=http://127.0.0.1:$PORT"
