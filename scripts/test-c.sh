#!/usr/bin/env bash
# The C and C++ side of the test suite, against the installed library:
#   exported symbols vs capi/abi/btr.symbols; each header compiles alone (C and C++);
#   C tests (-std=c11 -Wall -Wextra -Wpedantic -Werror) plain, under valgrind, and under
#   AddressSanitizer + UBSan; the same against the static archive through pkg-config;
#   the tuner's C test (a demo set of known noise) plain and under valgrind;
#   C++ tests (-Wall -Wextra -Werror) plain and under valgrind; try_step allocating nothing
#   (plain and under valgrind); two translation units;
#   the numbered examples built with CMake find_package(btr) and run;
#   the ABI guard: a program compiled against the 0.1.0 header (capi/abi/v0.1.0/btr.h) run
#   against this library; ThreadSanitizer on two replays stepping in parallel on one
#   model, against the installed library and against one built with -Zsanitizer=thread
#   (BTR_TSAN_INSTRUMENTED=0 leaves that build out).
# One check per step; ends with "N passed, N failed" and exits non-zero on a failure.
set -euo pipefail
source "$(dirname "$0")/lib.sh"
apt_need cmake cmake
apt_need valgrind valgrind
apt_need pkg-config pkg-config
apt_need g++ g++
apt_need python3 python3

prefix="$(btr_prefix)"
out="$BTR_BUILD/c-tests"
mkdir -p "$out"
run() { # run NAME COMMAND...: one check, its output in $out/NAME.log
  local name="$1"
  shift
  if "$@" >"$out/$name.log" 2>&1; then
    pass "$name ($(grep -E '^[0-9]+ passed' "$out/$name.log" | tail -n 1 || true))"
  else
    fail "$name (log: $out/$name.log)"
    tail -n 20 "$out/$name.log"
  fi
}

python3 "$BTR_ROOT/capi/tests/c/golden_to_text.py" "$BTR_GOLDEN" "$out/golden" >/dev/null
cases="$out/golden/cases.txt"
inc="-I$prefix/include"
check_inc="-I$BTR_ROOT/testkit/cpp" # btr_check.hpp, the harness of the C++ tests
rpath="-Wl,-rpath,$prefix/lib"
cflags=(-std=c11 -Wall -Wextra -Wpedantic -Werror -g)
cxxflags=(-std=c++17 -Wall -Wextra -Wpedantic -Werror -g)

symbols() {
  nm -D --defined-only "$prefix/lib/libbtr.so" | awk '$2 == "T" {print $3}' | sort |
    diff -u "$BTR_ROOT/capi/abi/btr.symbols" - &&
    echo "$(wc -l <"$BTR_ROOT/capi/abi/btr.symbols") passed, 0 failed"
}
run exported-symbols symbols
soname() { readelf -d "$prefix/lib/libbtr.so" | grep 'SONAME.*libbtr\.so\.0' >/dev/null && echo "1 passed, 0 failed"; }
run soname soname

# (Test steps run inside `if`, where `set -e` does not apply: chain with &&.)
alone() {
  echo '#include <btr.h>' >"$out/alone.c" &&
    gcc "${cflags[@]}" $inc -c "$out/alone.c" -o "$out/alone_c.o" &&
    echo '#include <btr.h>' >"$out/alone_h.cpp" &&
    g++ "${cxxflags[@]}" $inc -c "$out/alone_h.cpp" -o "$out/alone_h.o" &&
    echo '#include <btr/btr.hpp>' >"$out/alone_hpp.cpp" &&
    g++ "${cxxflags[@]}" $inc -c "$out/alone_hpp.cpp" -o "$out/alone_hpp.o" &&
    echo "3 passed, 0 failed"
}
run headers-alone alone

gcc "${cflags[@]}" $inc "$BTR_ROOT/capi/tests/c/test_btr.c" -o "$out/test_btr" -L"$prefix/lib" -lbtr -lpthread -lm $rpath
run c "$out/test_btr" "$cases"
run c-valgrind valgrind --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite \
  "$out/test_btr" "$cases"
