#!/usr/bin/env bash
# What each CPU pin (`PIPE_ISA`) costs where it counts: in the pipeline setting, two
# instances at once with one libtorch thread each (`--jobs 2` on a 2-core machine), from an
# empty cache per pin. For each pin in $PINS (default: native portable baseline) it runs
#   daa      two DAA detectors side by side (10,000 images, 5 epochs, batch 32: the
#            trainings of pipelines/daa.yaml; $DAA_IMAGES and $DAA_EPOCHS scale them) and
#            one closed-loop block of 100 encounters flown by the first; the figures are
#            the instances' own durations (their records)
#   quick    pipelines/pendulum-quick.yaml, whole-run wall time
#   pendulum pipelines/pendulum.yaml, whole-run wall time
# and prints one table, the ratios to `native` beside each figure. $PARTS picks the parts
# (default: all three); run it on a machine that is otherwise quiet. With $KEEP set, each
# run's reports/ and cache records are kept under $KEEP/<pin>-<part>/.
#   bash tests/benches/pins.sh
#   PINS="native portable" PARTS=daa bash tests/benches/pins.sh
#   DAA_IMAGES=2000 DAA_EPOCHS=1 bash tests/benches/pins.sh    # a smaller training
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
. "$ROOT/scripts/env.sh"
PINS=${PINS:-native portable baseline}
PARTS=${PARTS:-daa quick pendulum}
DAA_IMAGES=${DAA_IMAGES:-10000}
DAA_EPOCHS=${DAA_EPOCHS:-5}
cargo build --release --workspace --locked --quiet --manifest-path "$ROOT/Cargo.toml"
PIPE="$CARGO_TARGET_DIR/release/pipe"
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
RESULTS="$W/results.tsv"
: > "$RESULTS"

daa_pipeline() {
  cat <<YAML
version: 1
stages:
  controller:
    kind: daa.controller
    params: { hmax: 500 }
  risk_tables:
    kind: daa.risk_solve
    inputs: { controller: controller }
  world:
    kind: daa.world
    params: { seed: 1 }
  data:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: fov, size: $DAA_IMAGES }
    matrix: { seed: [1, 2] }
  detector:
    kind: daa.train
    inputs: { world: world, data: data }
    params: { epochs: $DAA_EPOCHS, batch_size: 32, lambda: 0 }
    matrix: { seed: [1, 2] }
  encounters:
    kind: daa.encounters
    params: { count: 100, seed: 13, block: 0 }
  loop:
    kind: daa.simulate
    inputs:
      encounters: encounters
      controller: controller
      tables: risk_tables
      world: world
      model: { pick: detector, where: { seed: 1 } }
YAML
}

# The mean duration of the records of kind $2 in the cache folder $1.
kind_seconds() {
  python3 - "$1" "$2" <<'PY'
import json, pathlib, sys
records = [json.loads(p.read_text()) for p in pathlib.Path(sys.argv[1], "v1", "ac").iterdir()]
d = [r["duration_s"] for r in records if r["key"]["kind"] == sys.argv[2]]
print(f"{sum(d) / len(d):.1f}" if d else "nan")
PY
}

wall() { # the wall seconds of a command
  local s; s=$(date +%s.%N); "$@" >/dev/null; echo "$(date +%s.%N) - $s" | bc
}

for pin in $PINS; do
  for part in $PARTS; do
    P="$W/$pin-$part"
    mkdir -p "$P/pipelines"
    cp -r "$ROOT/pipelines/." "$P/pipelines/"
    cd "$P"
    case "$part" in
      daa)
        daa_pipeline > pipelines/pins-daa.yaml
        PIPE_ISA=$pin "$PIPE" run pipelines/pins-daa.yaml --jobs 2 >/dev/null
        printf '%s\t%s\t%s\n' "$pin" "DAA training (2 at once), s ($DAA_IMAGES × $DAA_EPOCHS)" "$(kind_seconds cache daa.train)" >> "$RESULTS"
        printf '%s\t%s\t%s\n' "$pin" "closed-loop block of 100, s" "$(kind_seconds cache daa.simulate)" >> "$RESULTS"
        ;;
      quick)
        printf '%s\t%s\t%s\n' "$pin" "pendulum-quick.yaml wall, s" \
          "$(PIPE_ISA=$pin wall "$PIPE" run pipelines/pendulum-quick.yaml --jobs 2)" >> "$RESULTS"
        ;;
      pendulum)
        printf '%s\t%s\t%s\n' "$pin" "pendulum.yaml wall, s" \
          "$(PIPE_ISA=$pin wall "$PIPE" run pipelines/pendulum.yaml --jobs 2)" >> "$RESULTS"
        ;;
    esac
    cd "$W"
    if [ -n "${KEEP:-}" ]; then
      mkdir -p "$KEEP/$pin-$part"
      cp -r "$P/reports" "$KEEP/$pin-$part/" 2>/dev/null || true
      cp -r "$P/cache/v1/ac" "$KEEP/$pin-$part/records"
    fi
    rm -rf "$P"
  done
done

python3 - "$RESULTS" <<'PY'
import sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip()]
pins = list(dict.fromkeys(r[0] for r in rows))
figs = list(dict.fromkeys(r[1] for r in rows))
val = {(r[0], r[1]): float(r[2]) for r in rows}
print(f"{'':<32}" + "".join(f"{p:>20}" for p in pins))
for f in figs:
    base = val.get(("native", f))
    cells = []
    for p in pins:
        v = val.get((p, f))
        if v is None:
            cells.append(f"{'-':>20}")
        elif base and p != "native":
            cells.append(f"{v:>12.1f} ({v / base:.2f}×)")
        else:
            cells.append(f"{v:>20.1f}")
    print(f"{f:<32}" + "".join(cells))
PY
