#!/usr/bin/env bash
# Headless Chromium for the report-page tests (tests/it/support/browser.rs): Debian's package,
# installed if missing. Prints the export the tests read.
#   eval "$(bash scripts/chromium/up.sh)"   # → export PIPE_CHROMIUM=/usr/bin/chromium
set -euo pipefail
SUDO=; [ "$(id -u)" = 0 ] || SUDO=sudo
if ! command -v chromium >/dev/null; then
  echo "chromium: installing" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends chromium >/dev/null
fi
echo "export PIPE_CHROMIUM=$(command -v chromium)"
