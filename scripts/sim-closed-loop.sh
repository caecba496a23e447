#!/usr/bin/env bash
# Teach and repeat over a middleware, with the simulated e-puck as the robot:
# records TASK's training set with the scripted teleoperator through ROS 1
# (btr_record_node) or LCM (lcm-logger, then btr-lcm-record --log),
# replays TRIALS trials through btr_node or btr-lcm-replay, and prints the JSON
# object of `btr-sim eval --json` (outcomes, counts, by condition, every
# trial's outcome) with the measured rates and latencies.
#
#   scripts/sim-closed-loop.sh ros|lcm TASK TRIALS SEED [--realtime] [--demos K] [--record-seed R]
#                              [--traces FILE.png|svg]
#
# Lockstep by default (the world waits for each command; ROS nodes run on the
# simulated /clock); --realtime runs at 10 Hz on the wall clock. It installs
# what is missing (scripts/ros-deps.sh or lcm-deps.sh, the library into
# BTR_BUILD/prefix), starts what it needs (roscore on a free loopback port, or
# a network namespace of its own for LCM) and stops everything on exit.
# The run's files stay in BTR_BUILD/closed-loop/MIDDLEWARE-TASK (-realtime).
set -euo pipefail
# shellcheck source=lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
repo=$BTR_ROOT

usage() {
  echo "usage: $0 ros|lcm TASK TRIALS SEED [--realtime] [--demos K] [--record-seed R] [--traces FILE]" >&2
  exit 2
}
(($# >= 4)) || usage
middleware=$1 task=$2 trials=$3 seed=$4
shift 4
clock=lockstep demos_arg=() record_seed=1 traces_arg=()
while (($#)); do
  case $1 in
    --realtime) clock=realtime ;;
    --demos) (($# >= 2)) || usage; demos_arg=(--demos "$2"); shift ;;
    --record-seed) (($# >= 2)) || usage; record_seed=$2; shift ;;
    --traces) (($# >= 2)) || usage; traces_arg=(--traces "$(realpath -m "$2")"); shift ;;
    *) echo "unknown argument: $1" >&2; usage ;;
  esac
  shift
done
case $middleware in ros | lcm) ;; *) echo "the middleware is ros or lcm, not '$middleware'" >&2; usage ;; esac
case $task in look | dead-end | go-to-room | complex) ;; *) echo "unknown task '$task'" >&2; usage ;; esac
[[ $trials =~ ^[1-9][0-9]*$ ]] || { echo "TRIALS must be a positive integer, not '$trials'" >&2; usage; }
[[ $seed =~ ^[0-9]+$ ]] || { echo "SEED must be a non-negative integer, not '$seed'" >&2; usage; }
[[ $record_seed =~ ^[0-9]+$ ]] || { echo "--record-seed must be a non-negative integer" >&2; usage; }

work=$BTR_BUILD/closed-loop/$middleware-$task
[[ $clock == realtime ]] && work=$work-realtime
logs=$work/logs
rm -rf "$work"
mkdir -p "$logs"
log() { echo "sim-closed-loop: $*" >&2; }
helper=(/usr/bin/python3 "$repo/sim/scripts/closed_loop.py")
export PATH=/usr/bin:/bin:$PATH  # Debian's python3 and ROS tools first
export CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-2}

