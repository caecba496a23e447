#!/usr/bin/env bash
# Full-size evaluations of the four tasks at the paper's defaults, the
# parameter studies, and the comparison with the Gaussian-process baselines:
# JSON summaries and pictures (eval also prints the outcome table of
# sim/RESULTS.md).
#
# Usage: sim/scripts/evaluate.sh [--out DIR | --update-results] [--dry-run] [eval|sweep|compare|lost|all|tuning]
#   --out DIR          where to write (default: ~/btr-sim/results, outside the repository)
#   --update-results   rewrite the committed results in sim/results/ instead; with the
#                      settings below unchanged and the simulator unchanged, every JSON
#                      file comes out as committed (check with git diff sim/results)
#   --dry-run          say where it would write and with which settings, and stop
#   what               eval, sweep, compare, lost, all or tuning (default: all; tuning,
#                      not part of all, runs `btr tune` on every task's training
#                      demonstrations and judges the result in closed loop)
# Settings, from the environment; the defaults are those of the committed results:
#   SEED=4099 (evaluation seed; demonstrations use --record-seed 1),
#   SWEEP_TRIALS=100, SWEEP_SELECTIONS=20, COMPARE_TRIALS=800,1500,16000,800,960.
#   LOST_SEEDS="44 45 46", LOST_TRIALS=50, LOST_THRESHOLDS (TASK=VALUE,… or one VALUE;
#   none: each task calibrated from its training demonstrations) for the lost study.
#   TUNING_SEEDS=34,35,36 (the committed results add 47,48,49), TUNING_TRIALS=40,
#   TUNING_BUDGET (evaluations, demo sets of more than 16 demonstrations; unset: the
#   tuner's default; sim/results/tuning.md), DESIGN_SEEDS=31,32,33 (the score against
#   success at 28 random points of the parameter space). tuning takes about 4 hours on
#   2 shared cores (a complex seed alone about 30 minutes).
# Takes about 8 minutes (eval), 11 (sweep) and 10 (compare) on 2 cores, after the build.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"

usage() { sed -n '7,25s/^# \{0,1\}//p' "$0" >&2; exit 2; }
out="" update=0 dry=0 what=all
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) [[ $# -ge 2 && -n "$2" ]] || { echo "evaluate.sh: --out needs a folder" >&2; usage; }
      out="$2"; shift 2 ;;
    --update-results) update=1; shift ;;
    --dry-run) dry=1; shift ;;
    eval|sweep|compare|lost|all|tuning) what="$1"; shift ;;
    *) echo "evaluate.sh: unknown argument '$1'" >&2; usage ;;
  esac
done
if [[ $update -eq 1 && -n "$out" ]]; then
  echo "evaluate.sh: --out and --update-results name two different places; give one" >&2
  exit 2
fi
if [[ $update -eq 1 ]]; then
  out="$root/sim/results"
  echo "rewriting the committed results in $out ($what)"
else
  if [[ -z "$out" ]]; then
    [[ -n "${HOME:-}" ]] || { echo "evaluate.sh: HOME is not set: give --out DIR" >&2; exit 2; }
    out="$HOME/btr-sim/results"
  fi
  out="$(realpath -m -- "$out")" # a relative --out is the caller's, not the repository's
  echo "writing the results to $out ($what)"
fi
seed="${SEED:-4099}"
sweep_trials="${SWEEP_TRIALS:-100}" sweep_selections="${SWEEP_SELECTIONS:-20}"
compare_trials="${COMPARE_TRIALS:-800,1500,16000,800,960}"
# tuning: the committed results use the tuner's default budget (16 evaluations for the
# large demo sets); TUNING_BUDGET=N caps those sets at N evaluations instead
tuning_seeds="${TUNING_SEEDS:-34,35,36}" tuning_trials="${TUNING_TRIALS:-40}" tuning_budget="${TUNING_BUDGET:-}"
echo "seed $seed; sweep: $sweep_trials trials, $sweep_selections selections; compare: $compare_trials trials"
[[ "$what" != tuning ]] || echo "tuning: seeds $tuning_seeds, $tuning_trials trials, budget for the large demo sets: ${tuning_budget:-default} (evaluations)"
[[ $dry -eq 0 ]] || exit 0

cd "$root"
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
  # the posterior of one failed complex replay (development seed 11, trial 11)
  "$sim" posterior --task complex --seed 11 --trial 11 -o "$out/posterior-complex-seed11-trial11.png"
  # the outcome table of sim/RESULTS.md, from the JSON summaries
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
  "$sim" sweep --trials "$sweep_trials" --selections "$sweep_selections" --seed "$seed" --out "$out"
fi
if [[ "$what" == compare || "$what" == all ]]; then
  # trials per protocol: look, look-3, dead-end, go-to-room, complex (the paper:
  # 800, 13600, 16000, 800, 13600; look-3 and complex are scaled down to fit 2 cores)
  "$sim" compare --task all --trials "$compare_trials" --seed "$seed" --json \
    --plot "$out/compare.png" --plot "$out/compare.svg" --traces "$out/compare-traces" \
    > "$out/compare.jsonl"
  # DGP on the single-start look task, for five recorded demonstration sets
  for r in 1 2 3 4 5; do
    "$sim" compare --task look --trials 200 --seed "$seed" --record-seed "$r" --json
  done > "$out/compare-look-record-seeds.jsonl"
fi
if [[ "$what" == lost || "$what" == all ]]; then
  thresholds=()
  lost_thresholds="${LOST_THRESHOLDS:-}"
  for t in ${lost_thresholds//,/ }; do thresholds+=(--threshold "$t"); done
  for s in ${LOST_SEEDS:-44 45 46}; do
    mkdir -p "$out/lost-seed-$s"
    "$sim" lost --trials "${LOST_TRIALS:-50}" --seed "$s" "${thresholds[@]}" --out "$out/lost-seed-$s" \
      > "$out/lost-seed-$s/table.md"
  done
fi
if [[ "$what" == tuning ]]; then
  # the score on the grids of Figs. 5, 8, 10 and 11 beside their closed-loop success
  # (read from the committed results of those studies)
  "$sim" tuning --part grids --results "$root/sim/results" --out "$out"
  # one evaluation of the score against one replay of the same demonstrations
  "$sim" tuning --part cost --out "$out"
  # the four arms on seeds not used while the method was developed (record seed 1,
  # evaluation seeds 1, 7, 8 and 4099, and seeds 31-33 were), $tuning_trials trials each
  budget=()
  [[ -z "$tuning_budget" ]] || budget=(--budget "$tuning_budget")
  "$sim" tuning --part closed-loop --seeds "$tuning_seeds" --trials "$tuning_trials" \
    "${budget[@]}" --out "$out"
  # the score against closed-loop success across the parameter space (development seeds)
  mkdir -p "$out/tuning-design"
  "$root/sim/scripts/tuning-design.py" --tasks look,go-to-room,complex \
    --seeds "${DESIGN_SEEDS:-31,32,33}" --points 28 --trials 160 --jobs 2 --out "$out/tuning-design" \
    > "$out/tuning-design/table.md"
fi
if [[ $update -eq 1 ]]; then
  echo "rewrote the committed results in $out: git diff --stat sim/results shows what changed"
else
  echo "results in $out"
fi
