#!/usr/bin/env bash
# Set up with libtorch and build both release binaries (`pipe` and the libtorch worker
# `pipe-worker`); scripts/pipe runs it, and `pipe` runs it through $PIPE_WORKER_BUILD the
# first time a stage needs the worker.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$ROOT/scripts/setup.sh"
. "$ROOT/scripts/env.sh"
cargo build --release --workspace --locked --quiet --manifest-path "$ROOT/Cargo.toml"
