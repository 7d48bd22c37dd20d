#!/usr/bin/env bash
# numpy for the Python side of risk-driven design (python/pipe_risk.py, the taxi system in
# pipelines/taxi/): a virtual environment with numpy from PyPI, made once per machine in the
# per-user cache and reused by every clone. Prints the exports a shell evals:
#   eval "$(bash scripts/python/up.sh)"   # → python3 with numpy first on PATH
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
NUMPY=2.3.5
VENV="${PIPE_LIBTORCH_CACHE:-${HOME:-/tmp}/.cache/pipe}/python-numpy-$NUMPY"
if ! "$VENV/bin/python3" -c "import numpy" >/dev/null 2>&1; then
  echo "python: making $VENV with numpy $NUMPY" >&2
  rm -rf "$VENV.tmp"
  if ! python3 -c "import venv, ensurepip" >/dev/null 2>&1; then
    # Debian's own python3 keeps venv's pip bootstrap in a separate package.
    SUDO=; [ "$(id -u)" = 0 ] || SUDO=sudo
    $SUDO apt-get update -qq >&2
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq python3-venv >&2
  fi
  python3 -m venv "$VENV.tmp"
  "$VENV.tmp/bin/python3" -m pip install --quiet --disable-pip-version-check "numpy==$NUMPY" >&2
  # A killed install leaves only the .tmp folder; the rename makes it whole or absent.
  rm -rf "$VENV"
  mv "$VENV.tmp" "$VENV"
  # A venv records its own path in its scripts; python3 itself is a link and moves fine.
fi
echo "export PATH=$VENV/bin:\$PATH"
echo "export PYTHONPATH=$ROOT/python\${PYTHONPATH:+:\$PYTHONPATH}"
