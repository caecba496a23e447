#!/usr/bin/env bash
# Full-size evaluations of the four tasks at the paper's defaults, and the
# parameter studies; writes JSON summaries and pictures to sim/results/.
# Usage: sim/scripts/evaluate.sh [eval|sweep|all]   (default: all)
# Takes about 10 minutes (eval) and 30-60 minutes (sweep) on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
what="${1:-all}"
seed="${SEED:-100}"           # evaluation seed; demonstrations use --record-seed 1
out=sim/results
mkdir -p "$out"
command -v cargo >/dev/null || { echo "cargo is required (https://rustup.rs)" >&2; exit 1; }
# the pictures' text needs a TrueType font
if [[ -z "${BTR_SIM_FONT:-}" && ! -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ]]; then
  if command -v apt-get >/dev/null; then
    apt-get update -qq && apt-get install -y -qq fonts-dejavu-core
  else
    echo "install the DejaVu fonts or set BTR_SIM_FONT to a .ttf file" >&2; exit 1
  fi
fi
cargo build --release -p btr-sim -j2
sim=target/release/btr-sim
if [[ "$what" == eval || "$what" == all ]]; then
  for spec in look:500 dead-end:500 go-to-room:400 complex:240; do
    task="${spec%%:*}"; trials="${spec##*:}"
    "$sim" eval --task "$task" --trials "$trials" --seed "$seed" --json \
      --traces "$out/traces-$task.png" > "$out/eval-$task.json"
    cat "$out/eval-$task.json"
  done
fi
if [[ "$what" == sweep || "$what" == all ]]; then
  "$sim" sweep --trials "${SWEEP_TRIALS:-24}" --selections "${SWEEP_SELECTIONS:-5}" --seed "$seed" --out "$out"
fi
