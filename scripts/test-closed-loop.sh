#!/usr/bin/env bash
# Teach and repeat over the middleware, end to end, in lockstep: for ROS 1 and
# for LCM, scripts/sim-closed-loop.sh records a few go-to-room demonstrations
# with the simulated e-puck and replays a few trials through btr_node /
# btr-lcm-replay. Checks that the demonstrations recorded over the middleware
# equal the in-process recording sample by sample, that every trial ends as
# the in-process `btr-sim eval` trial of the same seed, and that no process or
# network namespace of the run is left. Prints "N passed, M failed" last.
#
#   bash scripts/test-closed-loop.sh [ros] [lcm]      (both by default)
# Environment: BTR_BUILD (default <repo>/build).
set -uo pipefail
# shellcheck source=lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
repo=$BTR_ROOT
task=go-to-room trials=4 seed=11 demos=8
work=$BTR_BUILD/closed-loop-test
helper=(/usr/bin/python3 "$repo/sim/scripts/closed_loop.py")
export PATH=/usr/bin:/bin:$PATH CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-2}
mkdir -p "$work"

record() {  # record NAME STATUS [LOG]: one check (lib.sh), with the log's tail on failure
  if [[ $2 == 0 ]]; then
    pass "$1"
  else
    fail "$1"
    [[ -n ${3:-} && -f $3 ]] && sed 's/^/    /' "$3" | tail -n 30
  fi
}

# Processes still running with the run's directory in their command line or environment.
leftovers() {
  local dir=$1 pid
  for pid in $(ls /proc | grep -E '^[0-9]+$'); do
    [[ $pid == "$$" || $pid == "$BASHPID" ]] && continue
    if { tr '\0' ' ' <"/proc/$pid/cmdline" | grep -qF -- "$dir"; } 2>/dev/null ||
      { tr '\0' '\n' <"/proc/$pid/environ" | grep -qF -- "$dir"; } 2>/dev/null; then
      echo "$pid $(tr '\0' ' ' <"/proc/$pid/cmdline" 2>/dev/null)"
    fi
  done
}

middlewares=("$@")
((${#middlewares[@]})) || middlewares=(ros lcm)

echo "== btr-sim (release) and the in-process reference"
if cargo build --release --locked -p btr-sim --manifest-path "$repo/Cargo.toml" >"$work/build.log" 2>&1; then
  sim=${CARGO_TARGET_DIR:-$repo/target}/release/btr-sim
  "$sim" record --task "$task" --demos "$demos" -o "$work/reference-demos.json" 2>"$work/reference.log" &&
    "$sim" eval --task "$task" --demos "$demos" --trials "$trials" --seed "$seed" --json \
      >"$work/reference-eval.json" 2>>"$work/reference.log"
  record "in-process recording and evaluation" $? "$work/reference.log"
else
  record "btr-sim builds" 1 "$work/build.log"
  summary
  exit 1
fi

for m in "${middlewares[@]}"; do
  echo "== $m: $task, $demos demonstrations, $trials trials, seed $seed, lockstep"
  run=$BTR_BUILD/closed-loop/$m-$task
  namespaces_before=$(ip netns list 2>/dev/null | grep -c btr-closed-loop- || true)
  start=$SECONDS
  BTR_BUILD=$BTR_BUILD bash "$repo/scripts/sim-closed-loop.sh" "$m" "$task" "$trials" "$seed" --demos "$demos" \
    >"$work/$m.json" 2>"$work/$m.log"
  status=$?
  echo "   ($((SECONDS - start)) s)"
  record "$m: sim-closed-loop.sh exits 0" $status "$work/$m.log"
  ((status == 0)) || continue
  "${helper[@]}" same-demos "$work/reference-demos.json" "$run/demos.json" >"$work/$m-demos.log" 2>&1
  record "$m: the recorded demonstrations equal the in-process ones, sample by sample" $? "$work/$m-demos.log"
  /usr/bin/python3 -c 'import json, sys; sys.exit(json.load(open(sys.argv[1])) != json.load(open(sys.argv[2])))' \
    "$run/channels.json" "$repo/examples_cpp/ros1/btr_ros/config/sim_epuck_channels.json"
  record "$m: config/sim_epuck_channels.json (sim_demo.launch) is the simulator's channel layout" $?
  "${helper[@]}" same-trials "$work/reference-eval.json" "$work/$m.json" >"$work/$m-trials.log" 2>&1
  record "$m: every trial ends as in-process" $? "$work/$m-trials.log"
  /usr/bin/python3 -c 'import json, sys; d = json.load(open(sys.argv[1])); sys.exit(d["missed_periods"] != 0 or d["replay_stats"]["latency_s"]["n"] != sum(d["trial_steps"]))' \
    "$work/$m.json" >"$work/$m-missed.log" 2>&1
  record "$m: every reading answered, no missed period" $? "$work/$m-missed.log"
  sleep 1
  leftovers "$run" >"$work/$m-leftovers.log"
  [[ ! -s $work/$m-leftovers.log ]]
  record "$m: no process of the run left" $? "$work/$m-leftovers.log"
  namespaces_after=$(ip netns list 2>/dev/null | grep -c btr-closed-loop- || true)
  [[ $namespaces_after -le $namespaces_before ]]
  record "$m: no network namespace left" $?
done

summary
