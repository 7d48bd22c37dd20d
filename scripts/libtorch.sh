#!/usr/bin/env bash
# Install libtorch for `tch` from the PyPI `torch` wheel into `.libtorch/` (git-ignored).
#
# Idempotent: a stamp file records what was installed, and a second call with the same
# version and mode returns at once. Atomic: everything is installed into a temporary folder
# beside the target and renamed into place only when it is complete, so a killed install
# never leaves a half-written `.libtorch/`.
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
DEST="$ROOT/.libtorch"
STAMP_TEXT="torch==$TORCH_VERSION mode=$MODE"

case "$MODE" in cpu|cuda) ;; *) echo "error: unknown mode \`$MODE\` (expected cpu or cuda)" >&2; exit 2 ;; esac

if [ -f "$DEST/.stamp" ] && [ "$(cat "$DEST/.stamp")" = "$STAMP_TEXT" ]; then
  echo "libtorch: $STAMP_TEXT already in $DEST"
  exit 0
fi

PY=${PYTHON:-python3}
if ! "$PY" -m pip --version >/dev/null 2>&1; then
  echo "error: \`$PY -m pip\` is not available; install python3-pip (scripts/setup.sh does)" >&2
  exit 1
fi

TMP=$(mktemp -d "$ROOT/.libtorch.tmp.XXXXXX")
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
[ -e "$DEST" ] && mv "$DEST" "$DEST.old"
mv "$TMP" "$DEST"
trap - EXIT
rm -rf "$DEST.old"
# torch-sys reruns its build script only when the LIBTORCH value changes: force it.
if [ -f "$ROOT/Cargo.toml" ] && command -v cargo >/dev/null; then
  (cd "$ROOT" && cargo clean -p torch-sys >/dev/null 2>&1 && cargo clean --release -p torch-sys >/dev/null 2>&1) || true
fi
echo "libtorch: installed into $DEST"
