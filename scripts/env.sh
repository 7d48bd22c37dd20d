# Sourced by scripts/test and scripts/pipe after scripts/setup.sh: builds go to a per-user
# target folder shared by every clone on this machine, against the stable libtorch folder
# `.libtorch` links to, so a fresh clone reuses what an earlier one built. Either variable,
# when already set, wins.
PIPE_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# (LIBTORCH only once scripts/setup.sh installed it: `setup.sh --planner` builds without it.)
if [ -e "$PIPE_ROOT/.libtorch" ]; then
  export LIBTORCH="${LIBTORCH:-$(readlink -f "$PIPE_ROOT/.libtorch")/torch}"
fi
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-${PIPE_LIBTORCH_CACHE:-${HOME:-/tmp}/.cache/pipe}/target}"
