#!/usr/bin/env bash
# One-time (idempotent) set-up on a Debian 12 machine: system packages if missing, then
# libtorch into .libtorch/. Every other script calls this first; a second call takes a
# fraction of a second. `--planner` skips libtorch: what building the `pipe` binary alone
# needs (scripts/pipe, until a pipeline needs the libtorch worker).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

need=()
command -v g++ >/dev/null 2>&1 || need+=(g++)
command -v python3 >/dev/null 2>&1 || need+=(python3)
python3 -m pip --version >/dev/null 2>&1 || need+=(python3-pip)
command -v pkg-config >/dev/null 2>&1 || need+=(pkg-config)
command -v readelf >/dev/null 2>&1 || need+=(binutils)
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] || need+=(fonts-dejavu-core)
if [ ${#need[@]} -gt 0 ]; then
  echo "setup: installing ${need[*]}"
  SUDO=; [ "$(id -u)" = 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}"
fi
if ! command -v cargo >/dev/null 2>&1; then
  echo "error: cargo is not on PATH; pipe needs a Rust toolchain (1.89 or newer) from rustup" >&2
  exit 1
fi
[ "${1:-}" = --planner ] || bash "$ROOT/scripts/libtorch.sh" cpu >/dev/null
