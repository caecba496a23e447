#!/usr/bin/env bash
# The README's ROS 1 and LCM walkthroughs, word for word, with the simulated e-puck
# standing in for the robot and the scripted teleoperator for the joystick: record two
# demonstrations, make the demo set, `btr check` it, replay one trial in closed loop.
# Every README block marked `<!-- run: scripts/test-walkthrough.sh -->` is here, its
# lines in the README's order (tests/docs.rs checks it); a block the README runs in a
# terminal of its own (it keeps it) runs here in the background, and its Ctrl-C is a
# SIGINT. As in a new user's shell: a scratch home folder, from the repository's folder,
# `$HOME/btr` and `~/catkin_ws` being the library and the workspace that
# scripts/test-ros.sh and scripts/test-lcm.sh built (linked, not rebuilt). LCM runs in a
# network namespace of its own (root needed), where the README's route commands are
# harmless. At the end, no process of the run is left and the checkout holds no file
# the commands wrote. Ends with "N passed, N failed".
#
#   bash scripts/test-walkthrough.sh ros|lcm
set -uo pipefail
# shellcheck source=lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
middleware=${1:-}
[[ $middleware == ros || $middleware == lcm ]] || {
  echo "usage: $0 ros|lcm" >&2
  exit 2
}
export PATH=/usr/bin:/bin:$PATH CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-2}
export CARGO_HOME="${CARGO_HOME:-$HOME/.cargo}" RUSTUP_HOME="${RUSTUP_HOME:-$HOME/.rustup}"
scratch=$(mktemp -d /tmp/btr-walkthrough-XXXXXX)
logs=$BTR_BUILD/walkthrough-$middleware
mkdir -p "$logs"
rm -f "$logs"/*.log
pids=()
netns=""

tree_state() {
  git -C "$BTR_ROOT" status --porcelain --ignored --untracked-files=all 2>/dev/null |
    grep -Ev '^(!!|\?\?) (build/|target/|bindings/python/build/|.*\.egg-info/|.*__pycache__/)' || true
}
before=$(tree_state)

# The README's blocks run as in a user's shell: without set -u (ROS's setup.bash needs that).
# background NAME COMMAND...: a terminal the walkthrough keeps (its own process group).
background() {
  local name=$1
  shift
  if declare -F "$1" >/dev/null; then
    setsid bash -c "$(declare -f "$1"); $*" >"$logs/$name.log" 2>&1 &
  else
    setsid "$@" >"$logs/$name.log" 2>&1 &
  fi
  pids+=($!)
}
# interrupt PID: Ctrl-C in that terminal, then waits (10 s, then SIGKILL).
interrupt() {
  kill -INT -- "-$1" 2>/dev/null
  for _ in $(seq 100); do
    kill -0 "$1" 2>/dev/null || break
    sleep 0.1
  done
  kill -KILL -- "-$1" 2>/dev/null
  wait "$1" 2>/dev/null
}
cleanup() {
  local pid
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do interrupt "${pids[i]}"; done
  pids=()
  [[ -n $netns ]] && ip netns del "$netns" 2>/dev/null
  netns=""
  rm -rf "$scratch"
}
trap cleanup EXIT

# check NAME COMMAND...: one check, with the logs' tails on failure.
check() {
  local name=$1
  shift
  if "$@" >>"$logs/checks.log" 2>&1; then
    pass "walkthrough $middleware: $name"
  else
    fail "walkthrough $middleware: $name"
    for f in "$logs"/*.log; do
      echo "    -- $f"
      tail -n 12 "$f" | sed 's/^/    /'
    done
  fi
}
# wait_for SECONDS COMMAND...: until COMMAND succeeds.
wait_for() {
  local end=$((SECONDS + $1))
  shift
  until "$@" >/dev/null 2>&1; do
    ((SECONDS < end)) || return 1
    sleep 0.2
  done
}
# rows FILE: the demonstration CSV has a header and at least 20 samples.
rows() { (($(wc -l <"$1") > 20)); }
# told TEXT FILE: a program said TEXT.
told() { grep -F -- "$1" "$2"; }

echo "== btr-sim (release)"
if ! (cd "$BTR_ROOT" && cargo build --release --locked -p btr-sim) >"$logs/build.log" 2>&1; then
  fail "walkthrough $middleware: btr-sim builds"
  summary
  exit 1
fi
target=${CARGO_TARGET_DIR:-$BTR_ROOT/target}
[[ $target == "$BTR_ROOT/target" ]] || ln -sfn "$target" "$scratch/target" # not reached by the README's $PWD
export HOME=$scratch/home
mkdir -p "$HOME"
cd "$BTR_ROOT"
start=$SECONDS

ros_walkthrough() {
  local ws=$BTR_BUILD/ros/catkin_ws robot recorder replayer
  [[ -f $ws/devel/setup.bash ]] || {
    fail "walkthrough ros: scripts/test-ros.sh built no workspace in $ws"
    return
  }
  ln -s "$BTR_BUILD/prefix" "$HOME/btr"
  ln -s "$ws" "$HOME/catkin_ws"
  # a master of the run's own, on a free port (the README's roslaunch starts it)
  local port
  port=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  export ROS_MASTER_URI=http://127.0.0.1:$port ROS_IP=127.0.0.1
  unset ROS_HOSTNAME

  # the README's build block ends with the channel file
  mkdir -p "$HOME/runs" && cp examples_cpp/ros1/btr_ros/config/sim_epuck_channels.json "$HOME/runs/channels.json"

  # terminal 1: the robot
  ros_robot() {
    source ~/catkin_ws/devel/setup.bash
    roslaunch btr_ros sim_robot.launch btr_sim:=$PWD/target/release/btr-sim   # 4 demonstrations, 2 trials
  }
  background robot ros_robot
  robot=${pids[-1]}
  check "sim_robot.launch offers /sim_robot/drive" wait_for 60 bash -c 'source ~/catkin_ws/devel/setup.bash && rosservice list | grep -x /sim_robot/drive'

  # terminal 2: the recorder
  ros_recorder() {
    source ~/catkin_ws/devel/setup.bash
    roslaunch btr_ros record.launch record_path:=$HOME/runs/run-{n}.csv channels:=$HOME/runs/channels.json config:=$(rospack find btr_ros)/config/sim_epuck.yaml
  }
  background recorder ros_recorder
  recorder=${pids[-1]}
  check "record.launch offers /btr_record/start" wait_for 60 bash -c 'source ~/catkin_ws/devel/setup.bash && rosservice list | grep -x /btr_record/start'

  # terminal 3, once per demonstration (two here)
  ros_demonstrations() {
    source ~/catkin_ws/devel/setup.bash
    for _ in 1 2; do
      rosservice call /btr_record/start
      rosservice call /sim_robot/drive    # with a robot: drive the task with the joystick
      rosservice call /btr_record/stop
    done
  }
  (set +u; ros_demonstrations) >"$logs/demonstrations.log" 2>&1
  check "two demonstrations driven" told "demonstration 2 of 4 driven" "$logs/demonstrations.log"
  check "run-01.csv and run-02.csv recorded" bash -c "$(declare -f rows); rows $HOME/runs/run-01.csv && rows $HOME/runs/run-02.csv"

  # terminal 2: Ctrl-C the recorder; terminal 3: the demo set, checked
  interrupt "$recorder"
  ros_demo_set() {
    cd "$HOME/runs"
    python3 -c 'import glob, json; d = json.load(open("channels.json")); d["demos"] = [{"file": f} for f in sorted(glob.glob("run-*.csv"))]; json.dump(d, open("demos.json", "w"), indent=1)'
    "$HOME/btr/bin/btr" check demos.json
  }
  (set +u; ros_demo_set) >"$logs/demo-set.log" 2>&1
  check "btr check accepts demos.json of two demonstrations" bash -c "grep -F 'demonstrations: 2 (' '$logs/demo-set.log' && grep -x ok '$logs/demo-set.log'"

  # terminal 2: the replay
  ros_replayer() {
    source ~/catkin_ws/devel/setup.bash
    roslaunch btr_ros replay.launch demos:=$HOME/runs/demos.json config:=$(rospack find btr_ros)/config/sim_epuck.yaml
  }
  background replayer ros_replayer
  replayer=${pids[-1]}
  check "replay.launch offers /btr/reset" wait_for 60 bash -c 'source ~/catkin_ws/devel/setup.bash && rosservice list | grep -x /btr/reset'

  # terminal 3, once per trial (one here)
  ros_trial() {
    source ~/catkin_ws/devel/setup.bash
    rosservice call /sim_robot/trial    # with a robot: place it, and let it drive
  }
  (set +u; ros_trial) >"$logs/trial.log" 2>&1
  check "the trial is driven by btr_node and its outcome said" bash -c \
    "grep -E 'trial 1 of 2 \\(.*\\): (success|collision|wrong room|stopped)' '$logs/trial.log' && ! grep -F 'no command came' '$logs/trial.log'"

  interrupt "$replayer"
  interrupt "$robot"
  pids=()
  check "no red REQUIRED banner at the end" bash -c "! grep -h 'REQUIRED process' '$logs'/robot.log '$logs'/recorder.log '$logs'/replayer.log"

  # the page's one-command run (8 demonstrations, 8 trials, lockstep, about 25 s): it ends
  # the launch itself, without roslaunch's banner for a required node that died, its result
  # in context and equal to the in-process evaluation of the same seeds
  ros_sim_demo() {
    source ~/catkin_ws/devel/setup.bash
    roslaunch btr_ros sim_demo.launch task:=go-to-room btr_sim:=$PWD/target/release/btr-sim
  }
  (set +u; timeout -s INT 120 bash -c "$(declare -f ros_sim_demo); ros_sim_demo") >"$logs/sim-demo.log" 2>&1
  echo "roslaunch: exit status $?" >>"$logs/sim-demo.log"
  "$BTR_ROOT/target/release/btr-sim" eval --task go-to-room --demos 8 --trials 8 --seed 2 --json >"$scratch/eval.json" 2>/dev/null
  check "sim_demo.launch ends cleanly, its outcomes in context, as in-process" bash -c \
    "grep -E 'outcomes of 8 trials with 8 demonstrations: .*full set reaches 83.75 %' '$logs/sim-demo.log' &&
     grep -x 'roslaunch: exit status 0' '$logs/sim-demo.log' && test -s ~/btr-sim/ros-demo/traces-go-to-room.png &&
     ! grep 'REQUIRED process' '$logs/sim-demo.log' &&
     python3 -c 'import json, sys; sys.exit(json.load(open(sys.argv[1]))[\"trial_outcomes\"] != json.load(open(sys.argv[2]))[\"trial_outcomes\"])' \
       ~/btr-sim/ros-demo/summary.json '$scratch/eval.json'"
}

lcm_walkthrough() {
  local example=$BTR_BUILD/lcm-test/example robot logger replayer
  [[ -x $example/btr-lcm-sim ]] || {
    fail "walkthrough lcm: scripts/test-lcm.sh built no programs in $example"
    return
  }
  # $HOME/btr: the library and the programs, installed as the README's build block does
  cp -a "$BTR_BUILD/lcm-test/prefix" "$HOME/btr"
  cmake --install "$example" --prefix "$HOME/btr" >"$logs/install.log" 2>&1
  check "cmake --install puts btr-lcm-sim beside the library" test -x "$HOME/btr/bin/btr-lcm-sim"
  netns=btr-walkthrough-$$
  ip netns add "$netns" || {
    fail "walkthrough lcm: network namespace (root needed)"
    netns=""
    return
  }
  in_ns=(nsenter --net="/run/netns/$netns" --)

  # the README's route block, in the namespace, whose loopback is up as a machine's is
  "${in_ns[@]}" ip link set lo up
  lcm_route() {
    $(command -v sudo) ip link set lo multicast on && $(command -v sudo) ip route add 224.0.0.0/4 dev lo
    export LCM_DEFAULT_URL='udpm://239.255.76.67:7667?ttl=0'   # messages stay on this machine
  }
  "${in_ns[@]}" bash -c "$(declare -f lcm_route); set -e; lcm_route" >"$logs/route.log" 2>&1
  check "the multicast route over the loopback" told "dev lo" <("${in_ns[@]}" ip route get 239.255.76.67)

  # terminal 1: the robot
  lcm_robot() {
    export LCM_DEFAULT_URL='udpm://239.255.76.67:7667?ttl=0'
    "$HOME/btr/bin/btr-lcm-sim" robot --sim "$PWD/target/release/btr-sim"   # 4 demonstrations, 2 trials
  }
  background robot "${in_ns[@]}" bash -c "$(declare -f lcm_robot); lcm_robot"
  robot=${pids[-1]}
  check "btr-lcm-sim robot is ready" wait_for 30 told "is ready" "$logs/robot.log"

  # terminal 2: the folder and the logger of the first demonstration (then of the
  # second, as the README says); terminal 3: its drive
  lcm_logger_01() {
    export LCM_DEFAULT_URL='udpm://239.255.76.67:7667?ttl=0'
    mkdir -p "$HOME/lcm-runs" && cp examples_cpp/ros1/btr_ros/config/sim_epuck_channels.json "$HOME/lcm-runs/channels.json"
    cd "$HOME/lcm-runs" && lcm-logger drive-01.lcmlog
  }
  lcm_logger_02() {
    export LCM_DEFAULT_URL='udpm://239.255.76.67:7667?ttl=0'
    cd "$HOME/lcm-runs" && lcm-logger drive-02.lcmlog
  }
  lcm_drive() {
    export LCM_DEFAULT_URL='udpm://239.255.76.67:7667?ttl=0'
    "$HOME/btr/bin/btr-lcm-sim" drive    # with a robot: drive the task with the joystick
  }
  for n in 01 02; do
    background "logger-$n" "${in_ns[@]}" bash -c "$(declare -f "lcm_logger_$n"); lcm_logger_$n"
    logger=${pids[-1]}
    wait_for 10 test -f "$HOME/lcm-runs/drive-$n.lcmlog"
    sleep 0.5
    "${in_ns[@]}" bash -c "$(declare -f lcm_drive); lcm_drive" >>"$logs/drive.log" 2>&1
    interrupt "$logger"
    unset 'pids[-1]'
  done
  check "two demonstrations driven" told "demonstration 2 of 4 driven" "$logs/drive.log"

  # terminal 2: the logs converted, the demo set checked
  lcm_demo_set() {
    cd "$HOME/lcm-runs"
    "$HOME/btr/bin/btr-lcm-record" --log drive-01.lcmlog --demos channels.json --output run-01.csv --sensors SENSORS --command COMMAND
    "$HOME/btr/bin/btr-lcm-record" --log drive-02.lcmlog --demos channels.json --output run-02.csv --sensors SENSORS --command COMMAND
    python3 -c 'import glob, json; d = json.load(open("channels.json")); d["demos"] = [{"file": f} for f in sorted(glob.glob("run-*.csv"))]; json.dump(d, open("demos.json", "w"), indent=1)'
    "$HOME/btr/bin/btr" check demos.json
  }
  (set -e; lcm_demo_set) >"$logs/demo-set.log" 2>&1
  check "the logs become run-01.csv and run-02.csv" bash -c "$(declare -f rows); rows $HOME/lcm-runs/run-01.csv && rows $HOME/lcm-runs/run-02.csv"
  check "btr check accepts demos.json of two demonstrations" bash -c "grep -F 'demonstrations: 2 (' '$logs/demo-set.log' && grep -x ok '$logs/demo-set.log'"

  # terminal 2: the replay; terminal 3: one trial
  lcm_replayer() {
    export LCM_DEFAULT_URL='udpm://239.255.76.67:7667?ttl=0'
    cd "$HOME/lcm-runs"
    "$HOME/btr/bin/btr-lcm-replay" --demos demos.json --sensors SENSORS --command COMMAND
  }
  background replayer "${in_ns[@]}" bash -c "$(declare -f lcm_replayer); lcm_replayer"
  replayer=${pids[-1]}
  sleep 1
  lcm_trial() {
    export LCM_DEFAULT_URL='udpm://239.255.76.67:7667?ttl=0'
    "$HOME/btr/bin/btr-lcm-sim" trial
  }
  "${in_ns[@]}" bash -c "$(declare -f lcm_trial); lcm_trial" >"$logs/trial.log" 2>&1
  check "the trial is driven by btr-lcm-replay and its outcome said" bash -c \
    "grep -E 'trial 1 of 2 \\(.*\\): (success|collision|wrong room|stopped)' '$logs/trial.log' && ! grep -F 'no command came' '$logs/trial.log'"
  interrupt "$replayer"
  interrupt "$robot"
  pids=()
  check "Ctrl-C stops the robot and the replay without an error" bash -c \
    "! grep -E 'receive failed|error' '$logs/robot.log' '$logs/replayer.log'"
}

"${middleware}_walkthrough"
echo "   ($((SECONDS - start)) s)"
cd /
cleanup
trap - EXIT
left=$(ps -eo pid=,args= | grep -F "$scratch" | grep -v grep || true)
check "no process of the run is left" test -z "$left"
after=$(tree_state)
check "the commands wrote nothing into the checkout" test "$before" == "$after"
summary