gcc "${cflags[@]}" -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all $inc \
  "$BTR_ROOT/capi/tests/c/test_btr.c" -o "$out/test_btr_asan" -L"$prefix/lib" -lbtr -lpthread -lm $rpath
run c-asan-ubsan env ASAN_OPTIONS=detect_leaks=1 "$out/test_btr_asan" "$cases"
export PKG_CONFIG_PATH="$prefix/lib/pkgconfig"
# shellcheck disable=SC2046
gcc "${cflags[@]}" $(pkg-config --cflags btr) "$BTR_ROOT/capi/tests/c/test_btr.c" -o "$out/test_btr_static" \
  "$prefix/lib/libbtr.a" $(pkg-config --static --libs-only-l btr | sed 's/-lbtr//') -lpthread -lm
run c-static "$out/test_btr_static" "$cases"

# The tuner and the score (SPEC §14): a demo set of known noise, plain and under valgrind.
gcc "${cflags[@]}" $inc "$BTR_ROOT/capi/tests/c/test_tune.c" -o "$out/test_tune" -L"$prefix/lib" -lbtr -lm $rpath
run c-tune "$out/test_tune"
run c-tune-valgrind valgrind --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite \
  "$out/test_tune"

# The C ABI timing client (the sets of `btr-dev bench --scenario unlike`), on a small set.
gcc "${cflags[@]}" -O2 $inc "$BTR_ROOT/capi/tests/c/bench_unlike.c" -o "$out/bench_unlike" -L"$prefix/lib" -lbtr $rpath
run c-bench-unlike "$out/bench_unlike" 12 60 3 2
run c-bench-unlike-valgrind valgrind --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite \
  "$out/bench_unlike" 4 30 3 1

g++ "${cxxflags[@]}" $inc $check_inc "$BTR_ROOT/capi/tests/cpp/test_btr.cpp" -o "$out/test_btr_cpp" -L"$prefix/lib" -lbtr $rpath
run cpp "$out/test_btr_cpp" "$cases"
run cpp-valgrind valgrind --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite \
  "$out/test_btr_cpp" "$cases"
g++ "${cxxflags[@]}" -fsanitize=address,undefined -fno-sanitize-recover=all $inc $check_inc \
  "$BTR_ROOT/capi/tests/cpp/test_btr.cpp" \
  -o "$out/test_btr_cpp_asan" -L"$prefix/lib" -lbtr $rpath
run cpp-asan-ubsan "$out/test_btr_cpp_asan" "$cases"
# try_step allocates nothing, failing or not: the program counts the process's allocations
# with a malloc of its own, which valgrind leaves in place with nouserintercepts.
g++ "${cxxflags[@]}" $inc $check_inc "$BTR_ROOT/capi/tests/cpp/try_step_alloc.cpp" -o "$out/try_step_alloc" \
  -L"$prefix/lib" -lbtr -ldl $rpath
run cpp-try-step-allocates-nothing "$out/try_step_alloc" "$BTR_GOLDEN/case-2.json"
run cpp-try-step-allocates-nothing-valgrind valgrind --soname-synonyms=somalloc=nouserintercepts --error-exitcode=1 \
  --leak-check=full --errors-for-leak-kinds=definite "$out/try_step_alloc" "$BTR_GOLDEN/case-2.json"
g++ "${cxxflags[@]}" $inc "$BTR_ROOT/capi/tests/cpp/tu_a.cpp" "$BTR_ROOT/capi/tests/cpp/tu_b.cpp" -o "$out/two_units" \
  -L"$prefix/lib" -lbtr $rpath
run cpp-two-units "$out/two_units"

example() { # example DIR BINARY: CMake build from the prefix, then run on the bundled example
  local dir="$1" bin="$2" demos="$BTR_ROOT/examples/corridor/demos.json" log="$BTR_ROOT/examples/corridor/run-left.csv"
  cmake -S "$BTR_ROOT/examples_cpp/$dir" -B "$out/$dir" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release &&
    cmake --build "$out/$dir" &&
    "$out/$dir/$bin" "$demos" "$log" >"$out/$dir.out" &&
    grep -q 'finished' "$out/$dir.out" &&
    valgrind --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite -q \
      "$out/$dir/$bin" "$demos" "$log" >/dev/null &&
    echo "1 passed, 0 failed"
}
run example-01_c_minimal example 01_c_minimal c_minimal
run example-02_cpp_replay example 02_cpp_replay cpp_replay

