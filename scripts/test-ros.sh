#!/usr/bin/env bash
# The ROS 1 test, from a fresh machine: installs ROS 1 from Debian's packages,
# installs the btr library into a prefix under the build directory, runs the
# rules the nodes share with the LCM programs (examples_cpp/common, the replay
# loop against the library, under valgrind), the adapters' arithmetic and
# the posterior picture,
# builds the btr_ros catkin package against the library, starts a real roscore
# on a free loopback port and runs the nodes' test on rostest
# (examples_cpp/ros1/btr_ros/test/node.test, node_test.py: one unittest test
# per behaviour). Ends with the line "N passed, M failed"; exit status 0 only
# if all passed.
#
#   bash scripts/test-ros.sh
# Golden cases: tests/golden of the repository.
# Environment: BTR_BUILD (default: <repo>/build; this test works in BTR_BUILD/ros).
set -uo pipefail

# shellcheck source=lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
repo=$BTR_ROOT
golden=$BTR_GOLDEN
build=$BTR_BUILD/ros
prefix=$BTR_BUILD/prefix
ws=$build/catkin_ws
logs=$build/logs
package=$repo/examples_cpp/ros1/btr_ros

roscore_pid=""
tests_pid=""

# The closing line (lib.sh), then the end of the script with its status.
end_run() {
  summary
  exit
}

stop_group() {  # stop_group PID SIGNAL SECONDS: SIGNAL to PID (which ends its children), SIGKILL to its group after SECONDS
  local pid=$1
  kill -0 "$pid" 2>/dev/null || return 0
  kill "-$2" "$pid" 2>/dev/null
  for _ in $(seq $(($3 * 10))); do
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  kill -KILL -- "-$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  return 0
}

cleanup() {
  [[ -n $tests_pid ]] && stop_group "$tests_pid" TERM 30
  [[ -n $roscore_pid ]] && stop_group "$roscore_pid" INT 10
  tests_pid=""
  roscore_pid=""
}
trap cleanup EXIT
on_signal() {
  [[ -n $tests_pid && -f $logs/node_test.log ]] && cat "$logs/node_test.log"
  cleanup
  fail "interrupted"
  end_run
}
trap on_signal INT TERM

# Fatal setup step: record it, and end the run when it fails.
step() {  # step NAME LOGFILE COMMAND...
  local name=$1 log=$2
  shift 2
  if "$@" >"$log" 2>&1; then
    pass "$name"
  else
    fail "$name (last lines of $log follow)"
    tail -n 40 "$log"
    end_run
  fi
}

mkdir -p "$build" "$logs"
if [[ ! -d $golden ]]; then
  fail "golden cases not found in $golden"
  end_run
fi

# ROS tools are Debian's: its python3, not a pyenv one earlier in PATH.
export PATH=/usr/bin:/bin:$PATH

step "ROS 1 packages installed (scripts/ros-deps.sh)" "$logs/ros-deps.log" bash "$repo/scripts/ros-deps.sh"
export CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-2}  # a shared 2-core machine
step "btr installed into $prefix (scripts/install.sh)" "$logs/install.log" bash "$repo/scripts/install.sh" "$prefix"
btr_cli=$prefix/bin/btr  # built by install.sh with cargo build --release

