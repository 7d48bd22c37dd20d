#!/usr/bin/env bash
# Install libtorch for `tch` from the PyPI `torch` wheel, and point `.libtorch` (git-ignored)
# at it.
#
# The install lives in a per-user cache (`$PIPE_LIBTORCH_CACHE`, default ~/.cache/pipe), one
# folder per version and mode, so fresh clones on the same machine share it; `.libtorch` is a
# link to it. Idempotent: a stamp file records what was installed, and a second call with the
# same version and mode returns at once. Atomic: everything is installed into a temporary
# folder beside the target and renamed into place only when complete, so a killed install
# never leaves a half-written one.
#
# Usage: scripts/libtorch.sh [cpu|cuda]
#   cpu  (default) the "trimmed wheel": torch without its CUDA-only libraries, ~0.7 GB
#   cuda the full wheel with all its CUDA dependencies, ~4.6 GB, for a GPU machine
#
# The version must match `torch-sys` in Cargo.toml (tch 0.24 = PyTorch 2.11.0).
set -euo pipefail

TORCH_VERSION=2.11.0
CUDA_TOOLKIT_VERSION=13.0.2   # what torch 2.11.0's METADATA pins for `cuda-toolkit`
MODE=${1:-cpu}
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
CACHE=${PIPE_LIBTORCH_CACHE:-${HOME:-/tmp}/.cache/pipe}
DEST="$CACHE/libtorch-$TORCH_VERSION-$MODE"
LINK="$ROOT/.libtorch"
STAMP_TEXT="torch==$TORCH_VERSION mode=$MODE"

case "$MODE" in cpu|cuda) ;; *) echo "error: unknown mode \`$MODE\` (expected cpu or cuda)" >&2; exit 2 ;; esac

# Points .libtorch at $DEST; torch-sys reruns only when the LIBTORCH *value* changes, so a
# new target forces it.
link() {
  if [ "$(readlink "$LINK" 2>/dev/null)" != "$DEST" ]; then
    rm -rf "$LINK"
    ln -s "$DEST" "$LINK"
    if [ -f "$ROOT/Cargo.toml" ] && command -v cargo >/dev/null; then
      (cd "$ROOT" && cargo clean -p torch-sys >/dev/null 2>&1 && cargo clean --release -p torch-sys >/dev/null 2>&1) || true
    fi
  fi
}

if [ -f "$DEST/.stamp" ] && [ "$(cat "$DEST/.stamp")" = "$STAMP_TEXT" ]; then
  link
  echo "libtorch: $STAMP_TEXT already in $DEST"
  exit 0
fi
mkdir -p "$CACHE"

PY=${PYTHON:-python3}
if ! "$PY" -m pip --version >/dev/null 2>&1; then
  echo "error: \`$PY -m pip\` is not available; install python3-pip (scripts/setup.sh does)" >&2
  exit 1
fi

TMP=$(mktemp -d "$DEST.tmp.XXXXXX")
trap 'rm -rf "$TMP"' EXIT
PIP=("$PY" -m pip install --quiet --disable-pip-version-check --root-user-action=ignore --no-cache-dir --only-binary=:all: --target "$TMP")

echo "libtorch: installing $STAMP_TEXT (a few hundred MB from PyPI)"
if [ "$MODE" = cpu ]; then
  "${PIP[@]}" --no-deps "torch==$TORCH_VERSION"
  # libtorch_cpu.so needs these two small CUDA runtime libraries at load time.
  # (the versions that cuda-toolkit[cudart,cupti]==$CUDA_TOOLKIT_VERSION resolves to)
  "${PIP[@]}" --no-deps "nvidia-cuda-runtime==13.0.96.*" "nvidia-cuda-cupti==13.0.85.*"
  # CUDA-only libraries: the force-link in build.rs would otherwise need cuBLAS/cuDNN.
  rm -f "$TMP"/torch/lib/libtorch_cuda*.so "$TMP"/torch/lib/libc10_cuda.so \
        "$TMP"/torch/lib/libtorch_nvshmem.so "$TMP"/torch/lib/libcaffe2_nvrtc.so \
        "$TMP"/torch/lib/libtorch_python.so
else
  "${PIP[@]}" "torch==$TORCH_VERSION"
fi

echo "$TORCH_VERSION" > "$TMP/torch/build-version"
missing=$(LD_LIBRARY_PATH="$TMP/torch/lib:$(find "$TMP/nvidia" -name lib -type d 2>/dev/null | paste -sd:)" \
  ldd "$TMP/torch/lib/libtorch_cpu.so" | grep 'not found' || true)
if [ -n "$missing" ]; then
  echo "error: libtorch_cpu.so has unresolved libraries:" >&2
  echo "$missing" >&2
  exit 1
fi
echo "$STAMP_TEXT" > "$TMP/.stamp"

rm -rf "$DEST.old"
if [ -e "$DEST" ]; then mv "$DEST" "$DEST.old"; fi
mv "$TMP" "$DEST"
trap - EXIT
rm -rf "$DEST.old"
rm -f "$LINK.stale" 2>/dev/null || true
# A freshly installed folder: force torch-sys to look again, then link.
if [ -f "$ROOT/Cargo.toml" ] && command -v cargo >/dev/null; then
  (cd "$ROOT" && cargo clean -p torch-sys >/dev/null 2>&1 && cargo clean --release -p torch-sys >/dev/null 2>&1) || true
fi
link
echo "libtorch: installed into $DEST"
