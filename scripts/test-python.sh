#!/usr/bin/env bash
# Tests the Python binding the way a user gets it: `pip install ./bindings/python` into
# a fresh venv builds libbtr (setuptools-rust) and bundles it into the package; pytest
# then runs without BTR_LIBRARY, so the tests use the bundled library (golden cases from
# tests/golden). scripts/install.sh installs btr under build/python/prefix as well: one
# test sets BTR_LIBRARY to that prefix's libbtr.so (the override), one finds it on the
# loader path, and tests/spec_reference (a second reading of docs/SPEC.md in plain
# Python, checked on the golden cases) compares with the installed `btr replay` on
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
# The header test runs btr.h through the C preprocessor.
command -v cpp >/dev/null || command -v gcc >/dev/null || { apt-get update && apt-get install -y cpp; }

"$root/scripts/install.sh" "$prefix"
python3 -m venv --clear "$venv"
pip=("$venv/bin/python" -m pip install --quiet --disable-pip-version-check)
"${pip[@]}" pytest numpy pycparser
"${pip[@]}" "$root/bindings/python"

unset BTR_LIBRARY
export BTR_PREFIX="$prefix"
export BTR_BIN="$prefix/bin/btr"
cd "$root"
"$venv/bin/python" -m pytest -q -rs bindings/python/tests tests/spec_reference "$@"