# The rules shared with the LCM programs and the adapters' arithmetic, compiled
# strictly and run (the replay loop and the adapters under valgrind too).
strict=(c++ -std=c++17 -Wall -Wextra -Werror -g -I"$repo/testkit/cpp")
valgrind=(valgrind --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite -q)
unit() {  # unit NAME WHAT SOURCE [COMPILER-ARGS...] -- [RUN-ARGS...]: build and run one test program
  local name=$1 what=$2 source=$3 compile=() args=()
  shift 3
  while [[ $# -gt 0 && $1 != -- ]]; do compile+=("$1"); shift; done
  [[ $# -gt 0 ]] && shift
  args=("$@")
  if "${strict[@]}" -o "$build/$name" "$source" "${compile[@]}" >"$logs/$name.log" 2>&1 &&
    "$build/$name" "${args[@]}" >>"$logs/$name.log" 2>&1; then
    pass "$what ($name: $(tail -n 1 "$logs/$name.log"))"
    return 0
  fi
  fail "$what (see $logs/$name.log)"
  cat "$logs/$name.log"
  return 1
}
under_valgrind() {  # under_valgrind NAME WHAT [RUN-ARGS...]: the program built by unit, under valgrind
  local name=$1 what=$2
  shift 2
  if "${valgrind[@]}" "$build/$name" "$@" >"$logs/$name-valgrind.log" 2>&1; then
    pass "$what under valgrind ($name: $(tail -n 1 "$logs/$name-valgrind.log"))"
  else
    fail "$what under valgrind (see $logs/$name-valgrind.log)"
    tail -n 30 "$logs/$name-valgrind.log"
  fi
}
common=$repo/examples_cpp/common
lib=(-I"$prefix/include" -L"$prefix/lib" -lbtr -Wl,-rpath,"$prefix/lib")
unit btr_safety_test "zero-command rules" "$common/btr_safety_test.cpp"
unit btr_guards_test "step rate, blind periods, names, throttle" "$common/btr_guards_test.cpp"
unit btr_demo_csv_test "demo CSV rules shared with btr-lcm-record" "$common/btr_demo_csv_test.cpp" -- "$build"
unit btr_replay_loop_test "the replay loop shared with btr-lcm-replay" "$common/btr_replay_loop_test.cpp" \
  "${lib[@]}" -- "$build" && under_valgrind btr_replay_loop_test "the replay loop" "$build"
unit sensor_math_test "LaserScan and IMU adapters on generated messages" "$package/test/sensor_math_test.cpp" \
  -I"$package/src" && under_valgrind sensor_math_test "the adapters"
# -O1: under valgrind, the pixel-by-pixel comparison of generated pictures takes seconds, not minutes.
unit posterior_image_test "the posterior picture, pixel by pixel on generated replays" \
  "$package/test/posterior_image_test.cpp" -O1 -I"$package/src" "${lib[@]}" -- --cost &&
  under_valgrind posterior_image_test "the posterior picture"

# A catkin workspace holding the package (linked, as a user would).
mkdir -p "$ws/src"
ln -sfn "$package" "$ws/src/btr_ros"
step "catkin_make builds btr_ros against the installed library" "$logs/catkin_make.log" \
  catkin_make -C "$ws" -j2 -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_BUILD_TYPE=Release -DBTR_ROS_WERROR=ON
node=$ws/devel/lib/btr_ros/btr_node
record_node=$ws/devel/lib/btr_ros/btr_record_node
for executable in "$node" "$record_node"; do
  if ldd "$executable" | grep "$prefix/lib/libbtr.so" >/dev/null; then
    pass "$(basename "$executable") links the installed libbtr.so"
  else
    fail "$(basename "$executable") does not link $prefix/lib/libbtr.so: $(ldd "$executable" | grep btr)"
  fi
done

# catkin_make install: the nodes (finding libbtr.so through their RUNPATH), launch files and config.
if catkin_make -C "$ws" install -j2 -DPYTHON_EXECUTABLE=/usr/bin/python3 >"$logs/catkin_install.log" 2>&1 &&
  readelf -d "$ws/install/lib/btr_ros/btr_node" | grep "RUNPATH.*$prefix/lib" >/dev/null &&
  readelf -d "$ws/install/lib/btr_ros/btr_record_node" | grep "RUNPATH.*$prefix/lib" >/dev/null &&
  [[ -f $ws/install/share/btr_ros/launch/replay.launch && -f $ws/install/share/btr_ros/launch/record.launch &&
    -f $ws/install/share/btr_ros/config/example.yaml && -f $ws/install/share/btr_ros/config/example_replay.yaml &&
    -f $ws/install/share/btr_ros/config/example_record.yaml ]]; then
  pass "catkin_make install: btr_node, btr_record_node, launch files and config installed"
else
  fail "catkin_make install (see $logs/catkin_install.log)"
fi

set +u
# shellcheck disable=SC1091
source "$ws/devel/setup.bash"
set -u

# A real roscore on a free loopback port, logs kept under the build directory.
port=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI=http://127.0.0.1:$port ROS_IP=127.0.0.1 ROS_HOME=$build/ros_home
unset ROS_HOSTNAME
setsid roscore -p "$port" >"$logs/roscore.log" 2>&1 &
roscore_pid=$!
up=0
for _ in $(seq 100); do
  if rosparam get /run_id >/dev/null 2>&1 && rosnode list 2>/dev/null | grep /rosout >/dev/null; then
    up=1
    break
  fi
  sleep 0.2
done
if ((up)); then
  pass "roscore running at $ROS_MASTER_URI"
else
  fail "roscore did not start at $ROS_MASTER_URI"
  tail -n 20 "$logs/roscore.log"
  end_run
fi

# The nodes' test on rostest, reusing this roscore; --text streams its checks
# here, and its own summary (unittest's) gives the counts.
mkdir -p "$build/node_test"
setsid rostest --reuse-master --text btr_ros node.test node:="$node" record_node:="$record_node" btr:="$btr_cli" \
  golden:="$golden" work:="$build/node_test" >"$logs/node_test.log" 2>&1 &
tests_pid=$!
wait "$tests_pid"
tests_pid=""
cat "$logs/node_test.log"
summary_tests=$(sed -n 's/^ \* TESTS: \([0-9]*\).*/\1/p' "$logs/node_test.log" | tail -n 1)
summary_errors=$(sed -n 's/^ \* ERRORS: \([0-9]*\).*/\1/p' "$logs/node_test.log" | tail -n 1)
summary_failures=$(sed -n 's/^ \* FAILURES: \([0-9]*\).*/\1/p' "$logs/node_test.log" | tail -n 1)
if [[ -z $summary_tests || -z $summary_errors || -z $summary_failures || $summary_tests == 0 ]]; then
  fail "the node test (rostest) gave no summary (see $logs/node_test.log)"
else
  n_fail=$((summary_errors + summary_failures))
  echo "node test: $summary_tests tests ($(grep -c '^PASS: \|^FAIL: \| PASS: \| FAIL: ' "$logs/node_test.log") checks), $n_fail failed"
  tally $((summary_tests - n_fail)) "$n_fail" # one per unittest test of node_test.py
fi

core=$roscore_pid
cleanup
if kill -0 "$core" 2>/dev/null; then fail "roscore still running after the tests"; fi
end_run
