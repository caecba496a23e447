#!/usr/bin/env bash
# Full-size evaluations of the four tasks at the paper's defaults, the
# parameter studies, and the comparison with the Gaussian-process baselines;
# writes JSON summaries and pictures to sim/results/ (eval also prints the
# outcome table of the README).
# Usage: sim/scripts/evaluate.sh [eval|sweep|compare|all|tuning]   (default: all)
# Takes about 5 minutes (eval), 1-11 minutes (sweep, 24-100 trials per point) and 10 minutes (compare) on 2 cores.
# `tuning` (not part of `all`: hours on 2 cores) runs `btr tune` on every task's training
# demonstrations and the result in closed loop (sim/results/tuning.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
what="${1:-all}"
seed="${SEED:-100}"           # evaluation seed; demonstrations use --record-seed 1
out=sim/results
mkdir -p "$out"
command -v cargo >/dev/null || { echo "cargo is required (https://rustup.rs)" >&2; exit 1; }
command -v python3 >/dev/null || { echo "python3 is required (for the outcome table)" >&2; exit 1; }
# the pictures' text needs a TrueType font
if [[ -z "${BTR_SIM_FONT:-}" && ! -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ]]; then
  if command -v apt-get >/dev/null; then
    sudo=""; [[ $(id -u) -eq 0 ]] || sudo=sudo
    $sudo apt-get update -qq && $sudo apt-get install -y -qq fonts-dejavu-core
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
  done
  # the outcome table of the README, from the JSON summaries
  python3 - "$out" <<'PY'
import json, sys
print("| task | demos | trials | success | collision | other failures |")
print("|---|---|---|---|---|---|")
for task in ["look", "dead-end", "go-to-room", "complex"]:
    with open(f"{sys.argv[1]}/eval-{task}.json") as f:
        r = json.load(f)
    pct = lambda name: f"{round(100 * r['outcomes'][name], 2):g} %"
    others = ", ".join(f"{name.replace('_', ' ')} {pct(name)}"
                       for name in ["not_in_front", "not_looking", "wrong_room", "stopped"]
                       if name in r["outcomes"])
    print(f"| {task} | {r['demos']} | {r['trials']} | **{pct('success')}** | {pct('collision')} | {others} |")
PY
fi
if [[ "$what" == sweep || "$what" == all ]]; then
  "$sim" sweep --trials "${SWEEP_TRIALS:-24}" --selections "${SWEEP_SELECTIONS:-5}" --seed "$seed" --out "$out"
fi
if [[ "$what" == compare || "$what" == all ]]; then
  # trials per protocol: look, look-3, dead-end, go-to-room, complex (the paper:
  # 800, 13600, 16000, 800, 13600; look-3 and complex are scaled down to fit 2 cores)
  trials="${COMPARE_TRIALS:-800,1500,16000,800,960}"
  "$sim" compare --task all --trials "$trials" --seed "$seed" --json \
    --plot "$out/compare.png" --plot "$out/compare.svg" --traces "$out/compare-traces" \
    > "$out/compare.jsonl"
  # DGP on the single-start look task, for five recorded demonstration sets
  for r in 1 2 3 4 5; do
    "$sim" compare --task look --trials 200 --seed "$seed" --record-seed "$r" --json
  done > "$out/compare-look-record-seeds.jsonl"
fi
if [[ "$what" == tuning ]]; then
  # the score on the grids of Figs. 5, 8, 10 and 11 beside their closed-loop success
  "$sim" tuning --part grids --results "$out" --out "$out"
  # one evaluation of the score against one replay of the same demonstrations
  "$sim" tuning --part cost --out "$out"
  # the four arms on seeds not used while the method was developed (record seed 1 and
  # evaluation seeds 1, 7, 8 and 4099 were), $TUNING_TRIALS trials each
  "$sim" tuning --part closed-loop --seeds "${TUNING_SEEDS:-31,32,33}" \
    --trials "${TUNING_TRIALS:-80}" --out "$out"
fi