# ---- processes we start, stopped on exit --------------------------------------
pids=()
netns=""
stop_pid() {  # stop_pid PID SIGNAL: SIGNAL, then SIGKILL after 10 s; returns its exit status
  local pid=$1 status=0 i
  kill "-$2" "$pid" 2>/dev/null || true
  for ((i = 0; i < 100; i++)); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill -KILL "$pid" 2>/dev/null || true
  wait "$pid" || status=$?
  forget "$pid"
  return "$status"
}
forget() {  # forget PID: no longer ours to stop
  local kept=() p
  for p in "${pids[@]}"; do [[ $p == "$1" ]] || kept+=("$p"); done
  pids=("${kept[@]}")
}
wait_pid() {  # wait_pid PID: waits for it to exit; returns its exit status
  local status=0
  wait "$1" || status=$?
  forget "$1"
  return "$status"
}
cleanup() {
  local pid
  for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
  sleep 0.5
  for pid in "${pids[@]}"; do kill -KILL "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; done
  pids=()
  [[ -n $netns ]] && ip netns del "$netns" 2>/dev/null
  netns=""
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
wait_for() {  # wait_for SECONDS COMMAND...: until COMMAND succeeds
  local i
  for ((i = 0; i < $1 * 10; i++)); do "${@:2}" && return 0; sleep 0.1; done
  return 1
}
run_logged() {  # run_logged NAME COMMAND...: fails with the log's end shown
  local name=$1
  shift
  if ! "$@" >"$logs/$name.log" 2>&1; then
    log "$name failed (last lines of $logs/$name.log):"
    tail -n 30 "$logs/$name.log" >&2
    exit 1
  fi
}

# ---- build -------------------------------------------------------------------
log "installing what is missing and building (logs in $logs)"
run_logged deps bash "$repo/scripts/$middleware-deps.sh"
prefix=$BTR_BUILD/prefix
run_logged install bash "$repo/scripts/install.sh" "$prefix"
run_logged btr-sim cargo build --release --locked -p btr-sim --manifest-path "$repo/Cargo.toml"
sim=${CARGO_TARGET_DIR:-$repo/target}/release/btr-sim
sim_args=(--task "$task" --record-seed "$record_seed" "${demos_arg[@]}" --clock "$clock")

record_dir=$work/demos
mkdir -p "$record_dir"
channels=$work/channels.json

if [[ $middleware == ros ]]; then
  ws=$BTR_BUILD/ros/catkin_ws
  mkdir -p "$ws/src"
  ln -sfn "$repo/examples_cpp/ros1/btr_ros" "$ws/src/btr_ros"
  run_logged catkin_make catkin_make -C "$ws" -j2 -DPYTHON_EXECUTABLE=/usr/bin/python3 \
    -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release
  set +u
  # shellcheck disable=SC1091
  source "$ws/devel/setup.bash"
  set -u
  node=$ws/devel/lib/btr_ros/btr_node
  record_node=$ws/devel/lib/btr_ros/btr_record_node
  bridge=(/usr/bin/python3 "$repo/examples_cpp/ros1/btr_ros/scripts/sim_bridge.py")

  port=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  export ROS_MASTER_URI=http://127.0.0.1:$port ROS_IP=127.0.0.1 ROS_HOME=$work/ros_home
  unset ROS_HOSTNAME
  setsid roscore -p "$port" >"$logs/roscore.log" 2>&1 &
  pids+=($!)
  roscore_pid=$!
  wait_for 30 rosparam get /run_id >/dev/null 2>&1 || { log "roscore did not start"; exit 1; }
  log "roscore at $ROS_MASTER_URI"
  if [[ $clock == lockstep ]]; then rosparam set /use_sim_time true; else rosparam set /use_sim_time false; fi

  # recording: the bridge's simulator writes the channel layout first, then waits for the recorder
  log "recording the $task training set over ROS ($clock)"
  "${bridge[@]}" _recorder:=/btr_record _stats:="$work/record-stats.json" -- \
    "$sim" robot record "${sim_args[@]}" --channels "$channels" -o "$work/record.json" \
    >"$logs/record-bridge.log" 2>&1 &
  bridge_pid=$!
  pids+=("$bridge_pid")
  wait_for 30 test -s "$channels" || { log "the simulator wrote no $channels"; exit 1; }
  "$record_node" __name:=btr_record _demos:="$channels" _record_path:="$record_dir/run-{n}.csv" \
    _step_on_message:=true _autostart:=false _sensor_timeout:=0.5 >"$logs/recorder.log" 2>&1 &
  recorder_pid=$!
  pids+=("$recorder_pid")
  wait_pid "$bridge_pid" || { log "recording failed:"; tail -n 20 "$logs/record-bridge.log" >&2; exit 1; }
  stop_pid "$recorder_pid" INT || { log "btr_record_node did not exit cleanly"; tail -n 20 "$logs/recorder.log" >&2; exit 1; }
else
  build=$BTR_BUILD/lcm-closed-loop
  run_logged cmake-configure cmake -S "$repo/examples_cpp/lcm" -B "$build" -DCMAKE_PREFIX_PATH="$prefix" \
    -DCMAKE_BUILD_TYPE=Release
  run_logged cmake-build cmake --build "$build" -j 2
  export LCM_DEFAULT_URL='udpm://239.255.76.67:7667?ttl=0'
  netns=btr-closed-loop-$$
  ip netns add "$netns"
  in_ns=(nsenter --net="/run/netns/$netns" --)
  "${in_ns[@]}" ip link set lo up
  "${in_ns[@]}" ip route add 224.0.0.0/4 dev lo
  log "network namespace $netns (multicast on its loopback only)"

  log "recording the $task training set over LCM ($clock)"
  mkdir -p "$work/lcmlogs"
  "${in_ns[@]}" "$build/btr-lcm-sim" --log-dir "$work/lcmlogs" --stats "$work/record-stats.json" -- \
    "$sim" robot record "${sim_args[@]}" --channels "$channels" -o "$work/record.json" \
    >"$logs/record-bridge.log" 2>&1 &
  bridge_pid=$!
  pids+=("$bridge_pid")
  wait_pid "$bridge_pid" || { log "recording failed:"; tail -n 20 "$logs/record-bridge.log" >&2; exit 1; }
  for lcmlog in "$work"/lcmlogs/demo-*.lcmlog; do
    name=$(basename "$lcmlog" .lcmlog)
    "$build/btr-lcm-record" --log "$lcmlog" --demos "$channels" --output "$record_dir/${name/demo-/run-}.csv" \
      >>"$logs/convert.log" 2>&1 || { log "converting $lcmlog failed:"; tail -n 5 "$logs/convert.log" >&2; exit 1; }
  done
fi

# ---- the demo set --------------------------------------------------------------
mapfile -t csvs < <(find "$record_dir" -name 'run-*.csv' | sort -V)
((${#csvs[@]} > 0)) || { log "no demonstration was recorded"; exit 1; }
if [[ $clock == lockstep ]]; then
  "${helper[@]}" check-lengths "$work/record.json" "${csvs[@]}" || { log "recorded demonstrations are incomplete"; exit 1; }
fi
"${helper[@]}" demo-set "$channels" "$work/demos.json" "${csvs[@]}"
limit=$("${helper[@]}" time-limit "${csvs[@]}")
log "${#csvs[@]} demonstrations recorded in $record_dir; replaying $trials trials (at most $limit periods each)"
replay_args=(robot replay "${sim_args[@]}" --trials "$trials" --seed "$seed" --time-limit "$limit" -o "$work/summary.json"
  "${traces_arg[@]}")

# ---- replay ----------------------------------------------------------------------
if [[ $middleware == ros ]]; then
  "$node" __name:=btr _demos:="$work/demos.json" _step_on_message:=true _stop_on_finish:=true \
    _sensor_timeout:=0.5 _rate:=10 >"$logs/replayer.log" 2>&1 &
  replayer_pid=$!
  pids+=("$replayer_pid")
  "${bridge[@]}" _replayer:=/btr _stats:="$work/replay-stats.json" -- "$sim" "${replay_args[@]}" \
    >"$logs/replay-bridge.log" 2>&1 || { log "replay failed:"; tail -n 20 "$logs/replay-bridge.log" >&2; exit 1; }
  stop_pid "$replayer_pid" INT || { log "btr_node did not exit cleanly"; tail -n 20 "$logs/replayer.log" >&2; exit 1; }
  stop_pid "$roscore_pid" INT || true
else
  # lockstep: readings come as fast as they are answered, so no step-rate limit; real
  # time: at most one step per 0.09 s on average, the default of --rate 10, as btr_node's 0.9 / ~rate
  min_period=0
  [[ $clock == realtime ]] && min_period=0.09
  "${in_ns[@]}" "$build/btr-lcm-replay" --demos "$work/demos.json" --timeout 0.5 --min-period "$min_period" \
    2>"$logs/replayer.log" &
  replayer_pid=$!
  pids+=("$replayer_pid")
  wait_for 30 grep -q "listening on" "$logs/replayer.log" || { log "btr-lcm-replay did not start"; cat "$logs/replayer.log" >&2; exit 1; }
  "${in_ns[@]}" "$build/btr-lcm-sim" --stats "$work/replay-stats.json" -- "$sim" "${replay_args[@]}" \
    >"$logs/replay-bridge.log" 2>&1 || { log "replay failed:"; tail -n 20 "$logs/replay-bridge.log" >&2; exit 1; }
  stop_pid "$replayer_pid" TERM || { log "btr-lcm-replay did not exit cleanly"; tail -n 20 "$logs/replayer.log" >&2; exit 1; }
fi

"${helper[@]}" report "$work/summary.json" "$middleware" record_stats="$work/record-stats.json" \
  replay_stats="$work/replay-stats.json"
