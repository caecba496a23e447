#!/usr/bin/env bash
# Tests the Python binding the way a user gets it: libbtr installed by
# scripts/install.sh under build/python/prefix, bindings/python pip-installed into a
# fresh venv, then pytest (golden cases from tests/golden). Also runs
# tests/spec_reference: a second reading of docs/SPEC.md in plain
# Python, checked on the golden cases and compared with the installed `btr replay` on
# generated cases. Extra arguments go to pytest.
# Usage: scripts/test-python.sh [pytest arguments]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
work="$root/build/python"
prefix="$work/prefix"
venv="$work/venv"

command -v cargo >/dev/null || { echo "$0: cargo is needed to build libbtr" >&2; exit 1; }
if ! python3 -c 'import venv, ensurepip' 2>/dev/null; then
  apt-get update && apt-get install -y python3 python3-venv
fi

"$root/scripts/install.sh" "$prefix"
python3 -m venv --clear "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "$root/bindings/python" pytest numpy

export BTR_LIBRARY="$prefix/lib/libbtr.so"
export BTR_BIN="$prefix/bin/btr"
cd "$root"
"$venv/bin/python" -m pytest -q bindings/python/tests tests/spec_reference "$@"
