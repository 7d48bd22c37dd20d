#!/usr/bin/env bash
# The engine's fixed costs, side by side with Snakemake and a plain shell loop on one shape:
# 1000 trivial command stages in 10 chains of 100 (stage k of a chain reads stage k - 1's
# file and appends a line). Times, each the best of $REPS wall-clock runs:
#   pipe --version; pipe plan (1000 instances, and 10,000 from 100 chains);
#   the no-op rerun (everything cached) against `snakemake -c2` with nothing to do and
#   `snakemake -n`; the cold run (empty cache) against the shell loop running the same
#   commands two chains at a time, and against a cold `snakemake -c2`.
# Installs snakemake from PyPI into a venv under the target folder on first use.
#   bash tests/benches/seams.sh            # REPS=5 by default
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
. "$ROOT/scripts/env.sh"
REPS=${REPS:-5}
VENV="$CARGO_TARGET_DIR/bench-venv"
[ -x "$VENV/bin/snakemake" ] || { python3 -m venv "$VENV" && "$VENV/bin/pip" install -q snakemake; }
cargo build --release --workspace --locked --quiet --manifest-path "$ROOT/Cargo.toml"
PIPE="$CARGO_TARGET_DIR/release/pipe"
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT

. "$ROOT/tests/benches/best.sh"

# pipe: stage s1 … sL, each matrixed over the chain c, each reading its predecessor.
gen_pipe() { # chains length
  echo "version: 1"; echo "stages:"
  for k in $(seq 1 "$2"); do
    echo "  s$k:"; echo "    kind: command"
    echo "    matrix: { vars.c: { range: $1 } }"
    if [ "$k" = 1 ]; then
      echo "    params: { argv: [sh, -c, 'echo {vars.c} > {out}/f'], outputs: [f] }"
    else
      echo "    inputs: { prev: s$((k - 1)) }"
      echo "    params: { argv: [sh, -c, 'cat {inputs.prev}/f > {out}/f; echo $k >> {out}/f'], outputs: [f] }"
    fi
  done
}
mkdir -p "$W/pipe/pipelines" "$W/big/pipelines"
gen_pipe 10 100 > "$W/pipe/pipelines/chains.yaml"
gen_pipe 100 100 > "$W/big/pipelines/chains.yaml"

# The same commands as a plain loop: two lanes, each running five chains in order.
mkdir -p "$W/loop"
cat > "$W/loop/run.sh" <<'SH'
lane() {
  for c in "$@"; do
    d=out/$c; mkdir -p "$d/1"; sh -c "echo $c > $d/1/f"
    for k in $(seq 2 100); do mkdir -p "$d/$k"; sh -c "cat $d/$((k - 1))/f > $d/$k/f; echo $k >> $d/$k/f"; done
  done
}
rm -rf out; lane 0 2 4 6 8 & lane 1 3 5 7 9 & wait
SH

# Snakemake: one rule per position in the chain, the chain a wildcard.
mkdir -p "$W/smk"
{
  echo "rule all:"; echo "    input: expand('s100_{c}', c=range(10))"
  echo "rule s1:"; echo "    output: 's1_{c}'"; echo "    shell: 'echo {wildcards.c} > {output}'"
  for k in $(seq 2 100); do
    echo "rule s$k:"; echo "    input: 's$((k - 1))_{c}'"; echo "    output: 's${k}_{c}'"
    echo "    shell: 'cat {input} > {output}; echo $k >> {output}'"
  done
} > "$W/smk/Snakefile"

cd "$W/pipe"
v=$(best "" "$PIPE" --version)
p_cold=$(best "rm -rf cache" "$PIPE" run pipelines/chains.yaml --jobs 2)
"$PIPE" run pipelines/chains.yaml --jobs 2 >/dev/null 2>&1
p_plan=$(best "" "$PIPE" plan pipelines/chains.yaml)
p_noop=$(best "" "$PIPE" run pipelines/chains.yaml --jobs 2)
cd "$W/big"
p_plan_big=$(best "" "$PIPE" plan pipelines/chains.yaml)
cd "$W/loop"
l_cold=$(best "" bash run.sh)
cd "$W/smk"
s_cold=$(best "rm -rf s[0-9]* .snakemake" "$VENV/bin/snakemake" -c2 -q)
s_dry=$(best "" "$VENV/bin/snakemake" -n -q)
s_noop=$(best "" "$VENV/bin/snakemake" -c2 -q)

printf '%-34s %10s %10s %12s\n' "1000 stages, 10 chains of 100" pipe snakemake "shell loop"
printf '%-34s %10s\n' "--version" "$v"
printf '%-34s %10s %10s\n' "plan / dry run" "$p_plan" "$s_dry"
printf '%-34s %10s\n' "plan, 10,000 instances" "$p_plan_big"
printf '%-34s %10s %10s\n' "no-op rerun (all cached), -j2" "$p_noop" "$s_noop"
printf '%-34s %10s %10s %12s\n' "cold run, 2 at a time" "$p_cold" "$s_cold" "$l_cold"
awk -v p="$p_cold" -v l="$l_cold" 'BEGIN { printf "cold run pipe / shell loop: %.2f×\n", p / l }'
echo "(wall seconds, best of $REPS; $(nproc) cores; $(date -u +%F))"
