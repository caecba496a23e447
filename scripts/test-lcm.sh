#!/usr/bin/env bash
# Test of the LCM example over real LCM: installs what it needs, installs the
# library under the build directory, builds examples_cpp/lcm against it and
# runs the programs inside a private network namespace (multicast on its own
# loopback only). Prints "N passed, M failed" last; exits non-zero on failure.
#
#   bash scripts/test-lcm.sh
# Golden cases: tests/golden of the repository.
# Environment: BTR_LCM_BUILD (default: BTR_BUILD/lcm-test, BTR_BUILD as in lib.sh).
set -uo pipefail

# shellcheck source=lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
repo=$BTR_ROOT
golden=$BTR_GOLDEN
build=${BTR_LCM_BUILD:-$BTR_BUILD/lcm-test}
prefix=$build/prefix
work=$build/run
bin=$build/example
btr_cli=$prefix/bin/btr
ns=btr-lcm-test-$$
export LCM_DEFAULT_URL='udpm://239.255.76.67:7667?ttl=0'

pids=()

cleanup() {
  local pid
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null; done
  ip netns del "$ns" 2>/dev/null
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# Setup steps that everything else needs: on failure, stop here.
setup() {
  local what=$1
  shift
  echo "== $what"
  if ! "$@"; then
    fail "setup: $what"
    summary
    exit 1
  fi
}

# Runs a command in the namespace. nsenter execs the command itself (ip netns
# exec would fork), so $! of a background "${in_ns[@]}" is the program's pid.
in_ns=(nsenter --net="/run/netns/$ns" --)
in_ns() { "${in_ns[@]}" "$@"; }

# record NAME STATUS: counts a result (lib.sh) and shows the test's output on failure.
record() {
  local name=$1 status=$2
  if [[ $status == 0 ]]; then
    pass "$name"
  else
    fail "$name"
    sed 's/^/    /' "$work/$name.log" | tail -n 30
  fi
}

# check_ns NAME CMD...: passes when CMD (run in the namespace) exits 0.
check_ns() {
  local name=$1
  shift
  in_ns "$@" >"$work/$name.log" 2>&1
  record "$name" $?
}

# check_error NAME TEXT CMD...: passes when CMD exits non-zero and says TEXT.
check_error() {
  local name=$1 text=$2 status ok=1
  shift 2
  in_ns "$@" >"$work/$name.log" 2>&1
  status=$?
  [[ $status != 0 ]] && grep -qF -- "$text" "$work/$name.log" && ok=0
  echo "(exit status $status; expected non-zero and a message containing: $text)" >>"$work/$name.log"
  record "$name" $ok
}

# finish PID [SIGNAL] [SECONDS]: signals a background process of ours (unless
# SIGNAL is "none"), waits for it to exit (SECONDS, default 5, then SIGKILL:
# status 137) and returns its exit status.
finish() {
  local pid=$1 signal=${2:-TERM} seconds=${3:-5} status kept=() p i
  [[ $signal == none ]] || kill -"$signal" "$pid" 2>/dev/null
  for ((i = 0; i < seconds * 10; i++)); do
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  kill -0 "$pid" 2>/dev/null && kill -KILL "$pid"
  wait "$pid"
  status=$?
  for p in "${pids[@]}"; do [[ $p == "$pid" ]] || kept+=("$p"); done
  pids=("${kept[@]}")
  return "$status"
}

# with_replay NAME REPLAY-ARGS... -- PROBE-ARGS...: runs btr-lcm-probe against
# a fresh btr-lcm-replay, which must then exit 0 on SIGTERM.
with_replay() {
  run_with_replay "$@"
  record "$1" $?
}

# run_with_replay: with_replay without recording; returns the status.
run_with_replay() {
  local name=$1 replay_args=() status stop_status replay_pid
  shift
  while [[ $1 != -- ]]; do
    replay_args+=("$1")
    shift
  done
  shift
  "${in_ns[@]}" "$bin/btr-lcm-replay" "${replay_args[@]}" 2>"$work/$name.replay.log" &
  replay_pid=$!
  pids+=("$replay_pid")
  in_ns "$bin/btr-lcm-probe" "$@" >"$work/$name.log" 2>&1
  status=$?
  finish "$replay_pid"
  stop_status=$?
  if [[ $stop_status != 0 ]]; then
    echo "btr-lcm-replay exited with status $stop_status" >>"$work/$name.log"
    status=1
  fi
  sed 's/^/replay: /' "$work/$name.replay.log" >>"$work/$name.log"
  return $status
}

wait_for_file() {  # FILE TEXT: until FILE exists (and contains TEXT), 10 s at most
  local i
  for i in $(seq 100); do
    if [[ -e $1 ]] && { [[ -z ${2:-} ]] || grep -qF -- "$2" "$1"; }; then return 0; fi
    sleep 0.1
  done
  return 1
}

# ---- setup -----------------------------------------------------------------

setup "dependencies" bash "$repo/scripts/lcm-deps.sh"
[[ -d $golden ]] || { fail "no golden cases in $golden"; summary; exit 1; }
rm -rf "$work" "$bin"
mkdir -p "$work"
setup "install the library and the btr tool to $prefix" \
  env CARGO_BUILD_JOBS=2 bash "$repo/scripts/install.sh" "$prefix"
setup "configure the LCM example" cmake -S "$repo/examples_cpp/lcm" -B "$bin" \
  -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release
setup "build the LCM example" cmake --build "$bin" -j 2
setup "network namespace $ns" ip netns add "$ns"
setup "loopback up in the namespace" in_ns ip link set lo up
setup "multicast route on the namespace's loopback" in_ns ip route add 224.0.0.0/4 dev lo

# ---- checked decoding ------------------------------------------------------------

# Every truncation, extension and forged count of valid messages, and random
# bytes, through the programs' decoder, under AddressSanitizer and UBSan.
check_ns "wire-decoding" "$bin/btr-lcm-wire-test"

# The demo CSV rules shared with the ROS 1 recorder (examples_cpp/common), under
# AddressSanitizer and UBSan.
c++ -std=c++17 -Wall -Wextra -Werror -fsanitize=address,undefined -fno-sanitize-recover=all -I"$repo/testkit/cpp" \
  -o "$bin/btr_demo_csv_test" "$repo/examples_cpp/common/btr_demo_csv_test.cpp" >"$work/demo-csv-rules.log" 2>&1 &&
  "$bin/btr_demo_csv_test" "$work" >>"$work/demo-csv-rules.log" 2>&1
record "demo-csv-rules" $?

# ---- replay of the golden cases --------------------------------------------

# The probe waits for each answer before the next message, as a simulator in
# lockstep would: without a step-rate limit (--min-period 0), and once with the
# default limit (0.9 / --rate, with room for jitter) to show that paced traffic
# is answered. Every message gets exactly one command.
for case_file in "$golden"/*.json; do
  case_name=$(basename "$case_file" .json)
  with_replay "golden-$case_name-keep-going" --demos "$case_file" --keep-going --min-period 0 -- \
    golden "$case_file" --keep-going
  with_replay "golden-$case_name-stop-on-finish" --demos "$case_file" --min-period 0 -- golden "$case_file"
done
with_replay "golden-case-7-default-step-rate" --demos "$golden/case-7.json" -- golden "$golden/case-7.json"

# ---- reset -------------------------------------------------------------------

# A finished replay (zero commands, latched) restarts from step 0 on btr.reset_t,
# on the default channel and on a chosen one.
with_replay "reset-after-finish" --demos "$golden/case-0.json" -- reset "$golden/case-0.json"
with_replay "reset-keep-going" --demos "$golden/case-7.json" --keep-going -- \
  reset "$golden/case-7.json" --keep-going
with_replay "reset-custom-channel" --demos "$golden/case-12.json" --reset ROBOT_RESET -- \
  reset "$golden/case-12.json" --reset ROBOT_RESET

# A storm of resets: the replay keeps answering, and the log says what the storm
# does, at most once a second (300 resets take a few seconds: a line for each
# would be 300).
with_replay "reset-storm" --demos "$golden/case-0.json" -- reset-storm "$golden/case-0.json"
[[ $(grep -c "replay reset" "$work/reset-storm.log") -le 30 ]] &&
  grep -qF "the replay stays at the start of the demonstrations" "$work/reset-storm.log" &&
  grep -qF "300 resets" "$work/reset-storm.log"
status=$?
echo "(log lines about resets: $(grep -c "replay reset" "$work/reset-storm.log"); at most one a second)" \
  >>"$work/reset-storm.log"
cp "$work/reset-storm.log" "$work/reset-storm-throttled-log.log"
record "reset-storm-throttled-log" $status

# ---- forged and damaged messages ----------------------------------------------

# Forged counts (-1, INT32_MIN, 2^31-1, 2^28), too many values, short, long,
# foreign and empty messages on the sensors channel, forged resets: each is
# dropped with a zero command, the program keeps running and the next valid
# message is step 1.
with_replay "forged-sensors" --demos "$golden/case-0.json" --keep-going --min-period 0 -- forged "$golden/case-0.json"
with_replay "forged-sensors-custom-channels" --demos "$golden/case-7.json" --keep-going --min-period 0 \
  --sensors ROBOT_SENSORS --reset ROBOT_RESET -- forged "$golden/case-7.json" --sensors ROBOT_SENSORS --reset ROBOT_RESET
grep -qF "dropped a message on SENSORS" "$work/forged-sensors.log" &&
  [[ $(grep -c "dropped a message on SENSORS" "$work/forged-sensors.log") -le 3 ]]
status=$?
echo "(log lines about dropped messages: $(grep -c "dropped a message" "$work/forged-sensors.log"); at most one a second)" \
  >>"$work/forged-sensors.log"
cp "$work/forged-sensors.log" "$work/forged-sensors-throttled-log.log"
record "forged-sensors-throttled-log" $status

# ---- step rate and blind steps -------------------------------------------------

with_replay "flood-default-min-period" --demos "$golden/case-7.json" --keep-going -- flood "$golden/case-7.json" \
  --min-period 0.09
with_replay "flood-min-period-0.3" --demos "$golden/case-7.json" --keep-going --min-period 0.3 -- \
  flood "$golden/case-7.json" --min-period 0.3
with_replay "flood-no-limit" --demos "$golden/case-7.json" --keep-going --min-period 0 -- \
  flood "$golden/case-7.json" --min-period 0
with_replay "blind-steps" --demos "$golden/case-7.json" --keep-going --min-period 0 --max-blind-steps 4 -- \
  blind "$golden/case-7.json" --max-blind-steps 4
with_replay "blind-steps-default" --demos "$golden/case-7.json" --keep-going --min-period 0 -- \
  blind "$golden/case-7.json" --max-blind-steps 20

# Only a reading that weighs on the update ends a blind run: random interleavings
# of all-missing, weight-0-only (case-5 has two sensors of weight 0), failing
# (+inf, too short, undecodable) and informative readings, every answer checked
# against the rule and a replay in the probe. BTR_TEST_SEED picks other cases.
seed=${BTR_TEST_SEED:-1}
for limit in 1 3 6; do
  with_replay "blind-interleavings-limit-$limit" --demos "$golden/case-5.json" --keep-going --min-period 0 \
    --max-blind-steps "$limit" -- blind-mix "$golden/case-5.json" --max-blind-steps "$limit" --seed $((seed + limit))
done

# A sensor at the nominal rate with jitter (up to 15 % of a period either way) is
# stepped on every message by default, none held. The rule's promise covers sends
# within a quarter period of their schedule; the probe counts the sends a busy
# machine made further off than that, and each of those may hold back itself or the
# next message. So a run fails when it holds more than twice as many messages as
# there were sends off schedule (with every send on schedule, when it holds any); a
# run that holds some, within that, is tried again (three runs at most) for a run
# with none held.
for rate in 10 25; do
  name="jitter-default-min-period-${rate}hz"
  verdict=1 run_status=0
  : >"$work/$name-none-held.log"
  for attempt in 1 2 3; do
    run_with_replay "$name" --demos "$golden/case-7.json" --keep-going --rate "$rate" -- \
      jitter "$golden/case-7.json" --rate "$rate" --seed "$seed" || run_status=1
    cat "$work/$name.log" >>"$work/$name-none-held.log"
    [[ $run_status == 0 ]] || break
    held=$(sed -n 's/.*[^0-9]\([0-9][0-9]*\) sensors messages held by --min-period.*/\1/p' "$work/$name.log")
    off=$(sed -n 's/.*; \([0-9][0-9]*\) sends off schedule.*/\1/p' "$work/$name.log")
    [[ -n $held && -n $off ]] || break
    echo "(run $attempt: $held held, $off sends off schedule)" >>"$work/$name-none-held.log"
    ((held <= 2 * off)) || break
    if ((held == 0)) || ((attempt == 3)); then
      verdict=0
      break
    fi
  done
  record "$name" $run_status
  record "$name-none-held" $verdict
done

# ---- the lost stop ---------------------------------------------------------------

# A demo set of repeated demonstrations of one path, calibrated as a user would
# (btr calibrate: lost_threshold from the demonstrations alone), and readings of
# a fresh run along the path, off it (every sensor far from every
# demonstration), back, off again; btr replay's records on the calibrated file
# and those readings are what the statuses and commands must be. With the stop
# (the default with a threshold) the commands are zero from the step btr replay
# finds lost until a resume once tracking (one while lost is refused) or a
# reset; without it (--stop-when-lost off) the replay's commands throughout.
lost_seed=${BTR_TEST_SEED:-1}
if in_ns "$bin/btr-lcm-probe" lost-set "$work/lost-plain.json" "$work/lost-readings.csv" --seed "$lost_seed" \
  >"$work/lost-set.log" 2>&1 &&
  "$btr_cli" calibrate "$work/lost-plain.json" --out "$work/lost-demos.json" >>"$work/lost-set.log" 2>&1 &&
  "$btr_cli" replay "$work/lost-demos.json" --observations "$work/lost-readings.csv" \
    >"$work/lost-replay.jsonl" 2>>"$work/lost-set.log"; then
  lost_args=("$work/lost-demos.json" "$work/lost-readings.csv" "$work/lost-replay.jsonl")
  with_replay "lost-stop" --demos "$work/lost-demos.json" --min-period 0 --keep-going -- lost "${lost_args[@]}"
  grep -qF "resume on BTR_RESUME refused, still lost" "$work/lost-stop.log" &&
    grep -qF "resumed (BTR_RESUME): the lost detector reads tracking again" "$work/lost-stop.log" &&
    grep -qF "lost: the demonstrations do not explain the readings" "$work/lost-stop.log"
  status=$?
  cp "$work/lost-stop.log" "$work/lost-stop-logged.log"
  record "lost-stop-logged" $status
  with_replay "lost-no-stop" --demos "$work/lost-demos.json" --min-period 0 --keep-going --stop-when-lost off -- \
    lost "${lost_args[@]}" --no-stop
  grep -qF -- "--stop-when-lost is off: still sending its commands" "$work/lost-no-stop.log"
  status=$?
  cp "$work/lost-no-stop.log" "$work/lost-no-stop-logged.log"
  record "lost-no-stop-logged" $status
else
  record "lost-set" 1
fi
check_error "lost-stop-without-calibration" "--stop-when-lost on, but" \
  "$bin/btr-lcm-replay" --demos "$golden/case-7.json" --stop-when-lost on
check_error "lost-stop-bad-value" "--stop-when-lost takes on or off" \
  "$bin/btr-lcm-replay" --demos "$golden/case-7.json" --stop-when-lost yes

# ---- channel patterns ------------------------------------------------------------

# LCM subscriptions are regular expressions: an input pattern that matches one of
# the program's output channels (or the other input) is refused at start-up.
check_error "replay-pattern-matches-command" "--sensors 'ROBOT_.*' matches ROBOT_CMD, the --command channel" \
  "$bin/btr-lcm-replay" --demos "$golden/case-7.json" --sensors 'ROBOT_.*' --command ROBOT_CMD
check_error "replay-pattern-matches-status" "--sensors '[A-Z_]+S' matches BTR_STATUS, the --status channel" \
  "$bin/btr-lcm-replay" --demos "$golden/case-7.json" --sensors '[A-Z_]+S'
check_error "replay-resume-pattern-matches-reset" "--resume 'BTR_RES.*' matches BTR_RESET, the --reset channel" \
  "$bin/btr-lcm-replay" --demos "$golden/case-7.json" --resume 'BTR_RES.*'
check_error "replay-reset-pattern-matches-sensors" "--reset 'SENSORS|BTR_RESET' matches SENSORS, the --sensors channel" \
  "$bin/btr-lcm-replay" --demos "$golden/case-7.json" --reset 'SENSORS|BTR_RESET'
check_error "replay-reset-pattern-matches-command" "--reset '.*' matches" \
  "$bin/btr-lcm-replay" --demos "$golden/case-7.json" --reset '.*'
check_error "replay-pattern-unreadable" "--sensors '(' is not a regular expression" \
  "$bin/btr-lcm-replay" --demos "$golden/case-7.json" --sensors '('
# Patterns that leave the outputs out are accepted, and every sensors message on
# the channels they match gets exactly one command; commands from elsewhere on the
# command channel get none.
k=0
for pattern in 'ROBOT_S.*' 'ROBOT_(SENSORS|SIDE)' 'ROBOT_SENSORS|ROBOT_SIDE' 'ROBOT_S[EI][A-Z]*'; do
  k=$((k + 1))
  with_replay "pattern-$k-one-command-per-message" --demos "$golden/case-7.json" --keep-going --min-period 0 \
    --sensors "$pattern" --command ROBOT_CMD -- storm "$golden/case-7.json" --sensors ROBOT_SENSORS \
    --command ROBOT_CMD ROBOT_SIDE
done

# ---- zero commands ---------------------------------------------------------

with_replay "stale-sensors" --demos "$golden/case-0.json" --timeout 0.3 --keep-going -- \
  stale "$golden/case-0.json" --timeout 0.3
with_replay "library-errors" --demos "$golden/case-0.json" --keep-going -- error "$golden/case-0.json"
channels=(--sensors ROBOT_SENSORS --command ROBOT_CMD --status ROBOT_STATUS)
with_replay "custom-channels" --demos "$golden/case-12.json" "${channels[@]}" -- \
  golden "$golden/case-12.json" "${channels[@]}"

# ---- recording ---------------------------------------------------------------

teleop_case=$golden/case-16.json
record_channels=(--sensors ROBOT_SENSORS --command TELEOP)

# A demo set whose only demonstration is the CSV about to be recorded.
"$bin/btr-lcm-probe" demo-set "$teleop_case" "$work/logged.json" logged.csv
"$bin/btr-lcm-probe" demo-set "$teleop_case" "$work/live.json" live.csv

# lcm-logger records the teleop traffic of demonstration 0.
"${in_ns[@]}" lcm-logger --quiet -f "$work/teleop.lcmlog" 2>"$work/logger.log" &
logger_pid=$!
pids+=("$logger_pid")
wait_for_file "$work/teleop.lcmlog" && sleep 0.5
check_ns "teleop-for-logger" "$bin/btr-lcm-probe" teleop "$teleop_case" --demo 0 --rate 20 "${record_channels[@]}"
sleep 0.3
finish "$logger_pid" INT

check_ns "log-convert" "$bin/btr-lcm-record" --log "$work/teleop.lcmlog" --demos "$work/logged.json" \
  --output "$work/logged.csv" "${record_channels[@]}"
check_ns "log-convert-exact-samples" "$bin/btr-lcm-probe" same-demo "$teleop_case" --demo 0 "$work/logged.csv"
check_ns "log-convert-btr-check" "$btr_cli" check "$work/logged.json"
# A log's channels are patterns, as live ones are: the same events, the same CSV.
"$bin/btr-lcm-probe" demo-set "$teleop_case" "$work/logged-pattern.json" logged-pattern.csv
check_ns "log-convert-patterns" "$bin/btr-lcm-record" --log "$work/teleop.lcmlog" \
  --demos "$work/logged-pattern.json" --output "$work/logged-pattern.csv" --sensors 'ROBOT_SENS.*' --command 'TELE.P'
check_ns "log-convert-patterns-same-csv" cmp "$work/logged.csv" "$work/logged-pattern.csv"
check_error "log-pattern-matches-command" "--sensors '(ROBOT_SENSORS|TELEOP)' matches TELEOP, the --command channel" \
  "$bin/btr-lcm-record" --log "$work/teleop.lcmlog" --demos "$work/logged.json" --output "$work/bad.csv" \
  --sensors '(ROBOT_SENSORS|TELEOP)' --command TELEOP
check_error "log-channel-matches-both" "channel TELEOP matches both --sensors 'T.*' and --command '.*P'" \
  "$bin/btr-lcm-record" --log "$work/teleop.lcmlog" --demos "$work/logged.json" --output "$work/bad.csv" \
  --sensors 'T.*' --command '.*P'

# btr-lcm-replay loads demo sets confined to their folder: a `file` entry that
# leaves it is refused (btr check, unconfined, reads the same file).
mkdir -p "$work/confined"
"$bin/btr-lcm-probe" demo-set "$teleop_case" "$work/confined/demos.json" ../logged.csv
check_ns "confined-demo-set-btr-check" "$btr_cli" check "$work/confined/demos.json"
check_error "replay-file-outside-folder" "outside the demo set's folder" \
  "$bin/btr-lcm-replay" --demos "$work/confined/demos.json"

# Live recording of the same demonstration, published at the sampling rate,
# stopped with SIGINT like an operator's Ctrl-C.
"${in_ns[@]}" "$bin/btr-lcm-record" --demos "$work/live.json" --output "$work/live.csv" --rate 10 \
  "${record_channels[@]}" 2>"$work/live-record.log" &
recorder_pid=$!
pids+=("$recorder_pid")
wait_for_file "$work/live-record.log" "recording"
check_ns "teleop-for-recorder" "$bin/btr-lcm-probe" teleop "$teleop_case" --demo 0 --rate 10 "${record_channels[@]}"
sleep 0.3
finish "$recorder_pid" INT
recorder_status=$?
cp "$work/live-record.log" "$work/live-record-exit.log"
echo "exit status $recorder_status" >>"$work/live-record-exit.log"
record "live-record-exit" "$recorder_status"
check_ns "live-record-samples" "$bin/btr-lcm-probe" same-demo "$teleop_case" --demo 0 --subset "$work/live.csv"
check_ns "live-record-btr-check" "$btr_cli" check "$work/live.json"

# Live recording among forged messages on both channels: they are dropped and
# reported, and the recording holds exactly the teleop samples.
"${in_ns[@]}" "$bin/btr-lcm-record" --demos "$work/live.json" --output "$work/forged.csv" --rate 10 \
  "${record_channels[@]}" 2>"$work/forged-record.log" &
recorder_pid=$!
pids+=("$recorder_pid")
wait_for_file "$work/forged-record.log" "recording"
"${in_ns[@]}" lcm-logger --quiet -f "$work/forged.lcmlog" 2>"$work/forged-logger.log" &
forged_logger_pid=$!
pids+=("$forged_logger_pid")
wait_for_file "$work/forged.lcmlog" && sleep 0.5
check_ns "forged-teleop-for-recorder" "$bin/btr-lcm-probe" forged-record "$teleop_case" --demo 0 --rate 10 \
  "${record_channels[@]}"
sleep 0.3
finish "$forged_logger_pid" INT
finish "$recorder_pid" INT
recorder_status=$?
cp "$work/forged-record.log" "$work/live-record-forged.log"
echo "(exit status $recorder_status)" >>"$work/live-record-forged.log"
[[ $recorder_status == 0 ]] && grep -qF "dropped" "$work/forged-record.log"
record "live-record-forged" $?
check_ns "live-record-forged-samples" "$bin/btr-lcm-probe" same-demo "$teleop_case" --demo 0 --subset "$work/forged.csv"

# Traffic that does not fit the demo set is dropped and reported; the recording
# goes on, and without a single sample that fits it ends with an error.
"${in_ns[@]}" "$bin/btr-lcm-record" --demos "$golden/case-0.json" --output "$work/wrong.csv" \
  "${record_channels[@]}" 2>"$work/wrong-record.log" &
recorder_pid=$!
pids+=("$recorder_pid")
wait_for_file "$work/wrong-record.log" "recording"
in_ns "$bin/btr-lcm-probe" teleop "$teleop_case" --demo 0 --rate 20 "${record_channels[@]}" >/dev/null 2>&1
sleep 0.3
kill -0 "$recorder_pid" 2>/dev/null
still_running=$?
finish "$recorder_pid" INT
recorder_status=$?
cp "$work/wrong-record.log" "$work/live-record-wrong-width.log"
echo "(still running after the traffic: $still_running (0 = yes); exit status $recorder_status)" \
  >>"$work/live-record-wrong-width.log"
[[ $still_running == 0 && $recorder_status == 1 ]] &&
  grep -qF "btr.command_t on TELEOP has 2 values, the demo set has 1" "$work/wrong-record.log"
record "live-record-wrong-width" $?

# ---- bad log files -----------------------------------------------------------

log_size=$(stat -c %s "$work/teleop.lcmlog")
head -c $((log_size - 7)) "$work/teleop.lcmlog" >"$work/truncated.lcmlog"
: >"$work/empty.lcmlog"
{ head -c 500 "$work/teleop.lcmlog"; printf 'not an event'; tail -c +501 "$work/teleop.lcmlog"; } >"$work/damaged.lcmlog"
convert=("$bin/btr-lcm-record" --demos "$work/logged.json" --output "$work/bad.csv" "${record_channels[@]}")
check_error "log-truncated" "truncated or damaged LCM log" "${convert[@]}" --log "$work/truncated.lcmlog"
check_error "log-damaged" "truncated or damaged LCM log" "${convert[@]}" --log "$work/damaged.lcmlog"
check_error "log-foreign" "not an LCM log file" "${convert[@]}" --log "$teleop_case"
check_error "log-empty" "a demonstration needs at least 2" "${convert[@]}" --log "$work/empty.lcmlog"
check_error "log-missing" "no-such.lcmlog" "${convert[@]}" --log "$work/no-such.lcmlog"
check_error "log-wrong-channel" "0 samples from 0 events on NOT_THERE" \
  "$bin/btr-lcm-record" --demos "$work/logged.json" --output "$work/bad.csv" --log "$work/teleop.lcmlog" \
  --sensors NOT_THERE --command TELEOP
check_error "log-wrong-width" "btr.sensors_t on TELEOP has 2 values, the demo set has 4" \
  "$bin/btr-lcm-record" --demos "$work/logged.json" --output "$work/bad.csv" --log "$work/teleop.lcmlog" \
  --sensors TELEOP --command ROBOT_SENSORS
# A log holding forged messages: the conversion stops at the first one, naming
# the event and what is wrong with it, without a huge allocation.
check_error "log-forged" "is not a btr.sensors_t: btr.sensors_t with a negative count (-1)" "${convert[@]}" --log "$work/forged.lcmlog"
check_ns "log-errors-write-no-csv" test ! -e "$work/bad.csv"

# ---- bad arguments -----------------------------------------------------------

replay=("$bin/btr-lcm-replay")
check_error "replay-no-args" "--demos PATH is required" "${replay[@]}"
check_error "replay-missing-demos" "no-such-demos.json" "${replay[@]}" --demos "$work/no-such-demos.json"
check_error "replay-bad-timeout" "--timeout needs a positive number, got '-1'" \
  "${replay[@]}" --demos "$golden/case-0.json" --timeout -1
check_error "replay-unknown-option" "unknown option '--frobnicate'" "${replay[@]}" --frobnicate
check_error "replay-misspelt-option" "unknown option '--sensor'; did you mean '--sensors'?" \
  "${replay[@]}" --demos "$golden/case-0.json" --sensor SENSORS
check_error "replay-abbreviated-option" "unknown option '--time'; did you mean '--timeout'?" \
  "${replay[@]}" --demos "$golden/case-0.json" --time 0.5
check_error "replay-bad-min-period" "--min-period needs a number >= 0, got '-0.1'" \
  "${replay[@]}" --demos "$golden/case-0.json" --min-period -0.1
check_error "replay-bad-max-blind-steps" "--max-blind-steps needs a whole number >= 0, got '2.5'" \
  "${replay[@]}" --demos "$golden/case-0.json" --max-blind-steps 2.5
check_error "record-misspelt-option" "unknown option '--outptu'; did you mean '--output'?" \
  "$bin/btr-lcm-record" --demos "$work/live.json" --outptu "$work/bad.csv"
for program in btr-lcm-replay btr-lcm-record btr-lcm-probe btr-lcm-wire-test; do
  check_ns "$program-help" bash -c '"$1" --help | grep -q "^usage: $2"' _ "$bin/$program" "$program"
done
check_error "replay-missing-value" "--sensors needs a value" "${replay[@]}" --demos "$golden/case-0.json" --sensors
check_error "replay-same-channel" "--sensors and --reset are both SENSORS" \
  "${replay[@]}" --demos "$golden/case-0.json" --reset SENSORS
check_error "record-pattern-matches-command" "--sensors 'TELE.*|ROBOT_SENSORS' matches TELEOP, the --command channel" \
  "$bin/btr-lcm-record" --demos "$work/live.json" --output "$work/bad.csv" --sensors 'TELE.*|ROBOT_SENSORS' \
  --command TELEOP
check_error "record-same-channel" "--sensors and --command are both TELEOP" \
  "$bin/btr-lcm-record" --demos "$work/live.json" --output "$work/bad.csv" --sensors TELEOP --command TELEOP
check_error "record-no-output" "--output OUT.csv is required" "$bin/btr-lcm-record" --demos "$work/live.json"
check_error "record-missing-demos" "no-such-demos.json" \
  "$bin/btr-lcm-record" --demos "$work/no-such-demos.json" --output "$work/bad.csv" --log "$work/teleop.lcmlog"
check_error "record-live-option-with-log" "apply to live recording" \
  "${convert[@]}" --log "$work/teleop.lcmlog" --rate 5

summary