# The ABI guard: the previous release's header, the library of today.
gcc "${cflags[@]}" -I"$BTR_ROOT/capi/abi/v0.1.0" "$BTR_ROOT/capi/tests/c/abi_v0_1_0.c" -o "$out/abi_v0_1_0" \
  -L"$prefix/lib" -lbtr -lm $rpath
run abi-v0.1.0 "$out/abi_v0_1_0" "$cases"

# ThreadSanitizer. Against the installed library TSan sees the program's accesses and
# what the library does through intercepted calls (allocation, memcpy/memset, thread
# creation); `threads` = 1 there, as the hand-offs of the library's worker pool happen
# in code TSan does not see. The library built with -Zsanitizer=thread lets it see the
# library's own accesses and atomics too (the Rust standard library itself stays
# uninstrumented, without rust-src to rebuild it: its futex-based locks, which the pool
# relies on, stay invisible, so `threads` = 1 there as well).
apt_install libtsan2
tsan_flags=(-std=c11 -Wall -Wextra -Wpedantic -Werror -g -O1 -fsanitize=thread -rdynamic)
tsan_run() { # tsan_run BINARY ARGS...: no address-space randomisation (TSan's mappings)
  env TSAN_OPTIONS="halt_on_error=1 exitcode=66" setarch "$(uname -m)" -R "$@"
}
tsan_sees_misuse() { # tsan_sees_misuse BINARY: the positive control, one replay on two threads
  local status=0
  tsan_run "$1" 300 misuse >"$out/tsan-misuse.out" 2>&1 || status=$?
  [ "$status" -eq 66 ] && grep -q 'ThreadSanitizer: data race' "$out/tsan-misuse.out" &&
    echo "1 passed, 0 failed (the race was reported)"
}
gcc "${tsan_flags[@]}" $inc "$BTR_ROOT/capi/tests/c/tsan_threads.c" -o "$out/tsan_threads" -L"$prefix/lib" -lbtr -lpthread -lm $rpath
run c-tsan tsan_run "$out/tsan_threads" 300 1
run c-tsan-sees-misuse tsan_sees_misuse "$out/tsan_threads"
if [ "${BTR_TSAN_INSTRUMENTED:-1}" != 0 ]; then
  tsan_library() {
    local host target_dir="$BTR_BUILD/tsan-target"
    host="$(rustc -vV | sed -n 's/^host: //p')"
    (cd "$BTR_ROOT" && RUSTC_BOOTSTRAP=1 RUSTFLAGS="-Zsanitizer=thread -Cunsafe-allow-abi-mismatch=sanitizer" \
      cargo build --locked -p btr-capi --target "$host" --target-dir "$target_dir" --quiet) &&
      mkdir -p "$out/tsan-lib" &&
      cp "$target_dir/$host/debug/libbtr_capi.so" "$out/tsan-lib/libbtr.so.0" &&
      ln -sf libbtr.so.0 "$out/tsan-lib/libbtr.so" &&
      gcc "${tsan_flags[@]}" $inc "$BTR_ROOT/capi/tests/c/tsan_threads.c" -o "$out/tsan_threads_instrumented" \
        -L"$out/tsan-lib" -lbtr -lpthread -lm -Wl,-rpath,"$out/tsan-lib" &&
      nm -D "$out/tsan-lib/libbtr.so.0" | grep ' U __tsan_func_entry' >/dev/null &&
      tsan_run "$out/tsan_threads_instrumented" 300 1
  }
  run c-tsan-instrumented tsan_library
  run c-tsan-instrumented-sees-misuse tsan_sees_misuse "$out/tsan_threads_instrumented"
fi

summary
