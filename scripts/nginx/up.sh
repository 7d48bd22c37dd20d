#!/usr/bin/env bash
# An HTTP cache (nginx with WebDAV PUT/DELETE, Bazel-style GET/HEAD/PUT) on 127.0.0.1:$PORT,
# and the same over TLS on 127.0.0.1:$TLS_PORT (a certificate for 127.0.0.1 signed by a CA
# made here, $D/tls/ca.pem), without systemd, for the tests and for trying `kind = "http"`
# remotes on one machine.
# Reads are anonymous; writes need basic auth ($PIPE_CACHE_USER:$PIPE_CACHE_PASSWORD,
# default pipe:secret). Installs Debian's nginx and its dav-ext module if missing.
#   eval "$(bash scripts/nginx/up.sh)"   # → export PIPE_HTTP_CACHE=http://127.0.0.1:8088
#                                        #   PIPE_HTTPS_CACHE=https://127.0.0.1:8443 PIPE_HTTPS_CA=…
#   bash scripts/nginx/down.sh          # stops it, by PID
set -euo pipefail
D=${PIPE_NGINX_DIR:-/tmp/pipe-httpcache}; PORT=${PIPE_NGINX_PORT:-8088}; TLS_PORT=${PIPE_NGINX_TLS_PORT:-8443}
USER_=${PIPE_CACHE_USER:-pipe}; PASS=${PIPE_CACHE_PASSWORD:-secret}
SUDO=; [ "$(id -u)" = 0 ] || SUDO=sudo
exports() {
  echo "export PIPE_HTTP_CACHE=http://127.0.0.1:$PORT PIPE_HTTPS_CACHE=https://127.0.0.1:$TLS_PORT PIPE_HTTPS_CA=$D/tls/ca.pem"
}
if [ -s "$D/nginx.pid" ] && $SUDO kill -0 "$(cat "$D/nginx.pid")" 2>/dev/null; then
  exports; exit 0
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
$SUDO mkdir -p "$D"/{data,tmp,log,tls}
if [ ! -s "$D/tls/cert.pem" ]; then   # a CA, and a server certificate for 127.0.0.1 it signs
  T=$(mktemp -d)
  openssl req -x509 -newkey rsa:2048 -nodes -days 3650 -subj /CN=pipe-test-ca \
    -addext basicConstraints=critical,CA:TRUE -addext keyUsage=critical,keyCertSign \
    -keyout "$T/ca.key" -out "$T/ca.pem" 2>/dev/null
  openssl req -new -newkey rsa:2048 -nodes -subj /CN=127.0.0.1 -keyout "$T/key.pem" -out "$T/req.csr" 2>/dev/null
  printf 'basicConstraints=CA:FALSE\nsubjectAltName=IP:127.0.0.1\nextendedKeyUsage=serverAuth\n' > "$T/ext"
  openssl x509 -req -in "$T/req.csr" -CA "$T/ca.pem" -CAkey "$T/ca.key" -CAcreateserial -days 3650 \
    -extfile "$T/ext" -out "$T/cert.pem" 2>/dev/null
  $SUDO cp "$T/ca.pem" "$T/cert.pem" "$T/key.pem" "$D/tls/"
  rm -rf "$T"
fi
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
    listen 127.0.0.1:$TLS_PORT ssl;
    ssl_certificate $D/tls/cert.pem;
    ssl_certificate_key $D/tls/key.pem;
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
exports
