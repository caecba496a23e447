#!/usr/bin/env bash
# Tests the Python binding the way a user gets it: `pip install ./bindings/python` into
# a fresh venv builds libbtr (setuptools-rust) and bundles it into the package; pytest
# then runs without BTR_LIBRARY, so the tests use the bundled library (golden cases from
# tests/golden). scripts/install.sh installs btr under build/python/prefix as well: one
# test sets BTR_LIBRARY to that prefix's libbtr.so (the override), one finds it on the
# loader path, and tests/spec_reference (a second reading of docs/SPEC.md in plain
# Python, checked on the golden cases) compares with the installed `btr replay` on
# generated cases. Extra arguments go to pytest. Ends with "N passed, N failed"
# (pytest's tests run; failures and errors count as failed).
# Usage: scripts/test-python.sh [pytest arguments]
set -euo pipefail
source "$(dirname "$0")/lib.sh"
root="$BTR_ROOT"
work="$BTR_BUILD/python"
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
status=0
"$venv/bin/python" -m pytest -q -rs --junitxml="$work/pytest.xml" bindings/python/tests tests/spec_reference "$@" ||
  status=$?
# pytest's counts from its report: tests run (not skipped), and those that failed or erred.
read -r ran bad < <("$venv/bin/python" -c 'import sys, xml.etree.ElementTree as ET
suites = list(ET.parse(sys.argv[1]).getroot().iter("testsuite"))
n = lambda key: sum(int(s.get(key, 0)) for s in suites)
print(n("tests") - n("skipped"), n("failures") + n("errors"))' "$work/pytest.xml" || echo 0 0)
tally "$((ran - bad))" "$bad"
((status == 0 || bad > 0)) || fail "pytest exited with status $status"
summary
