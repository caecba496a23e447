#!/usr/bin/env bash
# The README's commands, word for word, as a new user runs them: from the repository's
# folder, with a scratch folder as the home folder, so that `$HOME/btr`, `$HOME/btr-venv`
# and `~/btr-sim` are made there (and removed at the end) while cargo's, rustup's and
# pip's caches stay where they are. Every README block marked
# `<!-- run: scripts/test-readme.sh -->` is one function below, its lines as in the
# README (tests/docs.rs checks that they are); each function is one check, followed by
# what its output must show. At the end, the checkout must hold no file the commands
# wrote, build folders aside. Ends with "N passed, N failed".
set -euo pipefail
source "$(dirname "$0")/lib.sh"

apt_need cmake cmake
apt_need g++ g++
python3 -c 'import venv, ensurepip' 2>/dev/null || apt_install python3-venv
apt_install fonts-dejavu-core # text in the simulator's pictures

export CARGO_HOME="${CARGO_HOME:-$HOME/.cargo}" RUSTUP_HOME="${RUSTUP_HOME:-$HOME/.rustup}"
export PIP_CACHE_DIR="${PIP_CACHE_DIR:-$HOME/.cache/pip}"
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
logs="$BTR_BUILD/readme"
mkdir -p "$logs"
export HOME="$scratch/home"
mkdir -p "$HOME"
cd "$BTR_ROOT"

# What the checkout holds besides its build folders (to compare before and after).
tree_state() {
  git -C "$BTR_ROOT" status --porcelain --ignored --untracked-files=all 2>/dev/null |
    grep -Ev '^(!!|\?\?) (build/|target/|bindings/python/build/|.*\.egg-info/|.*__pycache__/)' || true
}
before="$(tree_state)"

# block NAME: runs readme_NAME with errexit in a subshell, its output in the log; then
# check_NAME (if any) on that log. One check either way.
block() {
  local name="$1" status
  set +e
  (
    set -e
    "readme_$name"
  ) >"$logs/$name.log" 2>&1
  status=$?
  if ((status == 0)) && declare -F "check_$name" >/dev/null; then
    "check_$name" "$logs/$name.log" >>"$logs/$name.log" 2>&1
    status=$?
  fi
  set -e
  if ((status == 0)); then
    pass "readme: $name"
  else
    fail "readme: $name (exit $status; $logs/$name.log):"
    tail -n 15 "$logs/$name.log" | sed 's/^/    /'
  fi
}

# ---- Two commands ------------------------------------------------------------
readme_demo() {
  cargo run --release -p btr-sim -- demo
}
check_demo() {
  for task in look dead-end go-to-room complex; do
    [[ -s "$HOME/btr-sim/demo/traces-$task.png" ]] || { echo "no ~/btr-sim/demo/traces-$task.png"; return 1; }
  done
  grep -q '^done in ' "$1"
}

# ---- The btr command -----------------------------------------------------------
readme_btr_command() {
  cargo run --release -- check examples/corridor/demos.json
  cargo run --release -- replay examples/corridor/demos.json --observations examples/corridor/run-left.csv
}
check_btr_command() {
  grep -q '"finished":true' "$1"
}

# ---- Rust: examples/readme.rs, the README's Rust block -------------------------
readme_rust() {
  cargo run --example readme
}
check_rust() {
  grep -q '^step 28: ' "$1" && grep -q '^finished: p(I) = \[1.0\]' "$1"
}

# ---- C and C++ ---------------------------------------------------------------------
readme_c_cpp() {
  scripts/install.sh "$HOME/btr"
  cmake -S examples_cpp/01_c_minimal -B build/ex01 -DCMAKE_PREFIX_PATH="$HOME/btr" && cmake --build build/ex01
  build/ex01/c_minimal examples/corridor/demos.json examples/corridor/run-left.csv
  cmake -S examples_cpp/02_cpp_replay -B build/ex02 -DCMAKE_PREFIX_PATH="$HOME/btr" && cmake --build build/ex02
  build/ex02/cpp_replay examples/corridor/demos.json examples/corridor/run-left.csv
}
check_c_cpp() {
  # the programs found the library just installed, under the scratch home folder
  ldd build/ex01/c_minimal | grep -q "$HOME/btr/lib/libbtr.so.0" &&
    ldd build/ex02/cpp_replay | grep -q "$HOME/btr/lib/libbtr.so.0"
}

# ---- Python ------------------------------------------------------------------------
readme_python() {
  python3 -m venv "$HOME/btr-venv"
  "$HOME/btr-venv/bin/pip" install ./bindings/python
  "$HOME/btr-venv/bin/python" - <<'PY'
import btr
model = btr.Model.from_file("examples/corridor/demos.json")
with btr.Replay(model) as replay:
    command = replay.step([0.54, 0.48, 4.0])   # left, right, front (m); NaN = missing
    print(command, replay.trajectory_probabilities(), replay.finished)
PY
}
check_python() {
  tail -n 1 "$1" | grep -q 'False$'
}

# ---- The simulator ---------------------------------------------------------------
readme_sim() {
  cargo run --release -p btr-sim -- eval --task go-to-room --trials 100 --seed 7
  cargo run --release -p btr-sim -- posterior --demos-file examples/corridor/demos.json --observations examples/corridor/run-left.csv
}
check_sim() {
  grep -q 'success' "$1" && [[ -s "$HOME/btr-sim/posterior-run-left.png" ]]
}

for name in demo btr_command rust c_cpp python sim; do
  block "$name"
done

after="$(tree_state)"
if [[ "$after" == "$before" ]]; then
  pass "readme: the commands wrote nothing into the checkout"
else
  fail "readme: the commands wrote into the checkout:"
  diff <(echo "$before") <(echo "$after") | sed 's/^/    /' || true
fi
summary
