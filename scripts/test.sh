#!/usr/bin/env bash
# The whole test suite, on a fresh machine: installs what it needs, then runs
#   Rust: formatting, clippy, unit + integration + doc tests (golden cases included), rustdoc warnings
#   bench-smoke: a seconds-long `btr-dev bench`
#   C and C++: scripts/test-c.sh (valgrind, sanitizers, examples, ABI guard)
#   hardening: scripts/test-hardening.sh (fuzz corpus and generated inputs, short soak)
#   Python: scripts/test-python.sh
#   readme: scripts/test-readme.sh (the README's commands, word for word)
#   ROS 1 and LCM: scripts/test-ros.sh, scripts/test-lcm.sh (side by side)
#   closed loop: scripts/test-closed-loop.sh (the simulated robot over ROS and LCM, lockstep)
# Each test script ends with its "N passed, N failed" line (scripts/lib.sh); this script
# prints each part's time and stops at the first failing part.
# Set BTR_SKIP="ros lcm" (space-separated part names) to leave parts out locally.
set -euo pipefail
source "$(dirname "$0")/lib.sh"
cd "$BTR_ROOT"

part() { # part NAME COMMAND...
  local name="$1"
  shift
  case " ${BTR_SKIP:-} " in *" $name "*)
    echo "== $name: skipped (BTR_SKIP)"
    return 0
    ;;
  esac
  echo "== $name"
  local start=$SECONDS
  "$@"
  echo "== $name: ok ($((SECONDS - start)) s)"
}

# The whole suite needs about 5 GB of disk beside the clone (builds, packages).
free_mb=$(df -Pm "$BTR_ROOT" | awk 'NR == 2 { print $4 }')
echo "== disk: ${free_mb} MB free in $(df -P "$BTR_ROOT" | awk 'NR == 2 { print $6 }')"
if [ "${free_mb:-0}" -lt 6000 ]; then
  echo "warning: less than 6 GB free; the builds of the suite may not fit" >&2
fi

compgen -G "$BTR_GOLDEN/*.json" >/dev/null || {
  echo "golden cases not found in $BTR_GOLDEN" >&2
  exit 1
}

rust() {
  rustup component list --installed 2>/dev/null | grep clippy >/dev/null || rustup component add clippy rustfmt || true
  apt_install fonts-dejavu-core # text in the simulator's pictures
  if cargo fmt --version >/dev/null 2>&1; then
    cargo fmt --all -- --check
  fi
  if cargo clippy --version >/dev/null 2>&1; then
    cargo clippy --workspace --all-targets --locked -- -D warnings -D clippy::incompatible_msrv
  fi
  cargo test --workspace --locked
  # broken or private intra-doc links are errors
  RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked
}

# A few seconds of `btr-dev bench` on the smallest set, so the benchmark keeps building and
# running, and the floor (`--floor`) prints its line for the pieces of erf; those numbers
# are not checked (timings on a shared machine are not tests); the cost model's estimate
# is, within a factor of 2 (estimate_smoke).
bench_smoke() {
  cargo run --release --locked --quiet -p btr-dev -- bench --sizes 12x300x7 --threads 1,2 --steps 30 --baseline-steps 2 &&
    cargo run --release --locked --quiet -p btr-dev -- bench --sizes 12x100x3 --threads 1 --steps 5 --json >/dev/null &&
    cargo run --release --locked --quiet -p btr-dev -- bench --floor --sizes 12x300x7 |
    grep -E '^erf, one lane, every vector in one piece: \|x\| < 3 [0-9.]+ ns' &&
    estimate_smoke
}

# The library's estimate of a step (Model::step_cost: what `btr check` prints and
# max_step_work bounds) against steps timed with every cell live, on shapes from few
# long demonstrations to thousands of 2 samples and 32 sensors, both noise models,
# oversampling 1 to 12: it fails when the fastest of 41 steps is more than twice the
# estimate, or less than half. Sets whose steps take under 3 ms, so that a busy shared
# machine does not stretch them (`btr-dev bench --estimate` takes larger ones too).
estimate_smoke() {
  cargo run --release --locked --quiet -p btr-dev -- bench --estimate --threads 1 --steps 41 --factor 2 \
    --sizes 12x300x3,120x100x7,2000x2x8,30x100x32 --oversampling 1,3,12 --observation-model gaussian,cauchy
}

part rust rust
part bench-smoke bench_smoke
part c scripts/test-c.sh
part hardening scripts/test-hardening.sh
part python scripts/test-python.sh
part readme scripts/test-readme.sh
# ROS 1 and LCM side by side: each spends most of its time waiting on messages and
# timeouts (a roscore on localhost, LCM in its own network namespace), so together they
# take little more than the longer one. Each part's output is printed whole when both
# are done.
side_by_side() { # side_by_side NAME COMMAND NAME COMMAND
  local logs
  logs=$(mktemp -d)
  part "$1" "$2" >"$logs/1" 2>&1 &
  local first=$!
  part "$3" "$4" >"$logs/2" 2>&1 &
  local second=$!
  local status1=0 status2=0
  wait "$first" || status1=$?
  wait "$second" || status2=$?
  cat "$logs/1" "$logs/2"
  rm -rf "$logs"
  [[ $status1 -eq 0 && $status2 -eq 0 ]]
}
# Their packages first, one apt at a time (two at once would meet on dpkg's lock).
case " ${BTR_SKIP:-} " in *" ros "*) ;; *) bash scripts/ros-deps.sh ;; esac
case " ${BTR_SKIP:-} " in *" lcm "*) ;; *) bash scripts/lcm-deps.sh ;; esac
side_by_side ros scripts/test-ros.sh lcm scripts/test-lcm.sh
part closed-loop scripts/test-closed-loop.sh
echo "all test parts passed"
