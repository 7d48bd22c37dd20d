#!/usr/bin/env bash
# Side-by-side planning and cached-rerun cost of pipe, DVC and Snakemake on the same
# generated pipeline: N trivial stages, each writing one file (default N=1000).
# Installs dvc and snakemake from PyPI into target/compare-venv on first use.
#   bash tests/benches/compare.sh [N]
set -euo pipefail
N=${1:-1000}
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
VENV="$ROOT/target/compare-venv"
[ -x "$VENV/bin/dvc" ] || { python3 -m venv "$VENV" && "$VENV/bin/pip" install -q dvc snakemake; }
cargo build --release --quiet --manifest-path "$ROOT/Cargo.toml"
PIPE="$ROOT/target/release/pipe"
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
t() { local s; s=$(date +%s.%N); "$@" >/dev/null 2>&1; echo "$(date +%s.%N) - $s" | bc; }

# pipe: one command stage swept over N values.
mkdir -p "$W/pipe/pipelines" "$W/pipe/cache"
{
  echo "version: 1"; echo "stages:"; echo "  s:"; echo "    kind: command"
  echo "    matrix: { vars.i: [$(seq -s, 1 "$N")] }"
  echo "    params: { argv: [sh, -c, 'echo {vars.i} > {out}/out.txt'] }"
} > "$W/pipe/pipelines/gen.yaml"
cd "$W/pipe"
p_first=$(t "$PIPE" run pipelines/gen.yaml --jobs 2)
p_plan=$(t "$PIPE" plan pipelines/gen.yaml)
p_cached=$(t "$PIPE" run pipelines/gen.yaml --jobs 2)

# DVC: N stages in dvc.yaml.
mkdir -p "$W/dvc" && cd "$W/dvc"
"$VENV/bin/dvc" init --no-scm -q
{
  echo "stages:"
  for i in $(seq 1 "$N"); do
    echo "  s$i:"; echo "    cmd: echo $i > out$i.txt"; echo "    outs: [out$i.txt]"
  done
} > dvc.yaml
d_first=$(t "$VENV/bin/dvc" repro -q)
d_status=$(t "$VENV/bin/dvc" status -q)
d_cached=$(t "$VENV/bin/dvc" repro -q)

# Snakemake: one rule over N wildcards.
mkdir -p "$W/smk" && cd "$W/smk"
cat > Snakefile <<SMK
rule all:
    input: expand("out{i}.txt", i=range(1, $N + 1))
rule s:
    output: "out{i}.txt"
    shell: "echo {wildcards.i} > {output}"
SMK
s_first=$(t "$VENV/bin/snakemake" -c2 -q)
s_dry=$(t "$VENV/bin/snakemake" -n -q)
s_cached=$(t "$VENV/bin/snakemake" -c2 -q)

printf '%-10s %12s %14s %14s\n' tool "first run s" "plan/dry-run s" "cached rerun s"
printf '%-10s %12.3f %14.3f %14.3f\n' pipe "$p_first" "$p_plan" "$p_cached"
printf '%-10s %12.3f %14.3f %14.3f\n' dvc "$d_first" "$d_status" "$d_cached"
printf '%-10s %12.3f %14.3f %14.3f\n' snakemake "$s_first" "$s_dry" "$s_cached"
echo "(N=$N stages; dvc: 'dvc status' as its plan; snakemake: 'snakemake -n'; wall seconds on $(nproc) cores)"
