#!/usr/bin/env bash
# The ROS 1 test, from a fresh machine: installs ROS 1 from Debian's packages,
# installs the btr library into a prefix under the build directory, builds the
# btr_ros catkin package against it, starts a real roscore on a free loopback
# port and runs the node tests (examples_cpp/ros1/btr_ros/test/node_test.py).
# Ends with the line "N passed, M failed"; exit status 0 only if all passed.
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

# The shared zero-command rules, compiled strictly and run.
if c++ -std=c++17 -Wall -Wextra -Werror -I"$repo/testkit/cpp" -o "$build/btr_safety_test" "$repo/examples_cpp/common/btr_safety_test.cpp" \
  >"$logs/safety.log" 2>&1 && "$build/btr_safety_test" >>"$logs/safety.log" 2>&1; then
  pass "zero-command rules (examples_cpp/common/btr_safety_test: $(tail -n 1 "$logs/safety.log"))"
else
  fail "zero-command rules (see $logs/safety.log)"
  cat "$logs/safety.log"
fi

if c++ -std=c++17 -Wall -Wextra -Werror -I"$repo/testkit/cpp" -o "$build/btr_guards_test" "$repo/examples_cpp/common/btr_guards_test.cpp" \
  >"$logs/guards.log" 2>&1 && "$build/btr_guards_test" >>"$logs/guards.log" 2>&1; then
  pass "shared input rules (examples_cpp/common/btr_guards_test: $(tail -n 1 "$logs/guards.log"))"
else
  fail "shared input rules (see $logs/guards.log)"
  cat "$logs/guards.log"
fi

if c++ -std=c++17 -Wall -Wextra -Werror -I"$repo/testkit/cpp" -o "$build/btr_demo_csv_test" "$repo/examples_cpp/common/btr_demo_csv_test.cpp" \
  >"$logs/demo_csv.log" 2>&1 && "$build/btr_demo_csv_test" "$build" >>"$logs/demo_csv.log" 2>&1; then
  pass "demo CSV rules shared with btr-lcm-record (examples_cpp/common/btr_demo_csv_test: $(tail -n 1 "$logs/demo_csv.log"))"
else
  fail "demo CSV rules (see $logs/demo_csv.log)"
  cat "$logs/demo_csv.log"
fi

# A catkin workspace holding the package (linked, as a user would).
mkdir -p "$ws/src"
ln -sfn "$package" "$ws/src/btr_ros"
step "catkin_make builds btr_ros against the installed library" "$logs/catkin_make.log" \
  catkin_make -C "$ws" -j2 -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_BUILD_TYPE=Release -DBTR_ROS_WERROR=ON
node=$ws/devel/lib/btr_ros/btr_node
if ldd "$node" | grep "$prefix/lib/libbtr.so" >/dev/null; then
  pass "btr_node links the installed libbtr.so"
else
  fail "btr_node does not link $prefix/lib/libbtr.so: $(ldd "$node" | grep btr)"
fi

# catkin_make install: the node (finding libbtr.so through its RUNPATH), launch files and config.
if catkin_make -C "$ws" install -j2 -DPYTHON_EXECUTABLE=/usr/bin/python3 >"$logs/catkin_install.log" 2>&1 &&
  readelf -d "$ws/install/lib/btr_ros/btr_node" | grep "RUNPATH.*$prefix/lib" >/dev/null &&
  [[ -f $ws/install/share/btr_ros/launch/replay.launch && -f $ws/install/share/btr_ros/launch/record.launch &&
    -f $ws/install/share/btr_ros/config/example.yaml ]]; then
  pass "catkin_make install: btr_node, launch files and config installed"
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

setsid /usr/bin/python3 "$package/test/node_test.py" --node "$node" --btr "$btr_cli" --golden "$golden" \
  --work "$build/node_test" >"$logs/node_test.log" 2>&1 &
tests_pid=$!
wait "$tests_pid"
tests_rc=$?
tests_pid=""
cat "$logs/node_test.log"
n_pass=$(grep -c '^PASS: ' "$logs/node_test.log")
n_fail=$(grep -c '^FAIL: ' "$logs/node_test.log")
tally "$n_pass" "$n_fail" # node_test.py printed its own PASS:/FAIL: lines
if ((n_pass + n_fail == 0)); then fail "node tests ran no check"; fi
if ((tests_rc != 0 && n_fail == 0)); then fail "node tests exited with status $tests_rc"; fi

core=$roscore_pid
cleanup
if kill -0 "$core" 2>/dev/null; then fail "roscore still running after the tests"; fi
end_run
