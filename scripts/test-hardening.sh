#!/usr/bin/env bash
# Hardening checks that `cargo test` of the library does not run, on stable:
#   fuzz: the fuzz crate (fuzz/) formatted and clippy-clean, and its tests: every
#         committed corpus file and every golden case through the fuzz targets'
#         bodies, and proptest-generated inputs (random bytes, mutated documents,
#         models stepped with ±inf, NaN, huge and subnormal readings);
#   soak: `btr-dev soak`, short: 20,000 steps (Gaussian) and 10,000 steps (Cauchy) on one
#         thread, 10,000 (Gaussian) with two worker threads; every step checked, and
#         none may allocate.
# (The loader caps are tested by tests/limits.rs and tests/limits_memory.rs, part of
# `cargo test`; the sanitizer and ABI steps are in scripts/test-c.sh.)
# Ends with "N passed, M failed"; exits non-zero on any failure.
set -euo pipefail
source "$(dirname "$0")/lib.sh"
cd "$BTR_ROOT"
out="$BTR_BUILD/hardening"
mkdir -p "$out"

# step NAME COUNT-FROM COMMAND...: runs COMMAND, logging to $out/NAME.log. COUNT-FROM is
# "cargo" (sum the tests of cargo's result lines) or a number of checks the step stands for.
step() {
  local name="$1" count="$2"
  shift 2
  local start=$SECONDS
  if "$@" >"$out/$name.log" 2>&1; then
    local n="$count"
    if [ "$count" = cargo ]; then
      n=$(sed -n 's/^test result: ok\. \([0-9]*\) passed.*/\1/p' "$out/$name.log" | awk '{s += $1} END {print s + 0}')
    fi
    tally "$((n - 1))" 0 # the step stands for n checks: one counted by `pass`
    pass "$name ($n passed, $((SECONDS - start)) s)"
  else
    fail "$name (log: $out/$name.log)"
    tail -n 30 "$out/$name.log"
  fi
}

fuzz_manifest="$BTR_ROOT/fuzz/Cargo.toml"
# The fuzz crate builds into the library's target folder, so btr is not built twice;
# without the libfuzzer feature it needs no libFuzzer runtime and no nightly flags.
fuzz_cargo() { cargo "$1" --manifest-path "$fuzz_manifest" --locked --no-default-features --target-dir "$BTR_ROOT/target" "${@:2}"; }

step fuzz-fmt 1 cargo fmt --manifest-path "$fuzz_manifest" -- --check
if cargo clippy --version >/dev/null 2>&1; then
  step fuzz-clippy 1 fuzz_cargo clippy --all-targets -- -D warnings -D clippy::incompatible_msrv
fi
step fuzz-corpus-and-generated cargo fuzz_cargo test

soak() { cargo run --release --locked --quiet -p btr-dev -- soak "$@"; }
step soak-gaussian 1 soak --steps 20000
step soak-cauchy 1 soak --steps 10000 --observation-model cauchy
step soak-threads 1 soak --steps 10000 --threads 2
grep -h -E '^(soak:|largest|memory:|violations:)' "$out"/soak-*.log || true

summary
